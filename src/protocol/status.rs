//! The `status` document, typed: the hub's part (the source, the frame
//! counters, the timing percentiles, the latest frame and the attempts),
//! the server's clients, and what the live page's `/status.json` adds.
//! Each is sent as it is, so the schemas `docs/schema/response.status.json`
//! and `docs/schema/live.status.json` are derived from what is sent.

use schemars::JsonSchema;
use serde::Serialize;

use super::answer::Always;
use crate::attempt_book::AttemptCounts;
use crate::hub::counters::{FrameCounts, Percentiles};
use crate::source::SourceState;

/// The `status` document without `ok`: the hub's state and the server's
/// clients.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct StatusDocument {
    /// The source, the frames, the timings, the attempts.
    #[serde(flatten)]
    pub service: ServiceStatus,
    /// The server's clients.
    pub clients: ClientsStatus,
}

/// The server's clients in `status`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ClientsStatus {
    /// Connections open now.
    pub connected: usize,
    /// Of those, subscribed.
    pub subscribers: usize,
    /// Connections refused because every place was busy with a request.
    pub refused: u64,
    /// Connections closed to make room for a newcomer.
    pub evicted: u64,
    /// Subscriptions closed for lagging.
    pub lagging: u64,
    /// Results subscribers missed because they read too slowly.
    pub subscriber_skipped: u64,
}

/// The live page's `/status.json`: the `status` answer with the page's
/// clock and its own figures. Its keys are written in alphabetical order
/// at every depth (see [`to_sorted_json`](super::to_sorted_json)).
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct LiveStatus {
    /// Always `true`.
    pub ok: Always<true>,
    /// The source, frames, timings, attempts and the TCP server's clients.
    #[serde(flatten)]
    pub status: StatusDocument,
    /// The service's clock when the document was made (ms since the Unix
    /// epoch): the page tells a result's age by it, not by the browser's clock.
    pub now_unix_ms: f64,
    /// The page's own figures.
    pub web: LiveFigures,
}

/// What the live page counts of itself.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct LiveFigures {
    /// Event streams open now (`web.max_viewers` at most).
    pub viewers: usize,
    /// Pictures drawn for the page.
    pub pictures_rendered: u64,
    /// Pictures served from the cache, not drawn again.
    pub pictures_from_cache: u64,
}

/// What the hub knows of the service's run (`status` without `ok` and the
/// server's clients).
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ServiceStatus {
    /// The crate's version.
    pub version: String,
    /// Seconds since the service started.
    pub uptime_s: f64,
    /// The source: its state, kind and counters.
    pub source: SourceStatus,
    /// What happened to the frames.
    pub frames: FramesStatus,
    /// Analysis time over the recent frames (ms).
    pub analysis_ms: Percentiles,
    /// Capture to published over the recent frames (ms).
    pub latency_ms: Percentiles,
    /// The newest result in a few figures; `null` before the first.
    pub latest: Option<LatestSummary>,
    /// Whether `set_params` is allowed (`server.allow_set_params`).
    pub set_params_allowed: bool,
    /// The grasp attempts; `null` when the service does not track.
    pub attempts: Option<AttemptCounts>,
}

/// The source in `status`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SourceStatus {
    /// `state` (`running`, `reconnecting`, ...) and, for states with one,
    /// `message`.
    #[serde(flatten)]
    pub state: SourceState,
    /// The configuration's `[source] kind` (`sim`, `replay`, `gige`).
    pub kind: String,
    /// Which camera or files, for a person.
    pub description: String,
    /// The source's own counters (the camera's buffers, a replay's files);
    /// their keys depend on the kind.
    pub stats: serde_json::Value,
    /// Times the source lost its frames and began to reconnect.
    pub reconnects: u64,
}

/// The frame counters in `status`, with the measured rate.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct FramesStatus {
    /// `received = analysed + failed + dropped + skipped + in_flight`.
    #[serde(flatten)]
    pub counts: FrameCounts,
    /// Frames per second the source delivered lately; `null` before two came.
    pub fps_measured: Option<f64>,
}

/// The newest result, in a few figures.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct LatestSummary {
    /// Its frame number.
    pub seq: u64,
    /// Its age (ms).
    pub age_ms: f64,
    /// Whether it may be called fresh.
    pub fresh: bool,
    /// Its objects.
    pub objects: usize,
    /// Of those, graspable.
    pub graspable: usize,
}
