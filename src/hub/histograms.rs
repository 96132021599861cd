//! Analysis time and capture → published latency in cumulative buckets,
//! since the start: what `/metrics` exposes as histograms, so that a
//! monitoring system can work out any percentile over any period. The
//! percentiles of `status` come from sliding windows instead, which forget.

use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};

/// Bucket bounds (s): 1 ms doubling to about 16 s, covering a fast
/// analysis of a small frame up to a frame stuck behind a slow one.
fn bounds() -> impl Iterator<Item = f64> {
    exponential_buckets(0.001, 2.0, 15)
}

/// The two histograms, each shared with every scrape.
#[derive(Debug, Clone)]
pub struct Histograms {
    /// Analysis time of every published frame (s).
    pub analysis_seconds: Histogram,
    /// Capture → published latency of every published frame (s).
    pub latency_seconds: Histogram,
}

impl Default for Histograms {
    fn default() -> Self {
        Histograms {
            analysis_seconds: Histogram::new(bounds()),
            latency_seconds: Histogram::new(bounds()),
        }
    }
}

impl Histograms {
    /// Counts one published frame's analysis time and latency (ms).
    pub fn observe(&self, analysis_ms: f64, latency_ms: f64) {
        self.analysis_seconds.observe(analysis_ms / 1e3);
        self.latency_seconds.observe(latency_ms / 1e3);
    }
}
