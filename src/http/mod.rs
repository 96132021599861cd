//! The service's HTTP listeners, below every page: the live view
//! ([`crate::live`]), the annotation page ([`crate::annotate`]) and the
//! metrics listener ([`crate::metrics`]) are each a router served here.
//!
//! - [`connections`]: accepting connections, their cap and timeouts, and
//!   ending them at shutdown.
//! - `idle.rs`: the open connections and when bytes last moved on each, so
//!   that a full listener closes the longest idle to make room.
//! - [`guard`]: the `Host` check and the token, in front of every route.
//! - [`json`]: JSON answers, errors in the TCP server's form.
//!
//! It knows no page and no configuration: a page hands it a router, the
//! [`ConnectionLimits`](connections::ConnectionLimits) and the
//! [`Guard`](guard::Guard) built from its own settings.

pub mod connections;
pub mod guard;
mod idle;
pub mod json;
