//! `set_params`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::set_params`]).

use serde_json::Value;

use super::context::Context;
use crate::protocol::answer::{Always, AppliesFrom};
use crate::protocol::cmd::set_params::{SetParams, SetParamsAnswer};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;

impl SetParams {
    /// Applies the change, or explains why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = if !ctx.hub.set_params_allowed() {
            CmdError::new(
                ErrorCode::Forbidden,
                "set_params is disabled; enable it with server.allow_set_params = true",
            )
            .to_line()
        } else {
            match ctx.hub.update_params(&self.params) {
                Ok(p) => {
                    let change = Value::Object(self.params.clone());
                    tracing::info!(%change, "parameters changed");
                    serde_json::to_string(&SetParamsAnswer {
                        ok: Always,
                        params: &p,
                        applies_from: AppliesFrom::NextFrame,
                    })
                    .unwrap_or_default()
                }
                Err(e) => CmdError::new(ErrorCode::InvalidParams, e.to_string()).to_line(),
            }
        };
        conn.write_line(&line).await
    }
}
