//! `pairs`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::pairs`]).

use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::pairs::{PairsAnswer, PairsRequest};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;

impl PairsRequest {
    /// Plans on the latest frame and answers the pairs.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.latest() {
            None => CmdError::new(ErrorCode::NoResult, "no frame analysed yet").to_line(),
            Some(p) => {
                let mut pairs = ctx
                    .hub
                    .pairs()
                    .propose(p.seq, &p.result, p.foreground.as_deref());
                if let Some(limit) = self.limit {
                    pairs.truncate(limit);
                }
                serde_json::to_string(&PairsAnswer {
                    ok: Always,
                    seq: p.seq,
                    pairs,
                })
                .unwrap_or_default()
            }
        };
        conn.write_line(&line).await
    }
}
