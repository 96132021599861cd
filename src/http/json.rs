//! JSON answers of the HTTP listeners: a document, or an error in the protocol's
//! one form (`{"ok": false, "error": {"code", "message"}}`).

use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::protocol::error::{CmdError, ErrorCode};

/// `body` (a JSON document) as the answer, never cached.
pub fn json_response(code: StatusCode, body: String) -> Response {
    (
        code,
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response()
}

/// An error answer in the TCP server's form.
pub fn error_json(code: StatusCode, error: ErrorCode, message: String) -> Response {
    json_response(code, CmdError::new(error, message).to_line())
}
