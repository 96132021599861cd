//! fibregrasp: finds single paper fibres in backlit images, decides which can
//! be grasped by microgrippers and where (Hirvonen & Kallio's method), and
//! serves the answer to a test bench.
//!
//! Dependencies point one way: [`analysis`] is a pure library (image in,
//! result out); [`source`] produces frames and knows nothing of analysis;
//! [`pipeline`] and [`server`] wire them and know only results; [`service`]
//! starts them all in one process on loopback ports.

#![warn(missing_docs)]

pub mod analysis;
pub mod config;
pub mod contract;
pub mod eval;
pub mod geom;
pub mod imageio;
pub mod live;
pub mod notify;
pub mod overlay;
pub mod params;
pub mod pipeline;
pub mod server;
pub mod service;
pub mod source;
pub mod synth;
pub mod track;
