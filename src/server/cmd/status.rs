//! `status`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::status`]).

use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::status::{StatusAnswer, StatusRequest};
use crate::server::connection::Connection;

impl StatusRequest {
    /// Answers with the status document (the hub's state and the server's clients).
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let answer = StatusAnswer {
            ok: Always,
            status: ctx.responses.status_document(),
        };
        conn.write_line(&serde_json::to_string(&answer).unwrap_or_default())
            .await
    }
}
