//! `status`: the source's state, the frame counters, analysis times, uptime, version.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::context::Context;
use crate::server::answer::Always;
use crate::server::connection::Connection;
use crate::server::response::StatusDocument;

/// No options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StatusRequest {}

/// What `status` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct StatusAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The source, frames, timings, attempts and clients.
    #[serde(flatten)]
    pub status: StatusDocument,
}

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
