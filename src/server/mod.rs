//! The TCP server speaking newline-delimited JSON.
//!
//! One request per line (`{"cmd":"latest"}`), one response per line, each with
//! `"ok"`; errors are `{"ok":false,"error":{"code":..,"message":..}}` and the
//! connection stays usable. The server knows results and status through the
//! [`Hub`](crate::hub::Hub), never cameras or analysis internals, and it
//! runs on tokio while the analysis runs on its own thread.
//!
//! One concept per file: [`server`] (accept loop, graceful shutdown),
//! [`registry`] (the connections' places: the limit, and whom to evict when
//! full), [`connection`] (line framing with a length limit, socket options),
//! [`settings`] (what the server needs of its configuration),
//! [`shutdown`] (the shutdown signal), [`cross_protocol`] (closing on HTTP
//! sent to this port), [`cmd`] (one file per command, executing it),
//! [`response`] (results and status rendered for the wire, each frame's
//! document serialised once), [`requests`] (requests counted by command and
//! answer). The requests, the answers, the error line and their schemas are
//! the [`protocol`](crate::protocol)'s.

pub mod cmd;
pub mod connection;
pub mod cross_protocol;
pub mod registry;
pub mod requests;
pub mod response;
#[allow(clippy::module_inception)]
pub mod server;
pub mod settings;
pub mod shutdown;

/// The error line and its codes, by the path the web pages' HTTP stack
/// still takes (they are the [`protocol`](crate::protocol)'s).
pub use response::{ClientCounts, Responses};
pub use server::run;
pub use settings::ServerSettings;
