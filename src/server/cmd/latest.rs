//! `latest`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::latest`]).

use super::context::Context;
use super::newer_frame::newer_frame;
use crate::protocol::cmd::latest::Latest;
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
        match newer_frame(ctx, conn, shutdown, self.min_seq).await? {
            Some(p) => {
                conn.write_rendered(&ctx.responses.render_parts(&p, self.graspable_only, ""))
                    .await
            }
            None => Ok(()),
        }
    }
}
