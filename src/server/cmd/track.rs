//! `track`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::track`]).

use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::track::{Track, TrackAnswer};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;
use crate::track::TrackState;

impl Track {
    /// Answers with the track's state.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.tracking() {
            None => {
                CmdError::new(ErrorCode::NoTracking, "this service does not track fibres").to_line()
            }
            Some(t) => match t.track(self.id) {
                (TrackState::Unknown, seq) => CmdError::new(
                    ErrorCode::UnknownTrack,
                    match seq {
                        Some(seq) => format!(
                            "no track {} was ever started (as of frame {seq}); ids come from \
                             the objects' `track_id`",
                            self.id
                        ),
                        None => format!("no track {}: no frame has been tracked yet", self.id),
                    },
                )
                .to_line(),
                (state, seq) => serde_json::to_string(&TrackAnswer {
                    ok: Always,
                    id: self.id,
                    seq,
                    track: state,
                })
                .unwrap_or_default(),
            },
        };
        conn.write_line(&line).await
    }
}
