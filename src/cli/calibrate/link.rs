//! The calibration's connection to the service: one request, one answer,
//! through the protocol's [`Client`].

use std::time::Duration;

use fibregrasp::protocol::client::Client;
pub use fibregrasp::protocol::client::Refusal;
use serde_json::Value;

/// How long an answer may take: longer than the server's wait for a newer
/// frame (`server.latest_wait_timeout_ms`, 5 s by default).
const ANSWER_TIMEOUT: Duration = Duration::from_secs(60);

/// An open connection.
pub struct Link {
    /// The connection, with the server's token.
    client: Client,
}

impl Link {
    /// Connects to `addr`.
    pub fn open(addr: &str, token: Option<String>) -> anyhow::Result<Link> {
        let client = Client::connect(addr)?.with_token(token);
        client.set_read_timeout(Some(ANSWER_TIMEOUT))?;
        Ok(Link { client })
    }

    /// Sends `request` (an object with `cmd`) and reads its answer: `Ok`
    /// with the answer, or the refusal.
    pub fn ask(&mut self, request: Value) -> anyhow::Result<Result<Value, Refusal>> {
        Ok(self.client.ask(&request)?.into_result())
    }
}
