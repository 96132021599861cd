//! `[metrics]`: whether `/metrics` gets a listener of its own, and where.

use serde::Deserialize;

use crate::validate::{socket_addr, ParamError};

/// The `[metrics]` table. The page serves `/metrics` whenever it is
/// enabled; this gives it a listener of its own, e.g. for a scraper on
/// another port than the page, or with the page off.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// `address:port`, or `:port` for 127.0.0.1 (loopback unless
    /// deliberately opened); unset (the default): no listener of its own.
    pub listen: Option<String>,
}

impl MetricsConfig {
    /// The listen address, parsed, when one is set. Call
    /// [`validate`](Self::validate) first.
    pub fn listen_addr(&self) -> Option<std::net::SocketAddr> {
        self.listen
            .as_deref()
            .map(|l| Self::parse(l).expect("validated listen address"))
    }

    /// `address:port`, or `:port` on 127.0.0.1.
    fn parse(text: &str) -> Result<std::net::SocketAddr, ParamError> {
        let full = match text.strip_prefix(':') {
            Some(port) => format!("127.0.0.1:{port}"),
            None => text.to_string(),
        };
        socket_addr("listen", &full, "127.0.0.1:9464").map_err(|_| {
            ParamError::new(
                "listen",
                format!("{text:?} is not an address:port such as 127.0.0.1:9464 (or :9464)"),
            )
        })
    }

    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        match &self.listen {
            Some(l) => Self::parse(l).map(|_| ()),
            None => Ok(()),
        }
    }
}
