//! Error responses: `{"ok":false,"error":{"code":"...","message":"..."}}`.

use serde::Serialize;

/// What went wrong with a request; the code is for programs, the message for people.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CmdError {
    /// A stable machine-readable code, e.g. `bad_json`.
    pub code: &'static str,
    /// What went wrong, for a person.
    pub message: String,
}

impl CmdError {
    /// The request line is not JSON.
    pub fn bad_json(e: impl std::fmt::Display) -> Self {
        Self::new("bad_json", format!("the request is not valid JSON: {e}"))
    }
    /// JSON, but not a request this server understands (not an object, bad options).
    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new("bad_request", message)
    }
    /// A `cmd` that does not exist.
    pub fn unknown_command(cmd: &str) -> Self {
        Self::new(
            "unknown_command",
            format!(
                "unknown command {cmd:?}; known: {}",
                super::cmd::NAMES.join(", ")
            ),
        )
    }
    /// A request without the configured token, or with another.
    pub fn unauthorized() -> Self {
        Self::new(
            "unauthorized",
            "this server needs its token: add \"token\": \"...\" to every request",
        )
    }
    /// A request line over the limit.
    pub fn line_too_long(max: usize) -> Self {
        Self::new(
            "line_too_long",
            format!("request line longer than {max} bytes; it was discarded"),
        )
    }
    /// Any error.
    pub fn new(code: &'static str, message: impl Into<String>) -> Self {
        CmdError {
            code,
            message: message.into(),
        }
    }

    /// The response line (without the newline).
    pub fn to_line(&self) -> String {
        serde_json::json!({ "ok": false, "error": self }).to_string()
    }
}

impl std::fmt::Display for CmdError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.code, self.message)
    }
}
