//! fibregrasp: finds single paper fibres in backlit images, decides which can
//! be grasped by microgrippers and where (Hirvonen & Kallio's method), and
//! serves the answer to a test bench.
//!
//! Dependencies point one way: [`analysis`] is a pure library (image in,
//! result out); [`source`] produces frames and knows nothing of analysis;
//! the service modules wire them and know only results.

#![warn(missing_docs)]

pub mod analysis;
pub mod contract;
pub mod params;
pub mod source;
