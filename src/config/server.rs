//! `[server]`: the TCP/JSON endpoint and its limits.

use serde::{Deserialize, Serialize};

use crate::validate::{check, socket_addr, within, ParamError, Range, Ranges};

/// `[server]`: the TCP endpoint speaking newline-delimited JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ServerConfig {
    /// Address and port to listen on; loopback unless deliberately opened.
    pub listen: String,
    /// Connections held at once. When all are taken a newcomer is still
    /// served: the subscription furthest behind, or else the connection idle
    /// for longest, is told `evicted` and closed to make room; only when
    /// every connection is in the middle of a request is the newcomer told
    /// `too_many_clients`. Each costs one file descriptor and its buffers (8 KiB to write, 4 KiB to read).
    pub max_clients: usize,
    /// Longest request line (bytes); longer ones get an error and are discarded.
    pub max_line_bytes: usize,
    /// A client that sends nothing for this long (s) is closed; 0 never closes.
    /// Subscribed clients are exempt: they only listen.
    pub idle_timeout_s: u64,
    /// How long `latest` with `min_seq` waits for a newer frame (ms).
    pub latest_wait_timeout_ms: u64,
    /// Results queued per subscriber; a subscriber that falls further behind
    /// skips frames (and is told how many) instead of slowing anyone.
    pub subscriber_queue: usize,
    /// A subscription that cannot take a result for this long (ms) — its
    /// socket still holds the previous line unacknowledged — is told
    /// `lagging` and closed, so it neither holds a place nor later reads
    /// old results. Best at or below `pipeline.stale_after_ms`.
    pub subscriber_lag_ms: u64,
    /// Whether `set_params` may change the analysis parameters live.
    pub allow_set_params: bool,
    /// A shared secret: when set, every request must carry it as
    /// `"token": "..."` (answered `unauthorized` otherwise), so that on an
    /// opened port only the bench's own software can ask or change anything.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token: Option<String>,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            listen: ServerConfig::LISTEN.into(),
            max_clients: 1024,
            max_line_bytes: 64 * 1024,
            idle_timeout_s: 300,
            latest_wait_timeout_ms: 5000,
            subscriber_queue: 16,
            subscriber_lag_ms: 2000,
            allow_set_params: false,
            token: None,
        }
    }
}

/// `max_clients`.
const MAX_CLIENTS: Range = Range::Within(1.0, 100_000.0);
/// `max_line_bytes`: 256 B to 16 MiB.
const MAX_LINE_BYTES: Range = Range::Within(256.0, 16_777_216.0);
/// `latest_wait_timeout_ms`: up to an hour.
const LATEST_WAIT_TIMEOUT_MS: Range = Range::Within(1.0, 3_600_000.0);
/// `subscriber_queue`.
const SUBSCRIBER_QUEUE: Range = Range::Within(1.0, 4096.0);
/// `subscriber_lag_ms`: up to an hour.
const SUBSCRIBER_LAG_MS: Range = Range::Within(1.0, 3_600_000.0);

impl ServerConfig {
    /// The default `listen`, also shown as the form a bad one should take.
    const LISTEN: &'static str = "127.0.0.1:7878";

    /// The keys' ranges, as [`validate`](Self::validate) checks them.
    pub const RANGES: Ranges = &[
        ("max_clients", MAX_CLIENTS),
        ("max_line_bytes", MAX_LINE_BYTES),
        ("latest_wait_timeout_ms", LATEST_WAIT_TIMEOUT_MS),
        ("subscriber_queue", SUBSCRIBER_QUEUE),
        ("subscriber_lag_ms", SUBSCRIBER_LAG_MS),
    ];

    /// The listen address, parsed. Call [`validate`](Self::validate) first.
    pub fn listen_addr(&self) -> std::net::SocketAddr {
        socket_addr("listen", &self.listen, Self::LISTEN).expect("validated listen address")
    }

    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        socket_addr("listen", &self.listen, Self::LISTEN)?;
        within("max_clients", self.max_clients, MAX_CLIENTS, "")?;
        within("max_line_bytes", self.max_line_bytes, MAX_LINE_BYTES, "")?;
        within(
            "latest_wait_timeout_ms",
            self.latest_wait_timeout_ms,
            LATEST_WAIT_TIMEOUT_MS,
            " ms",
        )?;
        within(
            "subscriber_queue",
            self.subscriber_queue,
            SUBSCRIBER_QUEUE,
            "",
        )?;
        within(
            "subscriber_lag_ms",
            self.subscriber_lag_ms,
            SUBSCRIBER_LAG_MS,
            " ms",
        )?;
        let token = self.token.as_deref().unwrap_or("x");
        check(
            (1..=1024).contains(&token.len()) && !token.chars().any(char::is_control),
            "token",
            || "must be 1 to 1024 bytes without control characters".into(),
        )
    }
}
