//! `attempt_end`: the grippers have lifted and left the view; what happened?
//!
//! `{"cmd":"attempt_end","track_id":7}` (or `"attempt":1`) waits for
//! `[attempts] settle_frames` frames analysed after the request, at most
//! `[attempts] end_timeout_s` (then `timeout`; the attempt is still judged
//! when its frames come, and `attempts` lists it), and answers the finished
//! attempt: `outcome` (`lifted`, `not_lifted`, `moved`), the pose `before`,
//! the fibre as `found` after (new pose, displacement, turn, whether still
//! graspable), the `disturbed` neighbours and the frame `seqs` compared.
//! With a log, `logged` says whether the attempt's line is on the disk
//! (`false`, with `log_error`: it waits in memory and is written when the
//! disk takes lines again). Without an open attempt on that track it is
//! `no_attempt`.

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::attempt_begin::track_id;
use super::options::{option, unknown_option};
use crate::attempt::Finished;
use crate::attempt_book::{Logged, Which};
use crate::protocol::answer::Always;
use crate::protocol::error::CmdError;
use crate::protocol::event::ShutdownEvent;

/// The request's options.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AttemptEnd {
    /// The attempt meant, by its target or its id.
    pub which: Which,
}

/// The request's options as the schema describes them (read by
/// [`AttemptEnd::from_options`]): exactly one of the two.
#[derive(JsonSchema)]
pub enum AttemptEndOptions {
    /// By the target's `track_id`.
    #[schemars(rename = "track_id")]
    TrackId(u64),
    /// By the attempt's id.
    #[schemars(rename = "attempt")]
    Attempt(u64),
}

/// What `attempt_end` answers but errors: the finished attempt, or (when
/// the service stops while it waits) the shutdown event.
#[derive(Serialize, JsonSchema)]
#[serde(untagged)]
pub enum AttemptEndLine {
    /// The finished attempt.
    Finished(Box<AttemptEndAnswer>),
    /// The service stops.
    Shutdown(ShutdownEvent),
}

/// The finished attempt, as `attempt_end` answers it.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct AttemptEndAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The outcome, the pose before, the fibre as found after, the
    /// neighbours disturbed.
    #[serde(flatten)]
    pub finished: Finished,
    /// Whether its line is in the log (with a log).
    #[serde(flatten)]
    pub logged: Logged,
}

impl AttemptEnd {
    /// Reads the options: exactly one of `track_id` and `attempt`.
    pub fn from_options(options: Map<String, Value>) -> Result<AttemptEnd, CmdError> {
        let mut which = None;
        for (key, v) in options {
            let w = match key.as_str() {
                "track_id" => Which::Track(track_id("attempt_end", v)?),
                "attempt" => Which::Attempt(option("attempt_end", "attempt", v)?),
                other => {
                    return Err(unknown_option(
                        "attempt_end",
                        other,
                        &["track_id", "attempt"],
                    ))
                }
            };
            if which.replace(w).is_some() {
                return Err(CmdError::bad_request(
                    "attempt_end: give `track_id` or `attempt`, not both",
                ));
            }
        }
        which.map(|which| AttemptEnd { which }).ok_or_else(|| {
            CmdError::bad_request(
                "attempt_end: missing `track_id` (or `attempt`), e.g. \
                 {\"cmd\":\"attempt_end\",\"track_id\":7}",
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_of_track_id_and_attempt_is_required() {
        let parse = |j: &str| AttemptEnd::from_options(serde_json::from_str(j).unwrap());
        assert_eq!(parse(r#"{"track_id":7}"#).unwrap().which, Which::Track(7));
        assert_eq!(parse(r#"{"attempt":2}"#).unwrap().which, Which::Attempt(2));
        for (json, named) in [
            (r#"{}"#, "missing `track_id`"),
            (r#"{"track_id":7,"attempt":2}"#, "not both"),
            (r#"{"attempt":"x"}"#, "`attempt`"),
            (r#"{"track":7}"#, "`track`"),
        ] {
            let e = parse(json).unwrap_err();
            assert_eq!(e.code, "bad_request", "{json}");
            assert!(e.message.contains(named), "{json}: {e}");
        }
    }
}
