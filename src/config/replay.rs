//! `[source.replay]`: image files played back as a camera.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::source::watchdog::{check_watchdog_ms, watchdog, WATCHDOG_MS};
use crate::source::{check_fps, FPS};
use crate::validate::{ParamError, Ranges};

/// `[source.replay]`: image files played back as a camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    /// A directory whose image files are played in name order (`files` wins when both are set).
    pub dir: Option<PathBuf>,
    /// An explicit list of files, played in this order.
    pub files: Vec<PathBuf>,
    /// Frames per second (the bench camera runs at about 9).
    pub fps: f64,
    /// Play the files once and stop, instead of looping forever.
    pub once: bool,
    /// No good frame for this long (ms; files deleted, unreadable, broken)
    /// and `status` says `stalled` with the reason, results are not fresh;
    /// at least two frame intervals are allowed. 0 turns it off. The same
    /// name and meaning as `[source.gige] watchdog_ms`.
    pub watchdog_ms: u32,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        ReplayConfig {
            dir: None,
            files: Vec::new(),
            fps: 9.0,
            once: false,
            watchdog_ms: crate::source::replay::DEFAULT_WATCHDOG.as_millis() as u32,
        }
    }
}

impl ReplayConfig {
    /// The keys' ranges, as [`validate`](Self::validate) checks them.
    pub const RANGES: Ranges = &[("fps", FPS), ("watchdog_ms", WATCHDOG_MS)];

    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_fps(self.fps)?;
        check_watchdog_ms(self.watchdog_ms)
    }

    /// The watchdog, `None` when off.
    pub fn watchdog(&self) -> Option<std::time::Duration> {
        watchdog(self.watchdog_ms)
    }
}
