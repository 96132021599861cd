//! Waiting for a frame newer than a request's `min_seq`, which `latest`
//! and `pair_check` answer from, with the same errors when none comes.

use std::sync::Arc;

use super::context::Context;
use crate::hub::Published;
use crate::protocol::error::{CmdError, ErrorCode};
use crate::protocol::event::SHUTDOWN_LINE;
use crate::server::connection::Connection;
use crate::server::shutdown::Shutdown;

/// The latest frame after `min_seq` (any frame when `None`), waiting up
/// to `latest_wait_timeout` for one; `None` when the answer is written
/// already: the error when none came (`no_result`, or `timeout` after
/// `min_seq`), or the goodbye when the service shuts down meanwhile.
pub(super) async fn newer_frame(
    ctx: &Context,
    conn: &mut Connection,
    shutdown: &mut Shutdown,
    min_seq: Option<u64>,
) -> std::io::Result<Option<Arc<Published>>> {
    let hub = &ctx.hub;
    let ready = hub
        .latest()
        .filter(|p| min_seq.is_none_or(|min| p.seq > min));
    let found = match ready {
        Some(p) => Some(p),
        None => tokio::select! {
            found = hub.wait_newer(min_seq, ctx.settings.latest_wait_timeout) => found,
            _ = shutdown.recv() => {
                let goodbye = conn.write_line(SHUTDOWN_LINE);
                let _ = tokio::time::timeout(std::time::Duration::from_millis(200), goodbye).await;
                return Ok(None);
            }
        },
    };
    if found.is_some() {
        return Ok(found);
    }
    let wait_ms = ctx.settings.latest_wait_timeout.as_millis();
    let error = match min_seq {
        None => CmdError::new(
            ErrorCode::NoResult,
            format!("no frame analysed yet (waited {wait_ms} ms)"),
        ),
        Some(min) => CmdError::new(
            ErrorCode::Timeout,
            format!("no frame newer than {min} within {wait_ms} ms"),
        ),
    };
    conn.write_line(&error.to_line()).await?;
    Ok(None)
}
