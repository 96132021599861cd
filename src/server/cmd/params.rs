//! `params`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::params`]).

use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::params::{Params, ParamsAnswer};
use crate::server::connection::Connection;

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
