//! `sim_place`: answering it. The request and its answer are the
//! protocol's ([`crate::protocol::cmd::sim_place`]).

use super::context::Context;
use super::pair_check::pair_error;
use crate::protocol::answer::Always;
use crate::protocol::cmd::sim_place::{SimPlaceAnswer, SimPlaceRequest};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;
use crate::source::sim::place::PlacePlay;

impl SimPlaceRequest {
    /// Asks the simulated camera for the put-down, or says why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = self.answer(ctx);
        conn.write_line(&line).await
    }

    fn answer(&self, ctx: &Context) -> String {
        let Some(place) = ctx.hub.sim_place() else {
            return CmdError::new(
                ErrorCode::NotSimulated,
                format!(
                    "sim_place plays on the simulated camera's drifting scene; this service's \
                     source is `{}`",
                    ctx.hub.source_kind()
                ),
            )
            .to_line();
        };
        let (_, planned) = match ctx.hub.pairs().find(self.lift, self.base) {
            Ok(found) => found,
            Err(e) => return pair_error(e),
        };
        let um = ctx
            .hub
            .latest()
            .map(|p| p.result.um_per_px)
            .filter(|um| um.is_finite() && *um > 0.0)
            .unwrap_or(1.0);
        let plan = &planned.pair;
        let base_at = planned.base_line.point_at(planned.base_line.length() / 2.0);
        let play = PlacePlay {
            from_px: plan.grasp_px,
            to_px: plan.place_px,
            turn_deg: self.turn_deg,
            shift_px: self.shift_um.map(|v| v / um),
            push_at_px: (self.push_base_um != [0.0, 0.0]).then_some(base_at),
            push_px: self.push_base_um.map(|v| v / um),
        };
        if let Err(m) = play.validate() {
            return CmdError::bad_request(format!("sim_place: {m}")).to_line();
        }
        match place.request(play) {
            Ok(placed) => {
                tracing::info!(
                    lift = self.lift,
                    base = self.base,
                    "simulated put-down asked for"
                );
                serde_json::to_string(&SimPlaceAnswer {
                    ok: Always,
                    shown_from_seq: placed.shown_from_seq,
                })
                .unwrap_or_default()
            }
            Err(m) => CmdError::new(ErrorCode::Busy, m).to_line(),
        }
    }
}
