//! `attempts`: the open grasp attempts and the recent finished ones.
//!
//! `{"cmd":"attempts"}` (option `"limit": N`, default 20, at most the 200
//! kept) answers `{"ok":true,"open":[{"attempt":..,"track_id":..,
//! "begin_seq":..,"open_s":..,"ending":..}],"recent":[<finished>, newest
//! first],"counts":{..}}`; `counts` is `status`'s `attempts`.

use serde::Deserialize;

use super::attempt_begin::no_tracking;
use super::context::Context;
use crate::server::connection::Connection;

/// The request's options.
#[derive(Debug, Default, Deserialize)]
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
            Some(t) => {
                let mut v = t.attempts(self.limit.unwrap_or(20));
                v["ok"] = true.into();
                v.to_string()
            }
        };
        conn.write_line(&line).await
    }
}
