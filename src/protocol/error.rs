//! The error line `{"error":{"code":"...","message":"..."},"ok":false}`,
//! written once for every speaker of the protocol — the TCP server, the
//! live page and the annotation page — and the one list of its codes.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::answer::Always;

/// Every error code the service answers with, by its wire name: the one
/// list, used by the server, the web page, `query` and the reference's table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The request line is not JSON (or not UTF-8 text).
    BadJson,
    /// JSON, but not a request this server understands (not an object,
    /// bad or unknown options).
    BadRequest,
    /// A `cmd` that does not exist.
    UnknownCommand,
    /// The request lacks the configured token, or carries another.
    Unauthorized,
    /// A request line over `server.max_line_bytes`.
    LineTooLong,
    /// The server already serves `server.max_clients` clients (or the page
    /// its `web.max_connections` connections).
    TooManyClients,
    /// The client sent nothing for `server.idle_timeout_s`.
    IdleTimeout,
    /// The server was full and closed this connection to make room for a
    /// newcomer: the subscription furthest behind, or the longest idle.
    Evicted,
    /// A subscription that could not take results for
    /// `server.subscriber_lag_ms`.
    Lagging,
    /// A request on a connection that is a subscription (one-way).
    Subscribed,
    /// No frame analysed yet.
    NoResult,
    /// No frame newer than `min_seq` came in time.
    Timeout,
    /// `set_params` while `server.allow_set_params` is off.
    Forbidden,
    /// `set_params` with a value out of range (named).
    InvalidParams,
    /// A tracking command to a service that does not track.
    NoTracking,
    /// A `track_id` the tracker never gave out.
    UnknownTrack,
    /// `attempt_begin` on a track that is lost or retired.
    TrackLost,
    /// `attempt_begin` on a track already under an open attempt.
    AttemptOpen,
    /// `attempt_end` without an open attempt on that track (or of that id).
    NoAttempt,
    /// `pair_check` or `sim_place` on a pair `pairs` never proposed.
    UnknownPair,
    /// Stage units without `[calibration] px_to_stage_um`.
    NoCalibration,
    /// `sim_jog` to a service whose source has no simulated stage.
    NotSimulated,
    /// Too many stage moves waiting for a frame, or too many pictures
    /// waiting to be drawn (of this client, or in all).
    Busy,
    /// The page already has `web.max_viewers` event streams.
    TooManyViewers,
    /// A page request whose `Host` is neither the page's own address nor in
    /// `web.allowed_hosts`.
    UnknownHost,
    /// A save of the annotation page made from a version that is no longer
    /// the file's (another tab or person saved since): the answer carries
    /// the current document, nothing is written.
    Conflict,
    /// Something failed inside the service (e.g. a picture could not be drawn).
    Internal,
}

impl ErrorCode {
    /// Every code, in the order the reference lists them.
    pub const ALL: [ErrorCode; 27] = [
        ErrorCode::BadJson,
        ErrorCode::BadRequest,
        ErrorCode::UnknownCommand,
        ErrorCode::Unauthorized,
        ErrorCode::LineTooLong,
        ErrorCode::TooManyClients,
        ErrorCode::IdleTimeout,
        ErrorCode::Evicted,
        ErrorCode::Lagging,
        ErrorCode::Subscribed,
        ErrorCode::NoResult,
        ErrorCode::Timeout,
        ErrorCode::Forbidden,
        ErrorCode::InvalidParams,
        ErrorCode::NoTracking,
        ErrorCode::UnknownTrack,
        ErrorCode::TrackLost,
        ErrorCode::AttemptOpen,
        ErrorCode::NoAttempt,
        ErrorCode::UnknownPair,
        ErrorCode::NoCalibration,
        ErrorCode::NotSimulated,
        ErrorCode::Busy,
        ErrorCode::TooManyViewers,
        ErrorCode::UnknownHost,
        ErrorCode::Conflict,
        ErrorCode::Internal,
    ];

    /// The wire name, e.g. `bad_json`: the serde name, spelt once.
    ///
    /// ```
    /// use fibregrasp::protocol::error::ErrorCode;
    /// assert_eq!(ErrorCode::LineTooLong.as_str(), "line_too_long");
    /// ```
    pub fn as_str(self) -> &'static str {
        // Every variant is a unit with a snake_case name: its serialisation
        // is that name in quotes. Made once, in the order of `ALL`, which is
        // the order of declaration (a test checks), so a code's index is
        // its discriminant.
        static NAMES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
        let names = NAMES.get_or_init(|| {
            ErrorCode::ALL
                .iter()
                .map(|c| {
                    serde_json::to_string(c)
                        .unwrap_or_default()
                        .trim_matches('"')
                        .to_string()
                })
                .collect()
        });
        &names[self as usize]
    }
}

impl std::fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialEq<&str> for ErrorCode {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// An error line: what every command, and the server itself (a line too
/// long, a full server, a lagging subscription), answers when it cannot do
/// what was asked. `error` comes first, so that a reader (and
/// [`CmdError::code_of_line`]) finds the code at once.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ErrorAnswer<'a> {
    /// What went wrong.
    pub error: &'a CmdError,
    /// Always `false`: this is an error.
    pub ok: Always<false>,
}

/// What went wrong with a request; the code is for programs, the message for people.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, JsonSchema)]
pub struct CmdError {
    /// A stable machine-readable code, e.g. `bad_json`.
    pub code: ErrorCode,
    /// What went wrong, for a person.
    pub message: String,
}

impl CmdError {
    /// The request line is not JSON.
    pub fn bad_json(e: impl std::fmt::Display) -> Self {
        Self::new(
            ErrorCode::BadJson,
            format!("the request is not valid JSON: {e}"),
        )
    }
    /// JSON, but not a request this server understands (not an object, bad options).
    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::BadRequest, message)
    }
    /// A `cmd` that does not exist, listing the `known` ones.
    pub fn unknown_command(cmd: &str, known: &[&str]) -> Self {
        Self::new(
            ErrorCode::UnknownCommand,
            format!("unknown command {cmd:?}; known: {}", known.join(", ")),
        )
    }
    /// A request without the configured token, or with another.
    pub fn unauthorized() -> Self {
        Self::new(
            ErrorCode::Unauthorized,
            "this server needs its token: add \"token\": \"...\" to every request",
        )
    }
    /// A request line over the limit.
    pub fn line_too_long(max: usize) -> Self {
        Self::new(
            ErrorCode::LineTooLong,
            format!("request line longer than {max} bytes; it was discarded"),
        )
    }
    /// Any error.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        CmdError {
            code,
            message: message.into(),
        }
    }

    /// The error line (without the newline): the TCP server's answer, and
    /// the body of the web pages' error responses.
    ///
    /// ```
    /// use fibregrasp::protocol::error::{CmdError, ErrorCode};
    /// assert_eq!(
    ///     CmdError::new(ErrorCode::NoResult, "none yet").to_line(),
    ///     r#"{"error":{"code":"no_result","message":"none yet"},"ok":false}"#
    /// );
    /// ```
    pub fn to_line(&self) -> String {
        serde_json::to_string(&ErrorAnswer {
            error: self,
            ok: Always,
        })
        .expect("an error serialises")
    }

    /// The code of an error line made by [`to_line`](CmdError::to_line)
    /// (its keys in order, `error` first, its `code` first); `None` for any
    /// other line. For counting answers where they are written.
    pub fn code_of_line(line: &str) -> Option<ErrorCode> {
        let rest = line.strip_prefix(r#"{"error":{"code":""#)?;
        let name = &rest[..rest.find('"')?];
        ErrorCode::ALL.into_iter().find(|c| c.as_str() == name)
    }
}

impl std::fmt::Display for CmdError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.code, self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_have_their_wire_names_and_read_back() {
        for (i, code) in ErrorCode::ALL.into_iter().enumerate() {
            assert_eq!(code as usize, i, "ALL is in the order of declaration");
            let wire = serde_json::to_string(&code).unwrap();
            assert_eq!(wire, format!("\"{}\"", code.as_str()));
            assert_eq!(serde_json::from_str::<ErrorCode>(&wire).unwrap(), code);
        }
        let line = CmdError::new(ErrorCode::NoResult, "none").to_line();
        assert_eq!(
            line,
            r#"{"error":{"code":"no_result","message":"none"},"ok":false}"#
        );
    }

    #[test]
    fn an_error_line_tells_its_code_and_no_other_line_does() {
        for code in ErrorCode::ALL {
            let line = CmdError::new(code, "why \"quoted\"").to_line();
            assert_eq!(CmdError::code_of_line(&line), Some(code), "{line}");
        }
        for other in [
            r#"{"ok":true,"schema":"fibregrasp.result/1"}"#,
            r#"{"event":"shutdown","ok":true}"#,
            r#"{"error":{"code":"nonsense","message":"x"},"ok":false}"#,
            "",
        ] {
            assert_eq!(CmdError::code_of_line(other), None, "{other}");
        }
    }

    #[test]
    fn the_reference_lists_every_code() {
        let page = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/docs/reference/errors.md"
        ))
        .expect("docs/reference/errors.md is committed");
        for code in ErrorCode::ALL {
            assert!(
                page.contains(&format!("| `{}` |", code.as_str())),
                "docs/reference/errors.md lacks `{code}`: run `cargo run -- reference`"
            );
        }
    }
}
