//! `attempt_end`: the grippers have lifted and left the view; what happened?
//!
//! `{"cmd":"attempt_end","track_id":7}` (or `"attempt":1`) waits for
//! `[attempts] settle_frames` frames analysed after the request, at most
//! `[attempts] end_timeout_s` (then `timeout`; the attempt is still judged
//! when its frames come, and `attempts` lists it), and answers the finished
//! attempt: `outcome` (`lifted`, `not_lifted`, `moved`), the pose `before`,
//! the fibre as `found` after (new pose, displacement, turn, whether still
//! graspable), the `disturbed` neighbours and the frame `seqs` compared.
//! Without an open attempt on that track it is `no_attempt`.

use schemars::JsonSchema;
use serde::Serialize;
use serde_json::{Map, Value};

use super::attempt_begin::{attempt_error, no_tracking, track_id};
use super::context::{option, unknown_option, Context};
use crate::attempt::Finished;
use crate::attempt_book::Which;
use crate::server::answer::Always;
use crate::server::connection::Connection;
use crate::server::error::{CmdError, ErrorCode};
use crate::server::shutdown::{Shutdown, ShutdownEvent, SHUTDOWN_LINE};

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

    /// Waits for the verdict and answers it.
    pub async fn apply(
        self,
        ctx: &Context,
        conn: &mut Connection,
        shutdown: &mut Shutdown,
    ) -> std::io::Result<()> {
        let Some(t) = ctx.hub.tracking() else {
            return conn.write_line(&no_tracking()).await;
        };
        let rx = match t.attempt_end(self.which) {
            Ok(rx) => rx,
            Err(e) => return conn.write_line(&attempt_error(e)).await,
        };
        let wait = t.attempt_end_timeout();
        let line = tokio::select! {
            got = tokio::time::timeout(wait, rx) => match got {
                Ok(Ok(finished)) => serde_json::to_string(&AttemptEndAnswer { ok: Always, finished })
                    .unwrap_or_default(),
                _ => CmdError::new(
                    ErrorCode::Timeout,
                    format!(
                        "the settle frames did not come within {} s ([attempts] end_timeout_s); \
                         the attempt is judged when they do (see {{\"cmd\":\"attempts\"}})",
                        wait.as_secs_f64()
                    ),
                )
                .to_line(),
            },
            _ = shutdown.recv() => {
                let goodbye = conn.write_line(SHUTDOWN_LINE);
                let _ = tokio::time::timeout(std::time::Duration::from_millis(200), goodbye).await;
                return Ok(());
            }
        };
        conn.write_line(&line).await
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
