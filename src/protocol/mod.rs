//! The protocol, as a library both sides use: the types the TCP server
//! reads requests into and writes answers from, the live page's documents,
//! their JSON Schemas (`docs/schema`), and a [`client`].
//!
//! One topic per file: [`command`] (the commands by name, the one list),
//! [`cmd`] (each command's request and answer, one file per command),
//! [`answer`] (what every answer has: `ok`), [`error`] (the error line and
//! its codes — written once, for the server and both web pages),
//! [`result_line`] (a result as `latest` and `subscribe` send it),
//! [`event`] (the goodbye when the service stops), [`status`] (the `status` document and the live page's `/status.json`),
//! [`frame_event`] (the live page's `frame` event), [`schema`] (the JSON
//! Schemas of `docs/schema`, made from these types), [`client`] (a blocking
//! client: connect, ask, subscribe, the token).
//!
//! The protocol knows the result document ([`crate::contract`]) and the
//! hub's plain figures (frame counters, percentiles, attempts); it knows no
//! connection, no server and no page.

pub mod answer;
pub mod client;
pub mod cmd;
pub mod command;
pub mod error;
pub mod event;
pub mod frame_event;
pub mod result_line;
pub mod schema;
pub mod status;

pub use client::Client;
pub use command::CommandName;
pub use error::{CmdError, ErrorCode};

/// `v` as JSON with the keys of every object in alphabetical order, at
/// every depth: how the live page writes its documents.
///
/// ```
/// #[derive(serde::Serialize)]
/// struct Doc { zeta: u8, alpha: u8 }
/// assert_eq!(
///     fibregrasp::protocol::to_sorted_json(&Doc { zeta: 1, alpha: 2 }),
///     r#"{"alpha":2,"zeta":1}"#
/// );
/// ```
pub fn to_sorted_json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .map(|v| v.to_string())
        .unwrap_or_default()
}
