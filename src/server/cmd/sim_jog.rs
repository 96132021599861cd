//! `sim_jog`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::sim_jog`]).

use super::context::Context;
use crate::protocol::answer::Always;
use crate::protocol::cmd::sim_jog::{SimJog, SimJogAnswer};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;
use crate::source::sim::SimStage;

impl SimJog {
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
                    from_stage_um: j.from_um,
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
    use serde_json::Value;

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
