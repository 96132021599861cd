//! `sim_jog`: moves the simulated camera's stage, so that a calibration
//! (`fibregrasp calibrate --jog-sim`) or a demo can move the scene as the
//! bench's stage would.
//!
//! `{"cmd":"sim_jog","position_stage_um":[1500,0]}` puts the stage at that
//! position (stage µm; it starts at 0, 0) and answers
//! `{"ok":true,"position_stage_um":[1500.0,0.0],"shown_from_seq":41}`: the
//! first frame that shows the stage there. Only a simulated camera in
//! `drift` mode has a stage; any other source (the camera, a replay)
//! answers `not_simulated`: a real stage is moved by the bench.
//! The server holds only the neutral [`SimStage`] cell, never the camera.
//!
//! It is not behind `server.allow_set_params`: it changes nothing the
//! bench acts on (a simulated scene, whose results carry `source_kind:
//! "sim"`), and the calibration against the demo should need no edit of
//! its configuration. The token, when set, guards it as every command.

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::context::{option, unknown_option, Context};
use crate::server::answer::Always;
use crate::server::connection::Connection;
use crate::server::error::{CmdError, ErrorCode};
use crate::source::sim::SimStage;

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

    /// The answer: the stage moved, or why not (`source_kind` for the message).
    pub fn answer(&self, stage: Option<&SimStage>, source_kind: &str) -> String {
        let Some(stage) = stage else {
            return CmdError::new(
                ErrorCode::NotSimulated,
                format!(
                    "sim_jog moves the simulated camera's stage; this service's source is \
                     `{source_kind}`, whose stage the bench moves (only [source] kind = \"sim\" \
                     in mode \"drift\" has a simulated stage)"
                ),
            )
            .to_line();
        };
        match stage.jog(self.position_stage_um) {
            Ok(j) => {
                tracing::info!(position_stage_um = ?j.position_um, "simulated stage jogged");
                serde_json::to_string(&SimJogAnswer {
                    ok: Always,
                    position_stage_um: j.position_um,
                    shown_from_seq: j.shown_from_seq,
                })
                .unwrap_or_default()
            }
            Err(message) => {
                CmdError::bad_request(format!("sim_jog: `position_stage_um` {message}")).to_line()
            }
        }
    }

    /// Moves the stage, or explains why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = self.answer(ctx.hub.sim_stage(), ctx.hub.source_kind());
        conn.write_line(&line).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> Result<SimJog, CmdError> {
        SimJog::from_options(serde_json::from_str(json).unwrap())
    }

    #[test]
    fn a_jog_moves_the_stage_and_says_from_which_frame() {
        let stage = SimStage::new();
        stage.for_frame(6);
        let jog = parse(r#"{"position_stage_um":[1500,-20.5]}"#).unwrap();
        let a: Value = serde_json::from_str(&jog.answer(Some(&stage), "sim")).unwrap();
        assert_eq!(a["ok"], true);
        assert_eq!(a["position_stage_um"], serde_json::json!([1500.0, -20.5]));
        assert_eq!(a["shown_from_seq"], 7);
        assert_eq!(stage.position(), ([1500.0, -20.5], 1));
    }

    #[test]
    fn a_source_without_a_simulated_stage_refuses() {
        let jog = parse(r#"{"position_stage_um":[0,0]}"#).unwrap();
        let a: Value = serde_json::from_str(&jog.answer(None, "gige")).unwrap();
        assert_eq!(a["error"]["code"], "not_simulated");
        let m = a["error"]["message"].as_str().unwrap();
        assert!(m.contains("`gige`") && m.contains("kind = \"sim\""), "{m}");
    }

    #[test]
    fn bad_options_are_named() {
        for (json, named) in [
            (r#"{}"#, "missing `position_stage_um`"),
            (r#"{"position_stage_um":[1]}"#, "`position_stage_um`"),
            (r#"{"position_stage_um":"here"}"#, "`position_stage_um`"),
            (r#"{"position_um":[1,2]}"#, "`position_um`"),
        ] {
            let e = parse(json).unwrap_err();
            assert_eq!(e.code, "bad_request", "{json}");
            assert!(e.message.contains(named), "{json}: {e}");
        }
        let far = parse(r#"{"position_stage_um":[0,1e9]}"#).unwrap();
        let a: Value = serde_json::from_str(&far.answer(Some(&SimStage::new()), "sim")).unwrap();
        assert_eq!(a["error"]["code"], "bad_request");
        assert!(a["error"]["message"]
            .as_str()
            .unwrap()
            .contains("position_stage_um"));
    }
}
