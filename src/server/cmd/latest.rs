//! `latest`: the result of the newest analysed frame.
//!
//! `{"cmd":"latest"}`; options `"graspable_only": true` (only graspable
//! objects) and `"min_seq": N` (wait, up to the server's timeout, for a frame
//! newer than N — one already seen). A client still waiting when the service
//! stops reads the shutdown line subscribers get, not a bare end of stream.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::context::Context;
use crate::server::connection::Connection;
use crate::server::error::{CmdError, ErrorCode};
use crate::server::response::ResultAnswer;
use crate::server::shutdown::{Shutdown, ShutdownEvent, SHUTDOWN_LINE};

/// The request's options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Latest {
    /// Only the graspable objects.
    #[serde(default)]
    pub graspable_only: bool,
    /// Wait for a frame after this one.
    #[serde(default)]
    pub min_seq: Option<u64>,
}

/// What `latest` answers but errors: the result, or (when the service
/// stops while it waits for `min_seq`) the shutdown event.
#[derive(Serialize, JsonSchema)]
#[serde(untagged)]
pub enum LatestLine<'a> {
    /// The result.
    Result(ResultAnswer<'a>),
    /// The service stops.
    Shutdown(ShutdownEvent),
}

impl Latest {
    /// Answers with the result (waiting if asked), or `no_result` / `timeout`.
    pub async fn apply(
        self,
        ctx: &Context,
        conn: &mut Connection,
        shutdown: &mut Shutdown,
    ) -> std::io::Result<()> {
        let hub = &ctx.hub;
        let ready = hub
            .latest()
            .filter(|p| self.min_seq.is_none_or(|min| p.seq > min));
        let found = match ready {
            Some(p) => Some(p),
            None => tokio::select! {
                found = hub.wait_newer(self.min_seq, ctx.settings.latest_wait_timeout) => found,
                _ = shutdown.recv() => {
                    let goodbye = conn.write_line(SHUTDOWN_LINE);
                    let _ = tokio::time::timeout(std::time::Duration::from_millis(200), goodbye).await;
                    return Ok(());
                }
            },
        };
        let wait_ms = ctx.settings.latest_wait_timeout.as_millis();
        let line = match (found, self.min_seq) {
            (Some(p), _) => {
                return conn
                    .write_rendered(&ctx.responses.render_parts(&p, self.graspable_only, ""))
                    .await
            }
            (None, None) => CmdError::new(
                ErrorCode::NoResult,
                format!("no frame analysed yet (waited {wait_ms} ms)"),
            )
            .to_line(),
            (None, Some(min)) => CmdError::new(
                ErrorCode::Timeout,
                format!("no frame newer than {min} within {wait_ms} ms"),
            )
            .to_line(),
        };
        conn.write_line(&line).await
    }
}
