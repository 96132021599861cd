//! `status`: the source's state, the frame counters, analysis times, uptime, version.

use serde::Deserialize;

use super::Context;
use crate::server::connection::Connection;

/// No options.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Status {}

impl Status {
    /// Answers with the hub's status document.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let mut doc = ctx.hub.status();
        doc["ok"] = true.into();
        conn.write_line(&doc.to_string()).await
    }
}
