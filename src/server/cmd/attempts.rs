//! `attempts`: the open grasp attempts and the recent finished ones.
//!
//! `{"cmd":"attempts"}` (option `"limit": N`, default 20, at most the 200
//! kept) answers `{"ok":true,"open":[{"attempt":..,"track_id":..,
//! "begin_seq":..,"open_s":..,"ending":..}],"recent":[<finished>, newest
//! first],"counts":{..}}`; `counts` is `status`'s `attempts`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::attempt_begin::no_tracking;
use super::context::Context;
use crate::attempt_book::AttemptsList;
use crate::server::answer::Always;
use crate::server::connection::Connection;

/// What `attempts` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct AttemptsAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The open attempts, the recent finished ones, the counts.
    #[serde(flatten)]
    pub list: AttemptsList,
}

/// The request's options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AttemptsRequest {
    /// How many finished attempts to list.
    #[serde(default)]
    pub limit: Option<usize>,
}

impl AttemptsRequest {
    /// Answers the list.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.tracking() {
            None => no_tracking(),
            Some(t) => serde_json::to_string(&AttemptsAnswer {
                ok: Always,
                list: t.attempts(self.limit.unwrap_or(20)),
            })
            .unwrap_or_default(),
        };
        conn.write_line(&line).await
    }
}
