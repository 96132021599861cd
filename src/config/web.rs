//! `[web]`: the live view's web page, its address and its limits.

use serde::{Deserialize, Serialize};

use crate::validate::{check, socket_addr, within, ParamError, Range, Ranges};

/// `[web]`: the live view, a web page served by the service itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct WebConfig {
    /// Whether to serve the page at all: off unless wanted, so a bench PC
    /// opens no port it was not asked to.
    pub enabled: bool,
    /// Address and port of the page; loopback unless deliberately opened.
    pub listen: String,
    /// Pictures drawn per second at most, for the page and `snapshot`
    /// together, however many watch: drawing never competes with the analysis
    /// for more than this.
    pub max_render_rate: f64,
    /// Pages watching at once (each holds an event stream); when all places
    /// are taken, the stream that took no event for longest gives its place
    /// if it has been stalled for a while, else the newcomer is refused.
    pub max_viewers: usize,
    /// Connections to the page at once; when all are taken, the one idle
    /// for longest is closed to make room (503 only when all are answering).
    /// Well below the process' descriptor limit, which the TCP server, the
    /// replay and the camera need too.
    pub max_connections: usize,
    /// A request's head must arrive within this (ms) of the connection's
    /// opening or of the previous answer, else the connection is closed: a
    /// client that opens connections and sends nothing holds no place for long.
    pub header_timeout_ms: u64,
    /// A connection on which no byte moves either way for this long (s) is
    /// closed: an answer the client stopped reading holds no place for ever.
    /// An event stream carries the status every second, so a page that
    /// reads is never idle.
    pub idle_timeout_s: u64,
    /// Names (`host` or `host:port`) the page may be opened under besides its
    /// own address (and `localhost` when on loopback): a request with any
    /// other `Host` is refused, so that a web site cannot reach the page
    /// through a name of its own (DNS rebinding).
    pub allowed_hosts: Vec<String>,
}

impl Default for WebConfig {
    fn default() -> Self {
        WebConfig {
            enabled: false,
            listen: WebConfig::LISTEN.into(),
            max_render_rate: 10.0,
            max_viewers: 16,
            max_connections: 128,
            header_timeout_ms: 10_000,
            idle_timeout_s: 60,
            allowed_hosts: Vec::new(),
        }
    }
}

/// `max_render_rate`, pictures per second.
const MAX_RENDER_RATE: Range = Range::Within(0.1, 100.0);
/// `max_viewers`.
const MAX_VIEWERS: Range = Range::Within(1.0, 1000.0);
/// `max_connections`: at least a page and its event stream.
const MAX_CONNECTIONS: Range = Range::Within(2.0, 100_000.0);
/// `header_timeout_ms`: 0.1 s to 10 minutes.
const HEADER_TIMEOUT_MS: Range = Range::Within(100.0, 600_000.0);
/// `idle_timeout_s`: up to a day.
const IDLE_TIMEOUT_S: Range = Range::Within(1.0, 86_400.0);

impl WebConfig {
    /// The default `listen`, also shown as the form a bad one should take.
    const LISTEN: &'static str = "127.0.0.1:8080";

    /// The keys' ranges, as [`validate`](Self::validate) checks them.
    pub const RANGES: Ranges = &[
        ("max_render_rate", MAX_RENDER_RATE),
        ("max_viewers", MAX_VIEWERS),
        ("max_connections", MAX_CONNECTIONS),
        ("header_timeout_ms", HEADER_TIMEOUT_MS),
        ("idle_timeout_s", IDLE_TIMEOUT_S),
    ];

    /// The listen address, parsed. Call [`validate`](Self::validate) first.
    pub fn listen_addr(&self) -> std::net::SocketAddr {
        socket_addr("listen", &self.listen, Self::LISTEN).expect("validated listen address")
    }

    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        socket_addr("listen", &self.listen, Self::LISTEN)?;
        within(
            "max_render_rate",
            self.max_render_rate,
            MAX_RENDER_RATE,
            " pictures/s",
        )?;
        within("max_viewers", self.max_viewers, MAX_VIEWERS, "")?;
        within("max_connections", self.max_connections, MAX_CONNECTIONS, "")?;
        within(
            "header_timeout_ms",
            self.header_timeout_ms,
            HEADER_TIMEOUT_MS,
            " ms",
        )?;
        within("idle_timeout_s", self.idle_timeout_s, IDLE_TIMEOUT_S, " s")?;
        for host in &self.allowed_hosts {
            check(
                crate::http::guard::HostName::parse(host).is_some(),
                "allowed_hosts",
                || format!("{host:?} is not a host name or host:port, e.g. \"bench-pc.lab:8080\""),
            )?;
        }
        Ok(())
    }
}
