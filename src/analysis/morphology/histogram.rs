//! Counts of values in bins of equal width from 0, with the values beyond
//! the last bin counted apart: the population's length and curl
//! distributions as the live page draws them and `population` answers them.
//!
//! ```
//! use fibregrasp::analysis::morphology::histogram::Histogram;
//! let h = Histogram::of([50.0, 150.0, 199.9, 200.0, 950.0, -1.0, f64::NAN], 100.0, 3);
//! assert_eq!(h.counts, vec![1, 2, 1]); // [0, 100), [100, 200), [200, 300)
//! assert_eq!(h.above, 1); // 950: beyond 300
//! assert_eq!(h.total(), 5); // a negative or missing value is no length
//! ```

use serde::{Deserialize, Serialize};

/// Values counted in bins `[k·step, (k+1)·step)`, k = 0, 1, ….
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Histogram {
    /// The width of every bin, in the values' unit: bin k holds the values
    /// from k·step up to (k+1)·step.
    pub step: f64,
    /// How many values fell in each bin, from 0 up.
    pub counts: Vec<u64>,
    /// How many values lay at or beyond the last bin's end, so that every
    /// value is counted somewhere.
    pub above: u64,
}

impl Histogram {
    /// The histogram of `values` in `bins` bins of `step`; values below 0
    /// or not finite are left out.
    pub fn of(values: impl IntoIterator<Item = f64>, step: f64, bins: usize) -> Histogram {
        let mut h = Histogram {
            step,
            counts: vec![0; bins],
            above: 0,
        };
        for v in values {
            if !(v.is_finite() && v >= 0.0) {
                continue;
            }
            match ((v / step).floor() as usize).min(bins) {
                k if k < bins => h.counts[k] += 1,
                _ => h.above += 1,
            }
        }
        h
    }

    /// Every value counted, in the bins and above them.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum::<u64>() + self.above
    }
}
