//! `sim_jog`: moves the simulated camera's stage, so that a calibration
//! (`fibregrasp calibrate --jog-sim`) or a demo can move the scene as the
//! bench's stage would.
//!
//! `{"cmd":"sim_jog","position_stage_um":[1500,0]}` puts the stage at that
//! position (stage µm; it starts at 0, 0) and answers
//! `{"ok":true,"position_stage_um":[1500.0,0.0],"from_stage_um":[0.0,0.0],"shown_from_seq":41}`: the
//! first frame that shows the stage there. Only a simulated camera in
//! `drift` mode has a stage; any other source (the camera, a replay)
//! answers `not_simulated`: a real stage is moved by the bench.
//! The server holds only the neutral [`SimStage`](crate::source::sim::SimStage) cell, never the camera.
//!
//! It is not behind `server.allow_set_params`: it changes nothing the
//! bench acts on (a simulated scene, whose results carry `source_kind:
//! "sim"`), and the calibration against the demo should need no edit of
//! its configuration. The token, when set, guards it as every command.

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::options::{option, unknown_option};
use crate::protocol::answer::Always;
use crate::protocol::error::CmdError;

/// The request's options (read by [`SimJog::from_options`]; the schema is
/// derived from this type).
#[derive(Debug, Clone, Copy, PartialEq, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct SimJog {
    /// Where the stage goes (µm).
    pub position_stage_um: [f64; 2],
}

/// What `sim_jog` answers when the stage moved.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct SimJogAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// Where the stage stands now (µm).
    pub position_stage_um: [f64; 2],
    /// Where it stood before this move (µm), so that a client can put it
    /// back (`calibrate --jog-sim` does when it ends).
    pub from_stage_um: [f64; 2],
    /// The first frame that shows it there.
    pub shown_from_seq: u64,
}

impl SimJog {
    /// Reads the options (the request without `cmd`); an error names the
    /// option that is wrong or missing.
    pub fn from_options(options: Map<String, Value>) -> Result<SimJog, CmdError> {
        let mut at = None;
        for (key, v) in options {
            match key.as_str() {
                "position_stage_um" => at = Some(option("sim_jog", &key, v)?),
                other => return Err(unknown_option("sim_jog", other, &["position_stage_um"])),
            }
        }
        match at {
            Some(position_stage_um) => Ok(SimJog { position_stage_um }),
            None => Err(CmdError::bad_request(
                "sim_jog: missing `position_stage_um`, e.g. \
                 {\"cmd\":\"sim_jog\",\"position_stage_um\":[1500,0]}",
            )),
        }
    }
}
