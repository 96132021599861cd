//! `params`: the analysis parameters the next frame will be analysed with.

use serde::Deserialize;

use super::context::Context;
use crate::server::connection::Connection;

/// No options.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {}

impl Params {
    /// Answers `{"ok":true,"params":{..},"set_params_allowed":..}`.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let doc = serde_json::json!({
            "ok": true,
            "params": *ctx.hub.params(),
            "set_params_allowed": ctx.hub.set_params_allowed(),
        });
        conn.write_line(&doc.to_string()).await
    }
}
