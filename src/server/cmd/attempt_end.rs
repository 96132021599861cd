//! `attempt_end`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::attempt_end`]).

use super::attempt_begin::{attempt_error, no_tracking};
use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::attempt_end::{AttemptEnd, AttemptEndAnswer};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::protocol::event::SHUTDOWN_LINE;
use crate::server::connection::Connection;
use crate::server::shutdown::Shutdown;

impl AttemptEnd {
    /// Waits for the verdict and answers it.
    pub async fn apply(
        self,
        ctx: &Context,
        conn: &mut Connection,
        shutdown: &mut Shutdown,
    ) -> std::io::Result<()> {
        let Some(t) = ctx.hub.tracking() else {
            return conn.write_line(&no_tracking()).await;
        };
        let rx = match t.attempt_end(self.which) {
            Ok(rx) => rx,
            Err(e) => return conn.write_line(&attempt_error(e)).await,
        };
        let wait = t.attempt_end_timeout();
        let line = tokio::select! {
            got = tokio::time::timeout(wait, rx) => match got {
                Ok(Ok(ended)) => serde_json::to_string(&AttemptEndAnswer {
                    ok: Always,
                    finished: ended.finished,
                    logged: ended.logged,
                })
                .unwrap_or_default(),
                _ => CmdError::new(
                    ErrorCode::Timeout,
                    format!(
                        "the settle frames did not come within {} s ([attempts] end_timeout_s); \
                         the attempt is judged when they do (see {{\"cmd\":\"attempts\"}})",
                        wait.as_secs_f64()
                    ),
                )
                .to_line(),
            },
            _ = shutdown.recv() => {
                let goodbye = conn.write_line(SHUTDOWN_LINE);
                let _ = tokio::time::timeout(std::time::Duration::from_millis(200), goodbye).await;
                return Ok(());
            }
        };
        conn.write_line(&line).await
    }
}
