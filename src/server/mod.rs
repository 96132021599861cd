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
pub mod shutdown;

use std::time::Duration;

/// The error line and its codes, by the path the web pages' HTTP stack
/// still takes (they are the [`protocol`](crate::protocol)'s).
pub use response::{ClientCounts, Responses};
pub use server::run;

use crate::config::ServerConfig;

/// What the server needs to know of its configuration.
#[derive(Debug, Clone)]
pub struct ServerSettings {
    /// Connections held at once; when all are taken, a newcomer evicts the
    /// subscription furthest behind or the longest idle connection.
    pub max_clients: usize,
    /// Longest request line (bytes).
    pub max_line_bytes: usize,
    /// Close a silent client after this long (`None`: never).
    pub idle_timeout: Option<Duration>,
    /// Longest wait of `latest` with `min_seq`.
    pub latest_wait_timeout: Duration,
    /// At shutdown, how long connections get to say goodbye before the server returns.
    pub drain_timeout: Duration,
    /// The shared secret every request must carry, if one is configured.
    pub token: Option<String>,
    /// A subscription unable to take a result for this long is closed
    /// (`lagging`), so that it cannot read old results later.
    pub subscriber_lag: Duration,
}

impl From<&ServerConfig> for ServerSettings {
    fn from(c: &ServerConfig) -> Self {
        ServerSettings {
            max_clients: c.max_clients,
            max_line_bytes: c.max_line_bytes,
            idle_timeout: (c.idle_timeout_s > 0).then(|| Duration::from_secs(c.idle_timeout_s)),
            latest_wait_timeout: Duration::from_millis(c.latest_wait_timeout_ms),
            drain_timeout: Duration::from_millis(500),
            token: c.token.clone(),
            subscriber_lag: Duration::from_millis(c.subscriber_lag_ms),
        }
    }
}
