//! `attempts`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::attempts`]).

use super::attempt_begin::no_tracking;
use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::attempts::{AttemptsAnswer, AttemptsRequest};
use crate::server::connection::Connection;

impl AttemptsRequest {
    /// Answers the list.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.tracking() {
            None => no_tracking(),
            Some(t) => serde_json::to_string(&AttemptsAnswer {
                ok: Always,
                list: t.attempts(self.limit.unwrap_or(20)),
            })
            .unwrap_or_default(),
        };
        conn.write_line(&line).await
    }
}
