//! `status`: the source's state, the frame counters, analysis times, uptime, version.

use serde::Deserialize;

use super::context::Context;
use crate::server::connection::Connection;

/// No options.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StatusRequest {}

impl StatusRequest {
    /// Answers with the status document (the hub's state and the server's clients).
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let mut doc = ctx.responses.status();
        doc["ok"] = true.into();
        conn.write_line(&doc.to_string()).await
    }
}
