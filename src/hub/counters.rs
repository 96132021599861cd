//! Frame counters and analysis-time percentiles, for `status`.

use std::collections::VecDeque;

use serde::Serialize;

/// What happened to every frame the source delivered.
///
/// All counters change together under one lock, so that a snapshot always adds
/// up: `received = analysed + failed + dropped + skipped + in_flight`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct FrameCounts {
    /// Every frame the source reported, usable or not.
    pub received: u64,
    /// Frames whose result was published.
    pub analysed: u64,
    /// Frames whose analysis panicked (logged with their number; the worker goes on).
    pub failed: u64,
    /// Frames dropped unanalysed: the oldest in a full channel, or queued at shutdown.
    pub dropped: u64,
    /// Frames the source could not deliver (e.g. an unreadable file).
    pub skipped: u64,
    /// Frames queued for or being analysed.
    pub in_flight: u64,
}

impl FrameCounts {
    /// Whether the counters add up (they always should).
    pub fn add_up(&self) -> bool {
        self.received == self.analysed + self.failed + self.dropped + self.skipped + self.in_flight
    }
}

/// A sliding window of recent durations (ms), for percentiles.
#[derive(Debug, Clone)]
pub struct TimingWindow {
    /// The most recent samples, oldest first.
    samples: VecDeque<f64>,
    /// Most samples kept.
    capacity: usize,
}

/// Percentiles of a [`TimingWindow`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Percentiles {
    /// Median (ms), `null` without samples.
    pub p50: Option<f64>,
    /// 99th percentile (ms).
    pub p99: Option<f64>,
    /// Largest in the window (ms).
    pub max: Option<f64>,
    /// Samples the figures are over.
    pub samples: usize,
}

impl TimingWindow {
    /// An empty window keeping the last `capacity` samples.
    pub fn new(capacity: usize) -> Self {
        TimingWindow {
            samples: VecDeque::with_capacity(capacity.min(4096)),
            capacity: capacity.max(1),
        }
    }

    /// Adds a sample, forgetting the oldest beyond the capacity.
    pub fn push(&mut self, ms: f64) {
        if self.samples.len() == self.capacity {
            self.samples.pop_front();
        }
        self.samples.push_back(ms);
    }

    /// Nearest-rank percentiles of the window.
    ///
    /// ```
    /// use fibregrasp::hub::TimingWindow;
    /// let mut w = TimingWindow::new(100);
    /// for ms in 1..=100 { w.push(ms as f64); }
    /// let p = w.percentiles();
    /// assert_eq!((p.p50, p.p99, p.max), (Some(50.0), Some(99.0), Some(100.0)));
    /// ```
    pub fn percentiles(&self) -> Percentiles {
        let mut v: Vec<f64> = self.samples.iter().copied().collect();
        if v.is_empty() {
            return Percentiles::default();
        }
        v.sort_by(|a, b| a.total_cmp(b));
        let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Percentiles {
            p50: Some(rank(0.50)),
            p99: Some(rank(0.99)),
            max: v.last().copied(),
            samples: v.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_forgets_old_samples() {
        let mut w = TimingWindow::new(3);
        for ms in [100.0, 1.0, 2.0, 3.0] {
            w.push(ms);
        }
        let p = w.percentiles();
        assert_eq!((p.max, p.samples), (Some(3.0), 3));
        assert_eq!(TimingWindow::new(5).percentiles().p50, None);
    }
}
