//! `GET /metrics`: the service's counters in the Prometheus text format
//! (version 0.0.4), for a monitoring system to scrape, on the page's
//! listener and, with `[metrics] listen`, on one of its own ([`serve`]).
//!
//! Every figure is read at the scrape from where `status` reads it (the
//! hub's frame counters, the server's client and request counters), so
//! the two never disagree; only the histograms are kept for this, in the
//! hub ([`crate::hub::Histograms`]). Names follow Prometheus' conventions:
//! prefixed `fibregrasp_`, counters end in `_total`, times in `_seconds`.

use std::future::Future;
use std::sync::atomic::Ordering;
use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use prometheus_client::encoding::prometheus_text;
use prometheus_client::metrics::counter::{ConstCounter, Counter};
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::{ConstGauge, Gauge};
use prometheus_client::registry::{Registry, Unit};

use crate::http::connections::{self, ConnectionLimits};
use crate::http::guard::{self, Guard};
use crate::server::Responses;
use crate::source::SourceState;

/// The `Content-Type` of the answer.
pub const CONTENT_TYPE: &str = prometheus_text::CONTENT_TYPE;

/// Label pairs, as the families take them.
type Labels = Vec<(&'static str, &'static str)>;

/// Every state a source can be in, by its wire name: each is a series of
/// `fibregrasp_source_state`, 1 for the current one.
const SOURCE_STATES: [&str; 6] = [
    "starting",
    "running",
    "reconnecting",
    "stalled",
    "stopped",
    "error",
];

/// The wire name of a state (as `status` spells it).
fn state_name(state: &SourceState) -> &'static str {
    match state {
        SourceState::Starting => "starting",
        SourceState::Running => "running",
        SourceState::Reconnecting(_) => "reconnecting",
        SourceState::Stalled(_) => "stalled",
        SourceState::Stopped => "stopped",
        SourceState::Error(_) => "error",
    }
}

/// The scrape's answer: every metric, read now from `responses` (and
/// through it the hub).
pub fn render(responses: &Responses) -> String {
    let hub = responses.hub();
    let clients = responses.clients();
    let mut registry = Registry::with_prefix("fibregrasp");
    let frames = hub.counts();
    for (name, help, value) in [
        (
            "frames_received",
            "Frames the source reported, usable or not",
            frames.received,
        ),
        (
            "frames_analysed",
            "Frames whose result was published",
            frames.analysed,
        ),
        (
            "frames_dropped",
            "Frames dropped unanalysed (the oldest in a full channel, or queued at shutdown)",
            frames.dropped,
        ),
        (
            "frames_skipped",
            "Frames the source could not deliver (e.g. an unreadable file)",
            frames.skipped,
        ),
        (
            "frames_failed",
            "Frames whose analysis failed (panicked)",
            frames.failed,
        ),
        (
            "source_reconnects",
            "Times the source lost its frames and began to reconnect",
            hub.reconnects(),
        ),
        (
            "clients_refused",
            "Connections refused: max_clients reached, every one in a request",
            clients.refused.load(Ordering::Relaxed),
        ),
        (
            "clients_evicted",
            "Connections closed to make room for a newcomer",
            clients.evicted.load(Ordering::Relaxed),
        ),
        (
            "subscribers_lagging",
            "Subscriptions closed because they could not take results",
            clients.lagging.load(Ordering::Relaxed),
        ),
        (
            "subscriber_skipped_results",
            "Results subscribers missed because they read too slowly",
            clients.skipped.load(Ordering::Relaxed),
        ),
    ] {
        registry.register(name, help, ConstCounter::new(value));
    }
    for (name, help, value) in [
        (
            "frames_in_flight",
            "Frames queued for or being analysed",
            frames.in_flight as i64,
        ),
        (
            "clients",
            "Connections to the TCP server open now",
            clients.connected.load(Ordering::Relaxed) as i64,
        ),
        (
            "subscribers",
            "Of those, subscribed",
            clients.subscribers.load(Ordering::Relaxed) as i64,
        ),
    ] {
        registry.register(name, help, ConstGauge::new(value));
    }
    registry.register_with_unit(
        "uptime",
        "Time since the service started",
        Unit::Seconds,
        ConstGauge::new(hub.uptime().as_secs_f64()),
    );
    let histograms = hub.histograms();
    registry.register_with_unit(
        "analysis",
        "Analysis time of each published frame",
        Unit::Seconds,
        histograms.analysis_seconds.clone(),
    );
    registry.register_with_unit(
        "capture_to_result",
        "Latency from a frame's capture to its published result",
        Unit::Seconds,
        histograms.latency_seconds.clone(),
    );
    let states = Family::<Labels, Gauge>::default();
    let current = state_name(&hub.source_state());
    for state in SOURCE_STATES {
        states
            .get_or_create(&vec![("state", state)])
            .set(i64::from(state == current));
    }
    registry.register(
        "source_state",
        "The source's state: 1 for the one it is in",
        states,
    );
    let info = Family::<Labels, Gauge>::default();
    info.get_or_create(&vec![
        ("version", env!("CARGO_PKG_VERSION")),
        ("source_kind", kind_label(hub.source_kind())),
    ])
    .set(1);
    registry.register(
        "build_info",
        "The service's version and its source's kind",
        info,
    );
    let requests = Family::<Labels, Counter>::default();
    for (cmd, code, n) in clients.requests.snapshot() {
        requests
            .get_or_create(&vec![("cmd", cmd), ("code", code)])
            .inc_by(n);
    }
    registry.register(
        "requests",
        "Requests to the TCP server by command and answer code (`ok` or the error's code)",
        requests,
    );
    let mut text = String::new();
    // Writing to a String does not fail.
    let _ = prometheus_text::encode(&mut text, &registry);
    text
}

/// The answer to `GET /metrics`: [`render`] with its `Content-Type`, never cached.
pub fn response(responses: &Responses) -> Response {
    (
        [
            (header::CONTENT_TYPE, CONTENT_TYPE),
            (header::CACHE_CONTROL, "no-store"),
        ],
        render(responses),
    )
        .into_response()
}

/// Serves only `/metrics` on `listener` (`[metrics] listen`), behind
/// `guard` (the page's token and `Host` rules) within `limits`, until
/// `shutdown` completes.
pub async fn serve(
    listener: tokio::net::TcpListener,
    responses: Arc<Responses>,
    limits: ConnectionLimits,
    guard: Guard,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let app = Router::new()
        .route(
            "/metrics",
            get(|State(r): State<Arc<Responses>>| async move { response(&r) }),
        )
        .layer(axum::middleware::from_fn_with_state(
            Arc::new(guard),
            guard::check,
        ))
        .with_state(responses);
    connections::serve_until(listener, app, limits, stop_tx, stop_rx, shutdown).await
}

/// The source's kind as a label: one of the configuration's names (the
/// hub's is a `String`; the labels here are `'static`).
fn kind_label(kind: &str) -> &'static str {
    match kind {
        "sim" => "sim",
        "replay" => "replay",
        "gige" => "gige",
        _ => "other",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hub::fixtures::{self, hub};
    use crate::protocol::error::ErrorCode;

    #[test]
    fn every_line_is_a_sample_or_a_comment_and_the_counters_are_the_hubs() {
        let hub = hub();
        hub.count(|c| {
            c.received += 3;
            c.analysed += 2;
            c.skipped += 1;
        });
        hub.publish(fixtures::published(1, 40, 30), None);
        let responses = Responses::new(hub, Arc::default());
        responses.clients().requests.record("latest", None);
        responses
            .clients()
            .requests
            .record("latest", Some(ErrorCode::NoResult));
        let text = render(&responses);
        for line in text.lines().filter(|l| !l.starts_with('#')) {
            let (series, value) = line.rsplit_once(' ').unwrap();
            assert!(series.starts_with("fibregrasp_"), "{line}");
            assert!(value.parse::<f64>().is_ok(), "{line}");
        }
        for want in [
            "fibregrasp_frames_received_total 3",
            "fibregrasp_frames_analysed_total 2",
            "fibregrasp_frames_skipped_total 1",
            "fibregrasp_analysis_seconds_count 1",
            "fibregrasp_source_state{state=\"starting\"} 1",
            "fibregrasp_source_state{state=\"running\"} 0",
            "fibregrasp_requests_total{cmd=\"latest\",code=\"ok\"} 1",
            "fibregrasp_requests_total{cmd=\"latest\",code=\"no_result\"} 1",
            "# TYPE fibregrasp_capture_to_result_seconds histogram",
        ] {
            assert!(text.lines().any(|l| l == want), "no {want:?} in\n{text}");
        }
    }
}
