//! JSON answers of the HTTP listeners: a document, or an error in the TCP
//! server's form (`{"ok": false, "error": {"code", "message"}}`).

use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::server::error::ErrorCode;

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
    let body = serde_json::json!({"ok": false, "error": {"code": error, "message": message}});
    json_response(code, body.to_string())
}
