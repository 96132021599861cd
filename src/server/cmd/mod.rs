//! The commands, one per file (as mini-redis' `cmd/`), with [`unknown`]
//! for the rest: each executes its request, read into the protocol's type
//! ([`crate::protocol::cmd`]). What the commands share — their
//! [`Context`] — is in [`context`].
//!
//! To add a command: its request and answer in a file of
//! [`crate::protocol::cmd`], an `apply` in a file here, a variant of
//! [`Command`], and its name in [`CommandName`] (the one list, which
//! `fibregrasp query` also takes).

use serde_json::Value;

use super::connection::Connection;
use super::shutdown::Shutdown;
use crate::protocol::error::CmdError;
use crate::secret::same_secret;

pub mod attempt_begin;
pub mod attempt_end;
pub mod attempts;
pub mod context;
pub mod latest;
mod newer_frame;
pub mod pair_check;
pub mod pairs;
pub mod params;
pub mod population;
pub mod set_params;
pub mod sim_grasp;
pub mod sim_jog;
pub mod sim_place;
pub mod snapshot;
pub mod stage_move;
pub mod status;
pub mod strict_json;
pub mod subscribe;
pub mod track;
pub mod unknown;

use crate::protocol::cmd as request;
use crate::protocol::cmd::options::options;
use crate::protocol::command::CommandName;
pub use context::Context;

/// Every command's name (see [`CommandName`]), for the `unknown_command`
/// message.
pub const NAMES: &[&str] = &CommandName::NAMES;

/// A parsed request.
#[derive(Debug)]
pub enum Command {
    /// The latest result.
    Latest(request::latest::Latest),
    /// Results as they come.
    Subscribe(request::subscribe::Subscribe),
    /// Source state and counters.
    Status(request::status::StatusRequest),
    /// The parameters in use.
    Params(request::params::Params),
    /// Change parameters live.
    SetParams(request::set_params::SetParams),
    /// A picture of the latest frame.
    Snapshot(request::snapshot::Snapshot),
    /// Announce a move of the stage to the tracker.
    StageMove(request::stage_move::StageMoveRequest),
    /// Where a tracked fibre is now.
    Track(request::track::Track),
    /// Move the simulated camera's stage.
    SimJog(request::sim_jog::SimJog),
    /// A grasp attempt begins.
    AttemptBegin(request::attempt_begin::AttemptBegin),
    /// A grasp attempt ends: its outcome.
    AttemptEnd(request::attempt_end::AttemptEnd),
    /// The open and recent attempts.
    Attempts(request::attempts::AttemptsRequest),
    /// The simulated camera plays a grasp.
    SimGrasp(request::sim_grasp::SimGraspRequest),
    /// Fibre pairs for bonds.
    Pairs(request::pairs::PairsRequest),
    /// The check of a pair put down.
    PairCheck(request::pair_check::PairCheckRequest),
    /// The simulated camera puts a pair's A down.
    SimPlace(request::sim_place::SimPlaceRequest),
    /// The population statistics of the fibres seen.
    Population(request::population::PopulationRequest),
    /// A command that does not exist.
    Unknown(unknown::Unknown),
}

impl Command {
    /// Parses one request line (of a server without a token).
    pub fn parse(line: &str) -> Result<Command, CmdError> {
        Self::parse_authorised(line, None)
    }

    /// Parses one request line; when the server has a `token`, the request
    /// must carry it as `"token"` (any other request is `unauthorized`). A
    /// token sent to a server without one is ignored. A key given twice, at
    /// any depth, is `bad_request`: which of the two counts would otherwise
    /// depend on the reader.
    pub fn parse_authorised(line: &str, token: Option<&str>) -> Result<Command, CmdError> {
        let value = strict_json::parse(line).map_err(|e| match e.classify() {
            serde_json::error::Category::Data => CmdError::bad_request(e.to_string()),
            _ => CmdError::bad_json(e),
        })?;
        let Value::Object(mut obj) = value else {
            return Err(CmdError::bad_request(
                "a request is a JSON object such as {\"cmd\":\"latest\"}",
            ));
        };
        let given = obj.remove("token");
        if let Some(want) = token {
            let ok = matches!(&given, Some(Value::String(g)) if same_secret(g.as_bytes(), want.as_bytes()));
            if !ok {
                return Err(CmdError::unauthorized());
            }
        }
        let name = match obj.remove("cmd") {
            Some(Value::String(s)) => s,
            Some(_) => return Err(CmdError::bad_request("`cmd` must be a string")),
            None => {
                return Err(CmdError::bad_request(
                    "missing `cmd`, e.g. {\"cmd\":\"latest\"}",
                ))
            }
        };
        let Some(known) = CommandName::from_name(&name) else {
            return Ok(Command::Unknown(unknown::Unknown::new(name, NAMES)));
        };
        Ok(match known {
            CommandName::Latest => Command::Latest(options(&name, obj)?),
            CommandName::Subscribe => Command::Subscribe(options(&name, obj)?),
            CommandName::Status => Command::Status(options(&name, obj)?),
            CommandName::Params => Command::Params(options(&name, obj)?),
            CommandName::SetParams => Command::SetParams(options(&name, obj)?),
            CommandName::Snapshot => {
                Command::Snapshot(request::snapshot::Snapshot::from_options(obj)?)
            }
            CommandName::StageMove => {
                Command::StageMove(request::stage_move::StageMoveRequest::from_options(obj)?)
            }
            CommandName::Track => Command::Track(request::track::Track::from_options(obj)?),
            CommandName::SimJog => Command::SimJog(request::sim_jog::SimJog::from_options(obj)?),
            CommandName::AttemptBegin => {
                Command::AttemptBegin(request::attempt_begin::AttemptBegin::from_options(obj)?)
            }
            CommandName::AttemptEnd => {
                Command::AttemptEnd(request::attempt_end::AttemptEnd::from_options(obj)?)
            }
            CommandName::Attempts => Command::Attempts(options(&name, obj)?),
            CommandName::SimGrasp => Command::SimGrasp(options(&name, obj)?),
            CommandName::Pairs => Command::Pairs(options(&name, obj)?),
            CommandName::PairCheck => Command::PairCheck(options(&name, obj)?),
            CommandName::SimPlace => Command::SimPlace(options(&name, obj)?),
            CommandName::Population => {
                Command::Population(request::population::PopulationRequest::from_options(obj)?)
            }
        })
    }

    /// Which command it is; `None` for one that does not exist.
    pub fn known(&self) -> Option<CommandName> {
        Some(match self {
            Command::Latest(_) => CommandName::Latest,
            Command::Subscribe(_) => CommandName::Subscribe,
            Command::Status(_) => CommandName::Status,
            Command::Params(_) => CommandName::Params,
            Command::SetParams(_) => CommandName::SetParams,
            Command::Snapshot(_) => CommandName::Snapshot,
            Command::StageMove(_) => CommandName::StageMove,
            Command::Track(_) => CommandName::Track,
            Command::SimJog(_) => CommandName::SimJog,
            Command::AttemptBegin(_) => CommandName::AttemptBegin,
            Command::AttemptEnd(_) => CommandName::AttemptEnd,
            Command::Attempts(_) => CommandName::Attempts,
            Command::SimGrasp(_) => CommandName::SimGrasp,
            Command::Pairs(_) => CommandName::Pairs,
            Command::PairCheck(_) => CommandName::PairCheck,
            Command::SimPlace(_) => CommandName::SimPlace,
            Command::Population(_) => CommandName::Population,
            Command::Unknown(_) => return None,
        })
    }

    /// The command's name as requests give it (`unknown` for one that does
    /// not exist), for counting requests.
    pub fn name(&self) -> &'static str {
        self.known().map_or("unknown", CommandName::as_str)
    }

    /// Runs the command, writing its response(s) to the connection.
    pub async fn apply(
        self,
        ctx: &Context,
        conn: &mut Connection,
        shutdown: &mut Shutdown,
    ) -> std::io::Result<()> {
        match self {
            Command::Latest(c) => c.apply(ctx, conn, shutdown).await,
            Command::Subscribe(c) => c.apply(ctx, conn, shutdown).await,
            Command::Status(c) => c.apply(ctx, conn).await,
            Command::Params(c) => c.apply(ctx, conn).await,
            Command::SetParams(c) => c.apply(ctx, conn).await,
            Command::Snapshot(c) => c.apply(ctx, conn).await,
            Command::StageMove(c) => c.apply(ctx, conn).await,
            Command::Track(c) => c.apply(ctx, conn).await,
            Command::SimJog(c) => c.apply(ctx, conn).await,
            Command::AttemptBegin(c) => c.apply(ctx, conn).await,
            Command::AttemptEnd(c) => c.apply(ctx, conn, shutdown).await,
            Command::Attempts(c) => c.apply(ctx, conn).await,
            Command::SimGrasp(c) => c.apply(ctx, conn).await,
            Command::Pairs(c) => c.apply(ctx, conn).await,
            Command::PairCheck(c) => c.apply(ctx, conn, shutdown).await,
            Command::SimPlace(c) => c.apply(ctx, conn).await,
            Command::Population(c) => c.apply(ctx, conn).await,
            Command::Unknown(c) => c.apply(conn).await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_parse_with_their_options() {
        match Command::parse(r#"{"cmd":"latest","graspable_only":true,"min_seq":4}"#).unwrap() {
            Command::Latest(l) => assert_eq!((l.graspable_only, l.min_seq), (true, Some(4))),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            Command::parse(r#"{"cmd":"status"}"#),
            Ok(Command::Status(_))
        ));
    }

    #[test]
    fn tracking_requests_parse() {
        match Command::parse(r#"{"cmd":"stage_move","rotation_deg":30,"center_px":[1,2]}"#) {
            Ok(Command::StageMove(m)) => {
                assert_eq!(m.rotation_deg, 30.0);
                assert_eq!(m.center_px, Some([1.0, 2.0]));
                assert_eq!(m.translation_px, None);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            Command::parse(r#"{"cmd":"track","id":7}"#),
            Ok(Command::Track(t)) if t.id == 7
        ));
        let e = Command::parse(r#"{"cmd":"stage_move","rotation":30}"#).unwrap_err();
        assert!(e.message.contains("rotation"), "{e}");
        let e = Command::parse(r#"{"cmd":"track"}"#).unwrap_err();
        assert!(e.message.contains("id"), "{e}");
    }

    #[test]
    fn every_command_of_the_list_is_known() {
        for c in CommandName::ALL {
            // Without its options a command may be a bad request, never unknown.
            match Command::parse(&format!(r#"{{"cmd":"{c}"}}"#)) {
                Ok(command) => assert_eq!(command.known(), Some(c)),
                Err(e) => assert_eq!(e.code, "bad_request", "{c}: {e}"),
            }
        }
    }

    #[test]
    fn bad_requests_get_their_codes() {
        let code = |line: &str| Command::parse(line).unwrap_err().code;
        assert_eq!(code("{not json"), "bad_json");
        assert_eq!(code("[1,2]"), "bad_request");
        assert_eq!(code(r#"{"nocmd":1}"#), "bad_request");
        match Command::parse(r#"{"cmd":"fly"}"#) {
            Ok(Command::Unknown(u)) => {
                assert_eq!(u.error().code, "unknown_command");
                assert!(u.error().message.contains("latest"), "{}", u.error());
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(code(r#"{"cmd":"latest","min_seq":"x"}"#), "bad_request");
        let auth = |line: &str| Command::parse_authorised(line, Some("s3cret"));
        assert_eq!(
            auth(r#"{"cmd":"status"}"#).unwrap_err().code,
            "unauthorized"
        );
        assert_eq!(
            auth(r#"{"cmd":"status","token":"s3cre"}"#)
                .unwrap_err()
                .code,
            "unauthorized"
        );
        assert_eq!(
            auth(r#"{"cmd":"status","token":7}"#).unwrap_err().code,
            "unauthorized"
        );
        assert!(matches!(
            auth(r#"{"cmd":"status","token":"s3cret"}"#),
            Ok(Command::Status(_))
        ));
        assert!(matches!(
            Command::parse(r#"{"cmd":"status","token":"x"}"#),
            Ok(Command::Status(_))
        ));
        let e = Command::parse(r#"{"cmd":"latest","bogus":1}"#).unwrap_err();
        assert!(e.message.contains("bogus"), "{e}");
    }

    #[test]
    fn a_key_given_twice_is_refused_whichever_comes_first() {
        let auth = |line: &str| Command::parse_authorised(line, Some("s3cret"));
        for line in [
            r#"{"cmd":"status","token":"bad","token":"s3cret"}"#,
            r#"{"cmd":"status","token":"s3cret","token":"bad"}"#,
            r#"{"cmd":"status","token":"s3cret","token":"s3cret"}"#,
            r#"{"cmd":"latest","cmd":"status","token":"s3cret"}"#,
        ] {
            let e = auth(line).unwrap_err();
            assert_eq!(e.code, "bad_request", "{line}: {e}");
            assert!(e.message.contains("duplicate key"), "{line}: {e}");
        }
        let e = Command::parse(r#"{"cmd":"set_params","params":{"threshold":1,"threshold":2}}"#)
            .unwrap_err();
        assert!(e.message.contains("`threshold`"), "{e}");
    }

    #[test]
    fn an_unknown_command_is_echoed_shortened() {
        let long = "x".repeat(65536);
        let Ok(Command::Unknown(u)) = Command::parse(&format!(r#"{{"cmd":"{long}"}}"#)) else {
            panic!("not an unknown command")
        };
        let message = u.error().message;
        assert!(message.len() < 400, "{} bytes", message.len());
        assert!(
            message.contains(&format!("{}…", "x".repeat(64))),
            "{message}"
        );
        assert!(message.contains("latest"), "{message}");
    }

    /// The options an error message lists as known: after `known: `
    /// (the commands that read their options one by one), or in backticks
    /// (serde's `expected one of ...`), `skip` aside.
    fn quoted(message: &str, skip: &str) -> Vec<String> {
        let mut names: Vec<String> = match message.split_once("known: ") {
            Some((_, list)) => list.split(", ").map(str::to_string).collect(),
            None => message
                .split('`')
                .skip(1)
                .step_by(2)
                .map(str::to_string)
                .collect(),
        };
        names.retain(|n| n != skip);
        names.sort();
        names.dedup();
        names
    }

    /// The option names a request's schema allows, `cmd` and `token` aside.
    fn options_of(schema: &Value) -> Vec<String> {
        let shapes = match schema.get("oneOf").and_then(Value::as_array) {
            Some(shapes) => shapes.clone(),
            None => vec![schema.clone()],
        };
        let mut names: Vec<String> = shapes
            .iter()
            .filter_map(|s| s.get("properties").and_then(Value::as_object))
            .flat_map(|p| p.keys().cloned())
            .filter(|k| k != "cmd" && k != "token")
            .collect();
        names.sort();
        names.dedup();
        names
    }

    #[test]
    fn each_request_schema_allows_exactly_the_options_the_server_reads() {
        for c in CommandName::ALL {
            let schema = crate::protocol::schema::request(c);
            assert_eq!(
                schema
                    .pointer("/additionalProperties")
                    .or_else(|| schema.pointer("/oneOf/0/additionalProperties")),
                Some(&Value::Bool(false)),
                "{c}: other keys are refused"
            );
            // The server names the options it knows when it refuses one.
            let e = Command::parse(&format!(r#"{{"cmd":"{c}","zz_unknown":1}}"#))
                .expect_err("an unknown option is refused");
            assert_eq!(e.code, "bad_request", "{c}: {e}");
            let known = quoted(&e.message, "zz_unknown");
            assert_eq!(options_of(&schema), known, "{c}: {}", e.message);
        }
    }
}
