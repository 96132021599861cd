//! `params`: the analysis parameters the next frame will be analysed with.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::context::Context;
use crate::params::AnalysisParams;
use crate::server::answer::Always;
use crate::server::connection::Connection;

/// No options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Params {}

/// What `params` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ParamsAnswer<'a> {
    /// Always `true`.
    pub ok: Always<true>,
    /// The parameters the next frame will be analysed with (the keys of
    /// `[analysis]`).
    pub params: &'a AnalysisParams,
    /// Whether `set_params` may change them (`server.allow_set_params`).
    pub set_params_allowed: bool,
}

impl Params {
    /// Answers `{"ok":true,"params":{..},"set_params_allowed":..}`.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let params = ctx.hub.params();
        let answer = ParamsAnswer {
            ok: Always,
            params: &params,
            set_params_allowed: ctx.hub.set_params_allowed(),
        };
        conn.write_line(&serde_json::to_string(&answer).unwrap_or_default())
            .await
    }
}
