//! `attempt_begin`: the bench is about to grasp fibre N.
//!
//! `{"cmd":"attempt_begin","track_id":7}` records the fibre's pose as last
//! seen (skeleton, grasp points, stage coordinates when calibrated) and the
//! tracks near it, and answers `{"ok":true,"attempt":1,"track_id":7,
//! "pose":{..},"neighbours":[3,9]}`, with a `warning` when the fibre is not
//! graspable, and with a log `"logged":true` once its begin is on the disk
//! (`false` and `log_error` when the disk did not take it: it waits in
//! memory). From then on the tracker holds the fibre and its neighbours
//! and results carry `"attempt_open": true`. A track never started is
//! `unknown_track`; one not seen now (lost, retired) is `track_lost`; one
//! already under an open attempt is `attempt_open`.

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::options::unknown_option;
use crate::attempt_book::Begun;
use crate::protocol::answer::Always;
use crate::protocol::error::CmdError;

/// The request's options (read by [`AttemptBegin::from_options`]; the
/// schema is derived from this type).
#[derive(Debug, Clone, Copy, PartialEq, Eq, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct AttemptBegin {
    /// The target's `track_id`.
    pub track_id: u64,
}

/// What `attempt_begin` answers when the attempt begins.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct AttemptBeginAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The attempt, its target's pose and the neighbours held.
    #[serde(flatten)]
    pub begun: Begun,
}

/// Reads a `track_id` option of command `name`.
pub fn track_id(name: &str, v: Value) -> Result<u64, CmdError> {
    serde_json::from_value::<u64>(v).map_err(|e| {
        CmdError::bad_request(format!(
            "{name}: `track_id` must be a track_id (a positive integer): {e}"
        ))
    })
}

impl AttemptBegin {
    /// Reads the options; an error names the option that is wrong or missing.
    pub fn from_options(options: Map<String, Value>) -> Result<AttemptBegin, CmdError> {
        let mut id = None;
        for (key, v) in options {
            match key.as_str() {
                "track_id" => id = Some(track_id("attempt_begin", v)?),
                other => return Err(unknown_option("attempt_begin", other, &["track_id"])),
            }
        }
        id.map(|track_id| AttemptBegin { track_id }).ok_or_else(|| {
            CmdError::bad_request(
                "attempt_begin: missing `track_id`, e.g. {\"cmd\":\"attempt_begin\",\"track_id\":7}",
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_track_id_is_required_and_named_when_wrong() {
        let parse = |j: &str| AttemptBegin::from_options(serde_json::from_str(j).unwrap());
        assert_eq!(parse(r#"{"track_id":7}"#), Ok(AttemptBegin { track_id: 7 }));
        for (json, named) in [
            (r#"{}"#, "missing `track_id`"),
            (r#"{"track_id":"7"}"#, "`track_id`"),
            (r#"{"track_id":-2}"#, "`track_id`"),
            (r#"{"id":7}"#, "`id`"),
        ] {
            let e = parse(json).unwrap_err();
            assert_eq!(e.code, "bad_request", "{json}");
            assert!(e.message.contains(named), "{json}: {e}");
        }
    }
}
