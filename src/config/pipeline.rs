//! `[pipeline]`: the frame channel between acquisition and analysis.

use serde::{Deserialize, Serialize};

use crate::validate::{check, within, ParamError, Range, Ranges};

/// `[pipeline]`: between the camera and the analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Frames waiting for the analysis; when full the oldest is dropped, so the
    /// analysis always works on the newest frame. Small keeps results fresh.
    pub channel_capacity: usize,
    /// A result older than this (ms) is reported `fresh: false` even while the
    /// source claims to run, so a stalled camera is never mistaken for a still scene.
    pub stale_after_ms: u64,
    /// Analysis times kept for the p50 / p99 of `status`.
    pub timing_window: usize,
    /// Threads the analysis of one frame may use (its blobs inspected in
    /// parallel; the same result on any number): 2 halves the time a frame
    /// waits for its result where a second core is free.
    pub analysis_threads: usize,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            channel_capacity: 2,
            stale_after_ms: 2000,
            timing_window: 1000,
            analysis_threads: 2,
        }
    }
}

/// `channel_capacity`, frames.
const CHANNEL_CAPACITY: Range = Range::Within(1.0, 64.0);
/// `stale_after_ms`.
const STALE_AFTER_MS: Range = Range::AtLeast(1.0);
/// `timing_window`, analysis times.
const TIMING_WINDOW: Range = Range::Within(1.0, 1_000_000.0);
/// `analysis_threads`.
const ANALYSIS_THREADS: Range = Range::Within(1.0, 64.0);

impl PipelineConfig {
    /// The keys' ranges, as [`validate`](Self::validate) checks them.
    pub const RANGES: Ranges = &[
        ("channel_capacity", CHANNEL_CAPACITY),
        ("stale_after_ms", STALE_AFTER_MS),
        ("timing_window", TIMING_WINDOW),
        ("analysis_threads", ANALYSIS_THREADS),
    ];

    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        within(
            "channel_capacity",
            self.channel_capacity,
            CHANNEL_CAPACITY,
            " frames",
        )?;
        check(
            STALE_AFTER_MS.contains(self.stale_after_ms as f64),
            "stale_after_ms",
            || format!("must be {STALE_AFTER_MS} ms"),
        )?;
        within("timing_window", self.timing_window, TIMING_WINDOW, "")?;
        within(
            "analysis_threads",
            self.analysis_threads,
            ANALYSIS_THREADS,
            " threads",
        )
    }
}
