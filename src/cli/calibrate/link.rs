//! The calibration's connection to the service: one request, one answer,
//! over the protocol `query` speaks (newline-delimited JSON).

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::time::Duration;

use anyhow::Context as _;
use serde_json::Value;

/// How long an answer may take: longer than the server's wait for a newer
/// frame (`server.latest_wait_timeout_ms`, 5 s by default).
const ANSWER_TIMEOUT: Duration = Duration::from_secs(60);

/// An open connection.
pub struct Link {
    /// Where answers come from.
    reader: BufReader<TcpStream>,
    /// Where requests go.
    writer: TcpStream,
    /// The server's token, added to every request when given.
    token: Option<String>,
}

/// An error answer: its code and message.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// The error's code, e.g. `timeout`.
    pub code: String,
    /// Its message.
    pub message: String,
}

impl Link {
    /// Connects to `addr`.
    pub fn open(addr: &str, token: Option<String>) -> anyhow::Result<Link> {
        let stream =
            TcpStream::connect(addr).with_context(|| format!("cannot connect to {addr}"))?;
        stream.set_nodelay(true).ok();
        stream.set_read_timeout(Some(ANSWER_TIMEOUT))?;
        Ok(Link {
            writer: stream.try_clone()?,
            reader: BufReader::new(stream),
            token,
        })
    }

    /// Sends `request` (an object with `cmd`) and reads its answer: `Ok`
    /// with the answer, or the refusal.
    pub fn ask(&mut self, mut request: Value) -> anyhow::Result<Result<Value, Refusal>> {
        if let Some(t) = &self.token {
            request["token"] = t.clone().into();
        }
        writeln!(self.writer, "{request}").context("cannot send to the service")?;
        let mut line = String::new();
        let n = self
            .reader
            .read_line(&mut line)
            .context("no answer from the service")?;
        if n == 0 {
            anyhow::bail!("the service closed the connection without answering");
        }
        let doc: Value =
            serde_json::from_str(&line).context("the service sent a line that is not JSON")?;
        if doc["ok"] == true {
            return Ok(Ok(doc));
        }
        Ok(Err(Refusal {
            code: doc["error"]["code"].as_str().unwrap_or("?").to_string(),
            message: doc["error"]["message"].as_str().unwrap_or("").to_string(),
        }))
    }
}
