//! `set_params`: changes analysis parameters live, from the next frame on.
//!
//! `{"cmd":"set_params","params":{"threshold":70}}`: the given keys replace
//! the current values, the whole set is validated, and a bad value is refused
//! naming its key. Refused unless the configuration allows it
//! (`server.allow_set_params`), since a bad threshold changes what the bench
//! is told it can grasp.

use serde::Deserialize;
use serde_json::{Map, Value};

use super::context::Context;
use crate::server::connection::Connection;
use crate::server::error::{CmdError, ErrorCode};

/// The change.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetParams {
    /// Keys of `[analysis]` and their new values.
    pub params: Map<String, Value>,
}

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
                    serde_json::json!({ "ok": true, "params": *p, "applies_from": "next frame" })
                        .to_string()
                }
                Err(e) => CmdError::new(ErrorCode::InvalidParams, e.to_string()).to_line(),
            }
        };
        conn.write_line(&line).await
    }
}
