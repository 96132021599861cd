//! `latest`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::latest`]).

use super::context::Context;
use crate::protocol::cmd::latest::Latest;
use crate::protocol::error::{CmdError, ErrorCode};
use crate::protocol::event::SHUTDOWN_LINE;
use crate::server::connection::Connection;
use crate::server::shutdown::Shutdown;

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
