//! `stage_move`: the bench announces a move of the stage, so the tracker
//! predicts every fibre through it.
//!
//! `{"cmd":"stage_move","rotation_deg":30,"center_px":[1226,1028],"translation_px":[0,0]}`:
//! the scene turned by `rotation_deg` (image degrees, from +x towards +y, i.e.
//! clockwise on screen) about `center_px` (default: the ring's centre in the
//! next frame), then shifted by `translation_px`. It applies to the next frame
//! analysed; the tracker checks it against the fibres, so a slightly wrong
//! announcement does not lose the ids.

use serde::Deserialize;

use super::Context;
use crate::pipeline::tracking::AnnounceError;
use crate::server::connection::Connection;
use crate::server::error::CmdError;
use crate::track::StageMove as Move;

/// The move, as [`crate::track::StageMove`].
#[derive(Debug, Deserialize)]
#[serde(transparent)]
pub struct StageMove {
    /// The announced move.
    pub announced: Move,
}

impl StageMove {
    /// Passes the move to the tracker, or explains why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.tracking() {
            None => CmdError::new("no_tracking", "this service does not track fibres").to_line(),
            Some(t) => match t.announce(self.announced) {
                Ok(pending) => {
                    tracing::info!(
                        rotation_deg = self.announced.rotation_deg,
                        translation_px = ?self.announced.translation_px,
                        "stage move announced"
                    );
                    serde_json::json!({ "ok": true, "pending": pending, "applies_from": "next frame" })
                        .to_string()
                }
                Err(e @ AnnounceError::Invalid(_)) => {
                    CmdError::bad_request(format!("stage_move: {e}")).to_line()
                }
                Err(e @ AnnounceError::TooMany) => CmdError::new("busy", e.to_string()).to_line(),
            },
        };
        conn.write_line(&line).await
    }
}
