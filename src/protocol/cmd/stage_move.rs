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

use super::options::{option, unknown_option};
use crate::protocol::answer::{Always, AppliesFrom};
use crate::protocol::error::CmdError;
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
}
