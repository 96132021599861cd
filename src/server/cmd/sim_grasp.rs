//! `sim_grasp`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::sim_grasp`]).

use super::attempt_begin::no_tracking;
use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::sim_grasp::{SimGraspAnswer, SimGraspRequest};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;
use crate::source::sim::grasp::GraspPlay;
use crate::track::TrackState;

impl SimGraspRequest {
    /// Asks the simulated camera for the play, or says why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = self.answer(ctx);
        conn.write_line(&line).await
    }

    fn answer(&self, ctx: &Context) -> String {
        let Some(grasp) = ctx.hub.sim_grasp() else {
            return CmdError::new(
                ErrorCode::NotSimulated,
                format!(
                    "sim_grasp plays on the simulated camera's drifting scene; this service's \
                     source is `{}`",
                    ctx.hub.source_kind()
                ),
            )
            .to_line();
        };
        let Some(t) = ctx.hub.tracking() else {
            return no_tracking();
        };
        let at_px = match t.track(self.track_id).0 {
            TrackState::Active(r) => r.predicted_center_px,
            TrackState::Unknown => {
                return CmdError::new(
                    ErrorCode::UnknownTrack,
                    format!("no track {} was ever started", self.track_id),
                )
                .to_line()
            }
            _ => {
                return CmdError::new(
                    ErrorCode::TrackLost,
                    format!("track {} is not seen now", self.track_id),
                )
                .to_line()
            }
        };
        let play = GraspPlay {
            at_px,
            action: self.action,
            push_um: self.push_um,
            turn_deg: self.turn_deg,
            nudge_um: self.nudge_um,
            neighbour_um: self.neighbour_um,
            jaw_frames: self.jaw_frames,
        };
        if let Err(m) = play.validate() {
            return CmdError::bad_request(format!("sim_grasp: {m}")).to_line();
        }
        match grasp.request(play) {
            Ok(scheduled) => serde_json::to_string(&SimGraspAnswer {
                ok: Always,
                scheduled,
            })
            .unwrap_or_default(),
            Err(m) => CmdError::new(ErrorCode::Busy, m).to_line(),
        }
    }
}
