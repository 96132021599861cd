//! `track`: where is fibre N now?
//!
//! `{"cmd":"track","id":7}` answers with the track's state as of the last
//! frame tracked (`seq`): `"active"` with how often it was seen, how long its
//! status has been steady and the object as seen in that frame; `"lost"` with
//! the frames since it was last seen, where it should be now and what was last
//! seen; `"retired"` (given up; the id is never reused); or `"unknown"`.

use serde::Deserialize;

use super::Context;
use crate::server::connection::Connection;
use crate::server::error::CmdError;

/// The request's options.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Track {
    /// The `track_id` asked for.
    pub id: u64,
}

impl Track {
    /// Answers with the track's state.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.tracking() {
            None => CmdError::new("no_tracking", "this service does not track fibres").to_line(),
            Some(t) => {
                let (state, seq) = t.track(self.id);
                serde_json::json!({ "ok": true, "id": self.id, "seq": seq, "track": state })
                    .to_string()
            }
        };
        conn.write_line(&line).await
    }
}
