//! What the server needs to know of its configuration, taken from the
//! `[server]` section.

use std::time::Duration;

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
