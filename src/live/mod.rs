//! The live view: what the service sees and chooses, as a picture.
//!
//! - [`pictures`]: the latest frame's overlay (or the raw frame) as PNG,
//!   drawn on demand, off the analysis thread and off the runtime's core
//!   threads, at a capped rate, cached per frame and shared by every viewer;
//!   the TCP `snapshot` command and the web page both use it.
//! - [`web`]: the web page served by the service itself (`[web]` in the
//!   configuration): the live overlay, the table of objects and the
//!   counters, updated by server-sent events.
//!
//! Like the server, it knows results, status and finished pictures through
//! the [`Hub`](crate::pipeline::Hub), never cameras or the analysis' internals.

pub mod pictures;
pub mod web;

pub use pictures::{Picture, PictureError, PictureRequest, PictureSettings, Pictures};
pub use web::{serve, WebSettings};
