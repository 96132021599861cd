//! The annotation page's routes, on the service's HTTP listener
//! ([`crate::http`]: its connection limits and its `Host` and token check).
//!
//! | path | what |
//! | --- | --- |
//! | `GET /` | the page (with `/annotate.js`, `/edit.js`, `/merge.js`, `/view.js`, `/style.css`; no external asset) |
//! | `GET /api/images` | the images in order, each one's progress, where to resume, and the entries refused (not regular files, unreadable headers) with why |
//! | `GET /api/images/{name}` | the image itself, as stored (PNG, JPEG, BMP), or as PNG (TIFF, PNM) |
//! | `GET /api/annotations/{name}` | its annotation file (`source: "file"`), or the analysis' suggestion (`source: "analysis"`), with its `version` (also the `ETag`) |
//! | `PUT /api/annotations/{name}` | saves the body as its annotation, once validated and if `If-Match` names the file's current version; answers its progress and new `version` |
//!
//! Errors are the protocol's error line ([`CmdError::to_line`](crate::protocol::error::CmdError::to_line)),
//! `{"error": {"code", "message"}, "ok": false}`: `bad_json` (not an annotation document; the message names
//! the field, line and column), `bad_request` (a field that does not fit:
//! the message names it; 428 without `If-Match`), `conflict` (409: the
//! file changed since that version; the answer carries the current
//! `annotation` and `version`), 404 for a name that is not one of the
//! listed images, 413 for a body over [`MAX_BODY_BYTES`], 422 for an
//! annotation file that cannot be read.

use std::future::Future;
use std::io::Cursor;
use std::sync::Arc;
use std::time::Duration;

use axum::body::Body;
use axum::extract::{DefaultBodyLimit, Path, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use tokio::sync::watch;

use crate::http::connections::{self, ConnectionLimits};
use crate::http::guard::{self, Guard};
use crate::http::json::{error_json, json_response};
use crate::protocol::error::ErrorCode;

use super::workspace::{SaveError, Stored, Version, Workspace};

const INDEX_HTML: &str = include_str!("assets/index.html");
const ANNOTATE_JS: &str = include_str!("assets/annotate.js");
const EDIT_JS: &str = include_str!("assets/edit.js");
const MERGE_JS: &str = include_str!("assets/merge.js");
const VIEW_JS: &str = include_str!("assets/view.js");
const STYLE_CSS: &str = include_str!("assets/style.css");

/// The largest body the page may send (bytes): an annotation of a hundred
/// fibres with a vertex every pixel stays well below it.
pub const MAX_BODY_BYTES: usize = 8 * 1024 * 1024;

/// How the annotation page is served (the live view's `[web]` limits).
#[derive(Debug, Clone)]
pub struct AnnotateSettings {
    /// Connections at once; more are answered 503 and closed.
    pub max_connections: usize,
    /// Time for a request's head.
    pub header_timeout: Duration,
    /// Time without a byte either way before a connection is closed.
    pub idle_timeout: Duration,
    /// `[server] token`: when set, every route needs it.
    pub token: Option<String>,
    /// Names the page may be opened under besides its own address.
    pub allowed_hosts: Vec<String>,
}

/// The page's routes over `workspace`.
pub fn router(workspace: Arc<Workspace>, settings: &AnnotateSettings) -> Router {
    let guard = Arc::new(Guard::new(settings.token.clone(), &settings.allowed_hosts));
    let page = |body: &'static str, kind: &'static str| {
        get(move || async move {
            (
                [
                    (header::CONTENT_TYPE, kind),
                    (header::CACHE_CONTROL, "no-cache"),
                ],
                body,
            )
        })
    };
    Router::new()
        .route("/", page(INDEX_HTML, "text/html; charset=utf-8"))
        .route(
            "/annotate.js",
            page(ANNOTATE_JS, "text/javascript; charset=utf-8"),
        )
        .route("/edit.js", page(EDIT_JS, "text/javascript; charset=utf-8"))
        .route(
            "/merge.js",
            page(MERGE_JS, "text/javascript; charset=utf-8"),
        )
        .route("/view.js", page(VIEW_JS, "text/javascript; charset=utf-8"))
        .route("/style.css", page(STYLE_CSS, "text/css; charset=utf-8"))
        .route("/api/images", get(images))
        .route("/api/images/{name}", get(image))
        .route("/api/annotations/{name}", get(annotation).put(save))
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(axum::middleware::from_fn_with_state(guard, guard::check))
        .with_state(workspace)
}

/// Serves the page on `listener` until `shutdown` completes.
pub async fn serve(
    listener: tokio::net::TcpListener,
    workspace: Arc<Workspace>,
    settings: AnnotateSettings,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let (stop_tx, stop_rx) = watch::channel(false);
    let limits = ConnectionLimits {
        max_connections: settings.max_connections,
        header_timeout: settings.header_timeout,
        idle_timeout: settings.idle_timeout,
    };
    let app = router(workspace, &settings);
    connections::serve_until(listener, app, limits, stop_tx, stop_rx, shutdown).await
}

fn json(code: StatusCode, body: serde_json::Value) -> Response {
    json_response(code, body.to_string())
}

/// `body` with the annotation's version as its `ETag`.
fn versioned(code: StatusCode, version: &Version, body: serde_json::Value) -> Response {
    let mut r = json(code, body);
    if let Ok(v) = header::HeaderValue::from_str(&version.etag()) {
        r.headers_mut().insert(header::ETAG, v);
    }
    r
}

/// The error line of the protocol, as the body of an error response.
fn error(code: StatusCode, error: ErrorCode, message: String) -> Response {
    error_json(code, error, message)
}

/// The index of the listed image `name`, or the 404 naming it.
fn listed(ws: &Workspace, name: &str) -> Result<usize, Response> {
    ws.find(name).ok_or_else(|| {
        error(
            StatusCode::NOT_FOUND,
            ErrorCode::BadRequest,
            format!(
                "no image {name:?} in {}: the page annotates only the images listed by /api/images",
                ws.dir().display()
            ),
        )
    })
}

/// Runs blocking work (reading files, the analysis) off the page's threads.
async fn blocking<T: Send + 'static>(
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, Response> {
    tokio::task::spawn_blocking(work).await.map_err(|e| {
        error(
            StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::Internal,
            format!("the work on the file stopped: {e}"),
        )
    })
}

async fn images(State(ws): State<Arc<Workspace>>) -> Response {
    let w = ws.clone();
    let progress = match blocking(move || {
        (0..w.images().len())
            .map(|i| w.progress(i))
            .collect::<Vec<_>>()
    })
    .await
    {
        Ok(p) => p,
        Err(r) => return r,
    };
    let resume = Workspace::resume(&progress);
    json(
        StatusCode::OK,
        serde_json::json!({
            "ok": true,
            "dir": ws.dir().display().to_string(),
            "images": progress,
            "resume": resume,
            "refused": ws.refused(),
        }),
    )
}

async fn image(State(ws): State<Arc<Workspace>>, Path(name): Path<String>) -> Response {
    let i = match listed(&ws, &name) {
        Ok(i) => i,
        Err(r) => return r,
    };
    let path = ws.images()[i].path.clone();
    let read = blocking(move || -> Result<(Vec<u8>, &'static str), String> {
        let bytes = crate::annotation::open_regular(&path)
            .and_then(|mut f| {
                let mut b = Vec::new();
                std::io::Read::read_to_end(&mut f, &mut b).map(|_| b)
            })
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let shown_as_is = match image::guess_format(&bytes) {
            Ok(image::ImageFormat::Png) => Some("image/png"),
            Ok(image::ImageFormat::Jpeg) => Some("image/jpeg"),
            Ok(image::ImageFormat::Bmp) => Some("image/bmp"),
            _ => None,
        };
        if let Some(kind) = shown_as_is {
            return Ok((bytes, kind));
        }
        // A browser shows no TIFF or PNM: the grey levels the analysis sees, as PNG.
        let grey = crate::imageio::decode_gray(&bytes, &crate::imageio::ImageLimits::default())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let mut png = Vec::new();
        grey.write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok((png, "image/png"))
    })
    .await;
    match read {
        Ok(Ok((bytes, kind))) => (
            [
                (header::CONTENT_TYPE, kind),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            bytes,
        )
            .into_response(),
        Ok(Err(m)) => error(StatusCode::INTERNAL_SERVER_ERROR, ErrorCode::Internal, m),
        Err(r) => r,
    }
}

async fn annotation(State(ws): State<Arc<Workspace>>, Path(name): Path<String>) -> Response {
    let i = match listed(&ws, &name) {
        Ok(i) => i,
        Err(r) => return r,
    };
    let w = ws.clone();
    let found = blocking(
        move || -> Result<(serde_json::Value, &'static str, Version), (StatusCode, String)> {
            match w.stored(i) {
                Ok(Some(Stored {
                    annotation,
                    version,
                })) => Ok((
                    serde_json::to_value(annotation).unwrap_or_default(),
                    "file",
                    version,
                )),
                Ok(None) => {
                    let s = w
                        .suggestion(i)
                        .map_err(|m| (StatusCode::INTERNAL_SERVER_ERROR, m))?;
                    Ok((
                        serde_json::to_value(&*s).unwrap_or_default(),
                        "analysis",
                        Version::none(),
                    ))
                }
                // A file that cannot be read is not replaced: the person fixes it.
                Err(e) => Err((StatusCode::UNPROCESSABLE_ENTITY, e.to_string())),
            }
        },
    )
    .await;
    match found {
        Ok(Ok((a, source, version))) => {
            // Prepare the next image's suggestion meanwhile.
            let next = i + 1;
            if next < ws.images().len() {
                let w = ws.clone();
                tokio::task::spawn_blocking(move || {
                    if !w.has_file(next) {
                        let _ = w.suggestion(next);
                    }
                });
            }
            versioned(
                StatusCode::OK,
                &version,
                serde_json::json!({
                    "ok": true, "index": i, "source": source,
                    "version": version.as_str(), "annotation": a,
                }),
            )
        }
        Ok(Err((code, m))) => error(code, ErrorCode::Internal, m),
        Err(r) => r,
    }
}

async fn save(
    State(ws): State<Arc<Workspace>>,
    Path(name): Path<String>,
    headers: HeaderMap,
    body: Body,
) -> Response {
    let i = match listed(&ws, &name) {
        Ok(i) => i,
        Err(r) => return r,
    };
    let too_large = || {
        error(
            StatusCode::PAYLOAD_TOO_LARGE,
            ErrorCode::BadRequest,
            format!("the body is larger than the page accepts: at most {MAX_BODY_BYTES} bytes"),
        )
    };
    // Refused before it is read when it says so itself.
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > MAX_BODY_BYTES as u64) {
        return too_large();
    }
    let body = match axum::body::to_bytes(body, MAX_BODY_BYTES).await {
        Ok(b) => b,
        Err(_) => return too_large(),
    };
    let if_match = headers
        .get(header::IF_MATCH)
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned);
    let w = ws.clone();
    match blocking(move || {
        w.save(i, &body, if_match.as_deref())
            .map(|(_, v)| (w.progress(i), v))
    })
    .await
    {
        Ok(Ok((progress, version))) => versioned(
            StatusCode::OK,
            &version,
            serde_json::json!({"ok": true, "progress": progress, "version": version.as_str()}),
        ),
        Ok(Err(e @ SaveError::VersionRequired(_))) => error(
            StatusCode::PRECONDITION_REQUIRED,
            ErrorCode::BadRequest,
            e.to_string(),
        ),
        Ok(Err(e @ SaveError::Stale { .. })) => {
            let SaveError::Stale {
                current,
                annotation,
                ..
            } = &e
            else {
                unreachable!("matched as stale")
            };
            let mut body = serde_json::json!({
                "ok": false,
                "error": {"code": ErrorCode::Conflict.as_str(), "message": e.to_string()},
                "version": current.as_str(),
                "source": if annotation.is_some() { "file" } else { "none" },
                "annotation": annotation,
            });
            if annotation.is_none() {
                body["annotation"] = serde_json::Value::Null;
            }
            versioned(StatusCode::CONFLICT, current, body)
        }
        Ok(Err(e @ SaveError::Unreadable(_))) => error(
            StatusCode::UNPROCESSABLE_ENTITY,
            ErrorCode::Internal,
            e.to_string(),
        ),
        Ok(Err(e @ SaveError::Json(_))) => {
            error(StatusCode::BAD_REQUEST, ErrorCode::BadJson, e.to_string())
        }
        Ok(Err(e @ SaveError::Invalid { .. })) => error(
            StatusCode::BAD_REQUEST,
            ErrorCode::BadRequest,
            e.to_string(),
        ),
        Ok(Err(e @ SaveError::Write(_))) => error(
            StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::Internal,
            e.to_string(),
        ),
        Err(r) => r,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_needs_nothing_from_outside() {
        for (name, text) in [
            ("index.html", INDEX_HTML),
            ("annotate.js", ANNOTATE_JS),
            ("edit.js", EDIT_JS),
            ("merge.js", MERGE_JS),
            ("view.js", VIEW_JS),
            ("style.css", STYLE_CSS),
        ] {
            for external in ["http://", "https://", "//cdn", "@import"] {
                assert!(!text.contains(external), "{name} refers to {external}");
            }
        }
        for asset in [
            "/annotate.js",
            "/edit.js",
            "/merge.js",
            "/view.js",
            "/style.css",
        ] {
            assert!(INDEX_HTML.contains(asset), "index.html lacks {asset}");
        }
    }
}
