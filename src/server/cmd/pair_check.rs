//! `pair_check`: answering it. The request and its answer are the
//! protocol's ([`crate::protocol::cmd::pair_check`]).

use std::time::SystemTime;

use super::context::Context;
use super::newer_frame::newer_frame;
use crate::hub::unix_ms;
use crate::pairs::PairError;
use crate::protocol::answer::Always;
use crate::protocol::cmd::pair_check::{PairCheckAnswer, PairCheckRequest};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;
use crate::server::shutdown::Shutdown;

/// The error line of a pair that cannot be found.
pub fn pair_error(e: PairError) -> String {
    match e {
        PairError::UnknownPair { .. } => CmdError::new(ErrorCode::UnknownPair, e.to_string()),
    }
    .to_line()
}

impl PairCheckRequest {
    /// Checks the pair on the latest frame (newer than `min_seq`, waiting
    /// for one if asked).
    pub async fn apply(
        self,
        ctx: &Context,
        conn: &mut Connection,
        shutdown: &mut Shutdown,
    ) -> std::io::Result<()> {
        let hub = &ctx.hub;
        if let Err(e) = hub.pairs().find(self.lift, self.base) {
            return conn.write_line(&pair_error(e)).await;
        }
        let Some(p) = newer_frame(ctx, conn, shutdown, self.min_seq).await? else {
            return Ok(());
        };
        let pairs = hub.pairs().clone();
        let (lift, base, seq) = (self.lift, self.base, p.seq);
        // The fits take a few milliseconds: off the runtime's threads.
        let checked = tokio::task::spawn_blocking(move || {
            pairs.check(
                lift,
                base,
                seq,
                &p.result,
                p.foreground.as_deref(),
                unix_ms(SystemTime::now()),
            )
        })
        .await;
        let line = match checked {
            Ok(Ok((plan, planned_seq, check))) => serde_json::to_string(&PairCheckAnswer {
                ok: Always,
                seq,
                planned_seq,
                lift,
                base,
                check,
                plan,
            })
            .unwrap_or_default(),
            Ok(Err(e)) => pair_error(e),
            Err(e) => {
                CmdError::new(ErrorCode::Internal, format!("pair_check failed: {e}")).to_line()
            }
        };
        conn.write_line(&line).await
    }
}
