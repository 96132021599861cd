//! One analysed frame as the hub publishes it: the calibrated, tracked
//! result and where it came from. Shared (`Arc`) by every reader; the
//! server's wire format is made from it in `server::response`.

use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use serde::Serialize;

use crate::analysis::foreground::Foreground;
use crate::contract::AnalysisResult;

/// Milliseconds since the Unix epoch (what `frame.captured_unix_ms` holds).
pub fn unix_ms(t: SystemTime) -> f64 {
    t.duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

/// Where a result came from, added to the contract document as `frame`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct FrameInfo {
    /// The source's frame number.
    pub seq: u64,
    /// When the frame was captured (ms since the Unix epoch).
    pub captured_unix_ms: f64,
    /// When its result was published (ms since the Unix epoch).
    pub published_unix_ms: f64,
    /// Wall time of the analysis (ms).
    pub analysis_ms: f64,
    /// Capture to published (ms): the frame's wait in the channel plus the analysis.
    pub latency_ms: f64,
}

/// One published result, shared by every reader.
#[derive(Debug)]
pub struct Published {
    /// The source's frame number, for readers that wait for a newer one.
    pub seq: u64,
    /// When the frame was captured: a result's age is counted from here.
    pub captured: SystemTime,
    /// Where it came from (the document's `frame`).
    pub frame: FrameInfo,
    /// The analysis result (calibrated and tracked).
    pub result: Arc<AnalysisResult>,
    /// The targets (`track_id`) of the grasp attempts open when the frame
    /// was tracked: the document then carries `"attempt_open": true`.
    pub attempt_targets: Vec<u64>,
    /// The frame's foreground no object of `result` is made of (fines,
    /// specks, fibres touching the ring), when the analysis gave it: what
    /// `pairs` keeps a fibre put down clear of. Never on the wire.
    pub foreground: Option<Arc<Foreground>>,
}

impl Published {
    /// A result ready to publish.
    pub fn new(result: AnalysisResult, frame: FrameInfo) -> Self {
        Published {
            seq: frame.seq,
            captured: SystemTime::UNIX_EPOCH
                + Duration::from_secs_f64(frame.captured_unix_ms / 1e3),
            frame,
            result: Arc::new(result),
            attempt_targets: Vec::new(),
            foreground: None,
        }
    }

    /// Age of the frame (ms) at `now`.
    pub fn age_ms(&self, now: SystemTime) -> f64 {
        now.duration_since(self.captured)
            .map(|d| d.as_secs_f64() * 1e3)
            .unwrap_or(0.0)
    }
}
