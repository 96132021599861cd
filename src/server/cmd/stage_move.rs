//! `stage_move`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::stage_move`]).

use super::context::Context;
use crate::calibration::Calibration;
use crate::hub::tracking::AnnounceError;
use crate::protocol::answer::{Always, AppliesFrom};
use crate::protocol::cmd::stage_move::{StageMoveAnswer, StageMoveRequest, Units};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;
use crate::track::StageMove as Move;

impl StageMoveRequest {
    /// The move in the image's terms, converting stage units through
    /// `calibration`.
    pub fn to_pixels(&self, calibration: &Calibration) -> Result<Move, CmdError> {
        let bad = |e: crate::validate::ParamError| {
            CmdError::bad_request(format!("stage_move: `{}` {}", e.key, e.message))
        };
        match self.units()? {
            Units::Px => {
                let m = Move {
                    rotation_deg: self.rotation_deg,
                    center_px: self.center_px,
                    translation_px: self.translation_px.unwrap_or([0.0, 0.0]),
                };
                m.validate().map_err(bad)?;
                Ok(m)
            }
            Units::Stage if calibration.px_to_stage_um.is_none() => Err(CmdError::new(
                ErrorCode::NoCalibration,
                "stage_move in stage units needs the pixel -> stage calibration \
                 ([calibration] px_to_stage_um in the configuration); without it, \
                 give rotation_deg with center_px and translation_px in pixels",
            )),
            Units::Stage => calibration
                .stage_move_to_px(
                    self.rotation_deg,
                    self.center_stage_um,
                    self.translation_stage_um.unwrap_or([0.0, 0.0]),
                )
                .map_err(bad),
        }
    }

    /// Passes the move to the tracker, or explains why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match ctx.hub.tracking() {
            None => {
                CmdError::new(ErrorCode::NoTracking, "this service does not track fibres").to_line()
            }
            Some(t) => match self.to_pixels(t.calibration()) {
                Err(e) => e.to_line(),
                Ok(announced) => match t.announce(announced) {
                    Ok(taken) => {
                        tracing::info!(
                            rotation_deg = announced.rotation_deg,
                            center_px = ?announced.center_px,
                            translation_px = ?announced.translation_px,
                            units = ?self.units().ok(),
                            "stage move announced"
                        );
                        serde_json::to_string(&StageMoveAnswer {
                            ok: Always,
                            pending: taken.pending,
                            applies_from: AppliesFrom::NextFrame,
                            applies_after_seq: taken.after_seq,
                            move_px: announced,
                        })
                        .unwrap_or_default()
                    }
                    Err(e @ AnnounceError::Invalid(_)) => {
                        CmdError::bad_request(format!("stage_move: {e}")).to_line()
                    }
                    Err(e @ AnnounceError::TooMany) => {
                        CmdError::new(ErrorCode::Busy, e.to_string()).to_line()
                    }
                },
            },
        };
        conn.write_line(&line).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> StageMoveRequest {
        StageMoveRequest::from_options(serde_json::from_str(json).unwrap()).unwrap()
    }

    fn parse_error(json: &str) -> CmdError {
        StageMoveRequest::from_options(serde_json::from_str(json).unwrap()).unwrap_err()
    }

    #[test]
    fn moves_in_pixels_need_no_calibration() {
        let m = parse(r#"{"rotation_deg":30,"center_px":[1,2]}"#);
        assert_eq!(m.units(), Ok(Units::Px));
        let px = m.to_pixels(&Calibration::default()).unwrap();
        assert_eq!(
            px,
            Move {
                rotation_deg: 30.0,
                center_px: Some([1.0, 2.0]),
                translation_px: [0.0, 0.0]
            }
        );
        let e = parse(r#"{"rotation_deg":1e9}"#)
            .to_pixels(&Calibration::default())
            .unwrap_err();
        assert!(e.message.contains("rotation_deg"), "{e}");
    }

    #[test]
    fn moves_in_stage_units_go_through_the_calibration() {
        let cal = Calibration {
            px_to_stage_um: Some([[11.0, 0.0, 0.0], [0.0, -11.0, 0.0]]),
            gripper_axis_deg: None,
        };
        let m = parse(
            r#"{"rotation_deg":30,"center_stage_um":[1100,-2200],"translation_stage_um":[110,0]}"#,
        );
        assert_eq!(m.units(), Ok(Units::Stage));
        let px = m.to_pixels(&cal).unwrap();
        assert!((px.rotation_deg + 30.0).abs() < 1e-9, "{px:?}");
        assert_eq!(px.center_px, Some([100.0, 200.0]));
        assert_eq!(px.translation_px, [10.0, 0.0]);
        // A pure turn in stage degrees says so with `units`.
        let turn = parse(r#"{"units":"stage","rotation_deg":15}"#)
            .to_pixels(&cal)
            .unwrap();
        assert!((turn.rotation_deg + 15.0).abs() < 1e-9, "{turn:?}");
        assert_eq!(turn.center_px, None);
    }

    #[test]
    fn stage_units_without_a_calibration_or_mixed_units_are_refused() {
        let e = parse(r#"{"rotation_deg":30,"center_stage_um":[0,0]}"#)
            .to_pixels(&Calibration::default())
            .unwrap_err();
        assert_eq!(e.code, "no_calibration");
        assert!(e.message.contains("px_to_stage_um"), "{e}");
        for mixed in [
            r#"{"center_px":[0,0],"translation_stage_um":[1,1]}"#,
            r#"{"units":"px","center_stage_um":[0,0]}"#,
            r#"{"units":"stage","translation_px":[0,0]}"#,
        ] {
            let e = parse(mixed).units().unwrap_err();
            assert_eq!(e.code, "bad_request", "{mixed}");
        }
    }

    #[test]
    fn malformed_options_are_named() {
        for (json, named) in [
            (r#"{"units":"mm"}"#, "`units`"),
            (r#"{"rotation_deg":"30"}"#, "`rotation_deg`"),
            (r#"{"center_px":[1]}"#, "`center_px`"),
            (r#"{"translation_px":{"x":1}}"#, "`translation_px`"),
            (r#"{"center_stage_um":"here"}"#, "`center_stage_um`"),
            (
                r#"{"translation_stage_um":[1,2,3]}"#,
                "`translation_stage_um`",
            ),
            (r#"{"rotation":30}"#, "`rotation`"),
        ] {
            let e = parse_error(json);
            assert_eq!(e.code, "bad_request", "{json}");
            assert!(e.message.contains(named), "{json}: {e}");
        }
    }
}
