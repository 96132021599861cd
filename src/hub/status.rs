//! The hub's part of the `status` document, typed: the source, the frame
//! counters, the timing percentiles, the latest frame and the attempts.
//! The server sends it as it is (adding its clients), so the schema
//! `docs/schema/response.status.json` is derived from what is sent.

use schemars::JsonSchema;
use serde::Serialize;

use super::counters::{FrameCounts, Percentiles};
use super::tracking::AttemptCounts;
use crate::source::SourceState;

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
