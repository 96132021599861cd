//! `stage_move`: the bench announces a move of the stage, so the tracker
//! predicts every fibre through it.
//!
//! In pixels:
//! `{"cmd":"stage_move","rotation_deg":30,"center_px":[1226,1028],"translation_px":[0,0]}`:
//! the scene turned by `rotation_deg` (image degrees, from +x towards +y, i.e.
//! clockwise on screen) about `center_px` (default: the ring's centre in the
//! next frame), then shifted by `translation_px`.
//!
//! In stage units, through the configured calibration (`[calibration]
//! px_to_stage_um`):
//! `{"cmd":"stage_move","units":"stage","rotation_deg":30,"center_stage_um":[0,0],"translation_stage_um":[500,0]}`:
//! `rotation_deg` is then in stage coordinates (from +X towards +Y, as
//! `table_rotation_deg`), the centre and shift in stage µm. Giving
//! `center_stage_um` or `translation_stage_um` implies `"units":"stage"`;
//! pixel and stage fields do not mix.
//!
//! A move applies to the next frame analysed; the tracker checks it against
//! the fibres, so a slightly wrong announcement does not lose the ids.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::context::{option, unknown_option, Context};
use crate::calibration::Calibration;
use crate::hub::tracking::AnnounceError;
use crate::server::answer::{Always, AppliesFrom};
use crate::server::connection::Connection;
use crate::server::error::{CmdError, ErrorCode};
use crate::track::StageMove as Move;

/// The units a move is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    /// Image pixels and image degrees.
    Px,
    /// Stage µm and stage degrees, through the calibration.
    Stage,
}

/// The request's options: a move in pixels or in stage units (read by
/// [`StageMoveRequest::from_options`]; the schema is derived from this type).
#[derive(Debug, Clone, Default, PartialEq, JsonSchema)]
#[schemars(deny_unknown_fields, default)]
pub struct StageMoveRequest {
    /// `px` (the default) or `stage`.
    pub units: Option<Units>,
    /// The turn, in image degrees (`px`) or stage degrees (`stage`).
    pub rotation_deg: f64,
    /// Centre of the turn in pixels.
    pub center_px: Option<[f64; 2]>,
    /// Shift after the turn in pixels.
    pub translation_px: Option<[f64; 2]>,
    /// Centre of the turn in stage µm.
    pub center_stage_um: Option<[f64; 2]>,
    /// Shift after the turn in stage µm.
    pub translation_stage_um: Option<[f64; 2]>,
}

/// What `stage_move` answers when the tracker takes the move.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct StageMoveAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// Moves waiting for the next frame, this one included.
    pub pending: usize,
    /// Always `next frame`.
    pub applies_from: AppliesFrom,
    /// The last frame tracked before the move: it applies to the first
    /// frame after this one (`null`: to the first frame).
    pub applies_after_seq: Option<u64>,
    /// The move in the image's terms, as the tracker takes it.
    pub move_px: Move,
}

/// The options, for messages.
const OPTIONS: &[&str] = &[
    "rotation_deg",
    "center_px",
    "translation_px",
    "units",
    "center_stage_um",
    "translation_stage_um",
];

impl StageMoveRequest {
    /// Reads the options (the request without `cmd`); an error names the
    /// option that is wrong.
    pub fn from_options(options: Map<String, Value>) -> Result<StageMoveRequest, CmdError> {
        let mut m = StageMoveRequest::default();
        for (key, v) in options {
            match key.as_str() {
                "rotation_deg" => m.rotation_deg = option("stage_move", &key, v)?,
                "center_px" => m.center_px = option("stage_move", &key, v)?,
                "translation_px" => m.translation_px = option("stage_move", &key, v)?,
                "units" => m.units = option("stage_move", &key, v)?,
                "center_stage_um" => m.center_stage_um = option("stage_move", &key, v)?,
                "translation_stage_um" => m.translation_stage_um = option("stage_move", &key, v)?,
                other => return Err(unknown_option("stage_move", other, OPTIONS)),
            }
        }
        Ok(m)
    }

    /// The units this move is given in, or why they are unclear.
    pub fn units(&self) -> Result<Units, CmdError> {
        let px = self.center_px.is_some() || self.translation_px.is_some();
        let stage = self.center_stage_um.is_some() || self.translation_stage_um.is_some();
        match (self.units, px, stage) {
            (_, true, true) => Err(CmdError::bad_request(
                "stage_move: give center_px/translation_px (pixels) or \
                 center_stage_um/translation_stage_um (stage units), not both",
            )),
            (Some(Units::Px), _, true) => Err(CmdError::bad_request(
                "stage_move: \"units\":\"px\" with center_stage_um/translation_stage_um; \
                 use \"units\":\"stage\"",
            )),
            (Some(Units::Stage), true, _) => Err(CmdError::bad_request(
                "stage_move: \"units\":\"stage\" with center_px/translation_px; \
                 use center_stage_um/translation_stage_um",
            )),
            (Some(u), _, _) => Ok(u),
            (None, _, true) => Ok(Units::Stage),
            (None, _, false) => Ok(Units::Px),
        }
    }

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
