//! `attempt_begin`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::attempt_begin`]).

use super::context::Context;
use crate::attempt_book::AttemptError;
use crate::protocol::answer::Always;
use crate::protocol::cmd::attempt_begin::{AttemptBegin, AttemptBeginAnswer};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;

/// The error line for a refused attempt command.
pub fn attempt_error(e: AttemptError) -> String {
    let code = match &e {
        AttemptError::UnknownTrack(_) => ErrorCode::UnknownTrack,
        AttemptError::TrackLost(_) => ErrorCode::TrackLost,
        AttemptError::AttemptOpen(_) => ErrorCode::AttemptOpen,
        AttemptError::NoAttempt(_) => ErrorCode::NoAttempt,
    };
    CmdError::new(code, e.to_string()).to_line()
}

/// The error line of a service that does not track.
pub fn no_tracking() -> String {
    CmdError::new(
        ErrorCode::NoTracking,
        "this service does not track fibres, so it has no attempts",
    )
    .to_line()
}

impl AttemptBegin {
    /// Begins the attempt, or says why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.tracking() {
            None => no_tracking(),
            Some(t) => match t.attempt_begin(self.track_id) {
                Ok(begun) => serde_json::to_string(&AttemptBeginAnswer { ok: Always, begun })
                    .unwrap_or_default(),
                Err(e) => attempt_error(e),
            },
        };
        conn.write_line(&line).await
    }
}
