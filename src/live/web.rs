//! The live view's web page, served by the service itself on its tokio
//! runtime.
//!
//! | path | what |
//! | --- | --- |
//! | `GET /` | the page (with `/app.js`, `/style.css`; no external asset) |
//! | `GET /events` | server-sent events: `frame` (the table's data) per analysed frame, `status` each second |
//! | `GET /snapshot.png` | the latest overlay; query `scale`, `raw`, `crop=x,y,w,h`, `highlight=ID`, `highlight_track=N` (drawn with the evidence of its reason) |
//! | `GET /latest.json` | the latest result, as `latest` over TCP |
//! | `GET /status.json` | the counters, as `status` over TCP |
//! | `GET /pairs.json` | the fibre pairs for bonds on the latest frame, as `pairs` over TCP (not kept for `pair_check`) |
//! | `GET /population.json` | the population statistics and histograms of the fibres seen, as `population` over TCP (its options as the query: `since_seq`, `since_unix_ms`, `lower_cut_off_um`, `fines_below_um`) |
//! | `GET /metrics` | the counters for Prometheus ([`crate::metrics`]); also alone on `[metrics] listen` |
//!
//! The page does not poll pictures: it is told of every analysed frame and
//! then fetches one picture, the next only once that one has arrived, so a
//! slow viewer gets fewer pictures and never a backlog. Pictures come from the
//! shared [`Pictures`]: viewers of one frame share one rendering. Results
//! and status are the TCP server's answers ([`Responses`]), byte for byte.

use std::convert::Infallible;
use std::future::Future;
use std::sync::Arc;
use std::time::{Duration, SystemTime};

use axum::extract::{Extension, Query, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures::Stream;
use serde::Deserialize;
use tokio::sync::{broadcast, watch};
use tokio_util::sync::CancellationToken;

use crate::http::connections::{self, ConnectionLimits, PageConnection};
use crate::http::guard::{self, Guard};
use crate::http::json::{error_json, json_response};
use crate::hub::{unix_ms, Hub, Published};
use crate::pictures::{PictureError, PictureRequest, Pictures};
use crate::protocol::answer::Always;
use crate::protocol::error::ErrorCode;
use crate::protocol::frame_event::{EventObject, FrameEvent};
use crate::protocol::status::{LiveFigures, LiveStatus};
use crate::protocol::to_sorted_json;
use crate::server::response::Responses;

use super::viewers::{ViewerPlace, Viewers};

const INDEX_HTML: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const STYLE_CSS: &str = include_str!("assets/style.css");

/// How often the page gets the counters, frames or not (a stalled camera
/// shows as a growing age).
const STATUS_EVERY: Duration = Duration::from_secs(1);

/// How the web page is served.
#[derive(Debug, Clone)]
pub struct WebSettings {
    /// Pages watching at once (each holds an event stream).
    pub max_viewers: usize,
    /// Connections at once: a bound on the descriptors the page takes,
    /// which the TCP server and the source need too.
    pub max_connections: usize,
    /// Time for a request's head (and for the next one on a kept-alive
    /// connection): a connection that sends nothing holds no place for long.
    pub header_timeout: Duration,
    /// Time without a byte either way before a connection is closed: an
    /// answer nobody reads holds no place for ever.
    pub idle_timeout: Duration,
    /// `[server] token`: when set, every route needs it.
    pub token: Option<String>,
    /// Names the page may be opened under besides its own address.
    pub allowed_hosts: Vec<String>,
}

/// What every request handler may use.
#[derive(Clone)]
struct WebState {
    /// Results and status as the TCP server answers them, and through them the hub.
    responses: Arc<Responses>,
    /// Pictures of the latest frame.
    pictures: Arc<Pictures>,
    /// One place per open event stream: a limit on watchers, so a flood of
    /// pages cannot make the service serialise results for ever more streams.
    viewers: Arc<Viewers>,
    /// Turns true at shutdown: event streams end, so the server can stop.
    stopping: watch::Receiver<bool>,
}

/// The page's routes over `responses` and `pictures`; event streams end
/// when `stopping` turns true.
fn router(
    responses: Arc<Responses>,
    pictures: Arc<Pictures>,
    settings: &WebSettings,
    stopping: watch::Receiver<bool>,
) -> Router {
    let state = WebState {
        responses,
        pictures,
        viewers: Viewers::new(settings.max_viewers),
        stopping,
    };
    let guard = Arc::new(settings.guard());
    Router::new()
        .route(
            "/",
            get(|| async { asset(INDEX_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/app.js",
            get(|| async { asset(APP_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/style.css",
            get(|| async { asset(STYLE_CSS, "text/css; charset=utf-8") }),
        )
        .route("/events", get(events))
        .route("/snapshot.png", get(snapshot))
        .route("/latest.json", get(latest))
        .route("/status.json", get(status))
        .route("/pairs.json", get(pairs))
        .route("/population.json", get(population))
        .route("/metrics", get(metrics))
        .layer(axum::middleware::from_fn_with_state(guard, guard::check))
        .with_state(state)
}

async fn metrics(State(s): State<WebState>) -> Response {
    crate::metrics::response(&s.responses)
}

/// Serves the page on `listener` until `shutdown` completes.
pub async fn serve(
    listener: tokio::net::TcpListener,
    responses: Arc<Responses>,
    pictures: Arc<Pictures>,
    settings: WebSettings,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let (stop_tx, stop_rx) = watch::channel(false);
    let app = router(responses, pictures, &settings, stop_rx.clone());
    connections::serve_until(listener, app, settings.limits(), stop_tx, stop_rx, shutdown).await
}

impl WebSettings {
    /// The connection limits of `[web]`.
    pub fn limits(&self) -> ConnectionLimits {
        ConnectionLimits {
            max_connections: self.max_connections,
            header_timeout: self.header_timeout,
            idle_timeout: self.idle_timeout,
        }
    }

    /// The `Host` check and the token of `[web]` and `[server]`.
    pub fn guard(&self) -> Guard {
        Guard::new(self.token.clone(), &self.allowed_hosts)
    }
}

fn asset(body: &'static str, content_type: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

async fn latest(State(s): State<WebState>) -> Response {
    match s.responses.hub().latest() {
        Some(p) => json_response(StatusCode::OK, s.responses.render(&p, false, "")),
        None => error_json(
            StatusCode::SERVICE_UNAVAILABLE,
            ErrorCode::NoResult,
            "no frame analysed yet".into(),
        ),
    }
}

/// The pairs the plan proposes on the latest frame, as `pairs` answers
/// them; planned for the page only (no `pair_check` acts on them).
async fn pairs(State(s): State<WebState>) -> Response {
    let hub = s.responses.hub();
    match hub.latest() {
        Some(p) => json_response(
            StatusCode::OK,
            serde_json::to_string(&crate::protocol::cmd::pairs::PairsAnswer {
                ok: Always,
                seq: p.seq,
                pairs: hub.pairs().preview(&p.result, p.foreground.as_deref()),
            })
            .unwrap_or_default(),
        ),
        None => error_json(
            StatusCode::SERVICE_UNAVAILABLE,
            ErrorCode::NoResult,
            "no frame analysed yet".into(),
        ),
    }
}

/// The population statistics, as `population` answers them (the page's
/// histograms are drawn from these numbers).
async fn population(
    State(s): State<WebState>,
    query: Result<
        Query<crate::protocol::cmd::population::PopulationRequest>,
        axum::extract::rejection::QueryRejection,
    >,
) -> Response {
    let q = match query {
        Ok(Query(q)) => q,
        Err(e) => {
            return error_json(
                StatusCode::BAD_REQUEST,
                ErrorCode::BadRequest,
                e.body_text(),
            )
        }
    };
    match crate::server::cmd::population::answer(s.responses.hub(), &q) {
        Ok(a) => json_response(
            StatusCode::OK,
            serde_json::to_string(&a).unwrap_or_default(),
        ),
        Err(e) if e.code == ErrorCode::BadRequest => {
            error_json(StatusCode::BAD_REQUEST, e.code, e.message)
        }
        Err(e) => error_json(StatusCode::SERVICE_UNAVAILABLE, e.code, e.message),
    }
}

async fn status(State(s): State<WebState>) -> Response {
    json_response(StatusCode::OK, status_doc(&s))
}

/// The service's status with what the page adds: its own viewers and
/// pictures ([`LiveStatus`]), as JSON.
fn status_doc(s: &WebState) -> String {
    to_sorted_json(&LiveStatus {
        ok: Always,
        status: s.responses.status_document(),
        now_unix_ms: unix_ms(SystemTime::now()),
        web: LiveFigures {
            viewers: s.viewers.count(),
            pictures_rendered: s.pictures.renders(),
            pictures_from_cache: s.pictures.cache_hits(),
        },
    })
}

/// The query of `/snapshot.png`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SnapshotQuery {
    scale: Option<f64>,
    raw: Option<bool>,
    /// `x,y,w,h`.
    crop: Option<String>,
    highlight: Option<u32>,
    highlight_track: Option<u64>,
    /// The frame the page was told of; only makes the address unique per
    /// frame (the picture is always of the latest frame, named in `X-Frame-Seq`).
    #[allow(dead_code)]
    seq: Option<u64>,
}

fn parse_crop(text: &str) -> Result<[u32; 4], String> {
    let parts: Vec<_> = text.split(',').map(|p| p.trim().parse::<u32>()).collect();
    match parts.as_slice() {
        [Ok(x), Ok(y), Ok(w), Ok(h)] => Ok([*x, *y, *w, *h]),
        _ => Err(format!(
            "`crop`: expected four whole numbers x,y,w,h, got {text:?}"
        )),
    }
}

async fn snapshot(
    State(s): State<WebState>,
    extensions: axum::http::Extensions,
    query: Result<Query<SnapshotQuery>, axum::extract::rejection::QueryRejection>,
) -> Response {
    // The viewer's address names it in the pictures' queue (unknown when
    // served without connection info: then all viewers are one client).
    let peer = extensions
        .get::<axum::extract::ConnectInfo<std::net::SocketAddr>>()
        .map_or(std::net::Ipv4Addr::UNSPECIFIED.into(), |c| c.0.ip());
    let q = match query {
        Ok(Query(q)) => q,
        Err(e) => {
            return error_json(
                StatusCode::BAD_REQUEST,
                ErrorCode::BadRequest,
                e.body_text(),
            )
        }
    };
    let crop = match q.crop.as_deref().map(parse_crop).transpose() {
        Ok(c) => c,
        Err(m) => return error_json(StatusCode::BAD_REQUEST, ErrorCode::BadRequest, m),
    };
    let request = PictureRequest {
        scale: q.scale,
        raw: q.raw.unwrap_or(false),
        crop,
        highlight: q.highlight,
        highlight_track: q.highlight_track,
    };
    match s
        .pictures
        .latest(crate::pictures::PictureClient::Peer(peer), &request)
        .await
    {
        Ok(p) => {
            let mut r = (
                [
                    (header::CONTENT_TYPE, "image/png"),
                    (header::CACHE_CONTROL, "no-store"),
                ],
                p.png.clone(),
            )
                .into_response();
            let h = r.headers_mut();
            h.insert("x-frame-seq", HeaderValue::from(p.seq));
            if let Ok(v) = HeaderValue::from_str(&format!("{:.1}", p.captured_unix_ms)) {
                h.insert("x-frame-captured-unix-ms", v);
            }
            if let Some(id) = p.request.highlight {
                h.insert("x-highlight", HeaderValue::from(id));
            }
            if let Some(t) = p.request.highlight_track {
                h.insert("x-highlight-track", HeaderValue::from(t));
            }
            r
        }
        Err(PictureError::NoFrame) => error_json(
            StatusCode::SERVICE_UNAVAILABLE,
            ErrorCode::NoResult,
            "no frame analysed yet".into(),
        ),
        Err(e @ PictureError::BadOption { .. }) => error_json(
            StatusCode::BAD_REQUEST,
            ErrorCode::BadRequest,
            e.to_string(),
        ),
        Err(e @ PictureError::Busy(_)) => {
            let mut r = error_json(
                StatusCode::SERVICE_UNAVAILABLE,
                ErrorCode::Busy,
                e.to_string(),
            );
            r.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from_static("1"));
            r
        }
        Err(e) => error_json(
            StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::Internal,
            e.to_string(),
        ),
    }
}

/// The page's `frame` event of a result ([`FrameEvent`]).
pub fn frame_event<'a>(hub: &Hub, p: &'a Published) -> FrameEvent<'a> {
    let r = &p.result;
    let now = SystemTime::now();
    FrameEvent {
        age_ms: p.age_ms(now),
        analysis_ms: p.frame.analysis_ms,
        attempt_track_ids: &p.attempt_targets,
        captured_unix_ms: p.frame.captured_unix_ms,
        fresh: hub.is_fresh(p, now),
        height: r.height,
        objects: r.objects.iter().map(EventObject::from).collect(),
        ring: &r.ring,
        seq: p.seq,
        um_per_px: r.um_per_px,
        width: r.width,
    }
}

/// One page's event stream: its place, the results it has not seen, the clock.
struct Viewer {
    state: WebState,
    results: broadcast::Receiver<Arc<Published>>,
    tick: tokio::time::Interval,
    /// The latest result at connection time, sent first.
    first: Option<Arc<Published>>,
    /// The last frame announced: a result published while the stream opened
    /// comes both as `first` and from `results`, and is announced once.
    last_seq: Option<u64>,
    /// Held for the stream's life; told of every event taken.
    place: ViewerPlace,
    /// Cancelled when the place is given to another viewer.
    close: CancellationToken,
}

async fn events(
    State(s): State<WebState>,
    connection: Option<Extension<PageConnection>>,
) -> Response {
    let close = connection.map_or_else(CancellationToken::new, |c| c.close.clone());
    let Some(place) = s.viewers.admit(close.clone()) else {
        return error_json(
            StatusCode::SERVICE_UNAVAILABLE,
            ErrorCode::TooManyViewers,
            format!(
                "the page already has its maximum of {} viewers ([web] max_viewers), all reading",
                s.viewers.max()
            ),
        );
    };
    let hub = s.responses.hub().clone();
    let viewer = Viewer {
        results: hub.subscribe(),
        first: hub.latest(),
        last_seq: None,
        tick: tokio::time::interval(STATUS_EVERY),
        state: s,
        place,
        close,
    };
    Sse::new(stream(viewer))
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(15)))
        .into_response()
}

fn stream(viewer: Viewer) -> impl Stream<Item = Result<Event, Infallible>> {
    futures::stream::unfold(viewer, |mut v| async move {
        // Asked for an event: the client reads (or its socket has room).
        v.place.took();
        if let Some(p) = v.first.take() {
            v.last_seq = Some(p.seq);
            let ev = frame(&v.state, &p);
            return Some((Ok(ev), v));
        }
        let mut stopping = v.state.stopping.clone();
        if *stopping.borrow() {
            return None;
        }
        let ev = tokio::select! {
            _ = stopping.changed() => return None,
            _ = v.close.cancelled() => return None,
            _ = v.tick.tick() => Event::default().event("status").data(status_doc(&v.state)),
            r = v.results.recv() => match r {
                Ok(p) if v.last_seq.is_some_and(|s| p.seq <= s) => Event::default().comment("seen"),
                Ok(p) => {
                    v.last_seq = Some(p.seq);
                    frame(&v.state, &p)
                }
                // A viewer that fell behind skips to the newest results.
                Err(broadcast::error::RecvError::Lagged(n)) => Event::default().comment(format!("skipped {n}")),
                Err(broadcast::error::RecvError::Closed) => return None,
            },
        };
        Some((Ok(ev), v))
    })
}

fn frame(s: &WebState, p: &Published) -> Event {
    Event::default()
        .event("frame")
        .id(p.seq.to_string())
        .data(to_sorted_json(&frame_event(s.responses.hub(), p)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crops_parse_or_say_why_not() {
        assert_eq!(parse_crop("1,2,3,4"), Ok([1, 2, 3, 4]));
        assert_eq!(parse_crop(" 10, 20 ,30,40"), Ok([10, 20, 30, 40]));
        for bad in ["1,2,3", "1,2,3,4,5", "a,b,c,d", "-1,0,5,5", ""] {
            let e = parse_crop(bad).unwrap_err();
            assert!(e.contains("crop"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_page_needs_nothing_from_outside() {
        for (name, text) in [
            ("index.html", INDEX_HTML),
            ("app.js", APP_JS),
            ("style.css", STYLE_CSS),
        ] {
            for external in ["http://", "https://", "//cdn", "@import"] {
                assert!(!text.contains(external), "{name} refers to {external}");
            }
        }
        assert!(INDEX_HTML.contains("/app.js") && INDEX_HTML.contains("/style.css"));
    }
}
