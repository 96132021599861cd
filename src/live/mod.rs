//! The live view: what the service sees and chooses, on a web page served
//! by the service itself (`[web]` in the configuration): the live overlay,
//! the table of objects and the counters, updated by server-sent events.
//!
//! - [`web`]: the page's routes and its event streams, served on the
//!   [`http`](crate::http) listener (its connection limits, `Host` check
//!   and token).
//! - [`viewers`]: the viewer places, and taking a stalled stream's place.
//!
//! Like the server, it knows results, status and finished pictures through
//! the [`Hub`](crate::hub::Hub), the server's
//! [`Responses`](crate::server::Responses) and the shared
//! [`Pictures`](crate::pictures::Pictures), never cameras or the analysis'
//! internals.

pub mod viewers;
pub mod web;

pub use web::{serve, WebSettings};
