//! The spread of a fibre's width along its centreline: the median and the
//! 10th and 90th percentiles of the half-maximum widths (nearest rank, as
//! [`crate::stats::quantile`] takes them).
//!
//! ```
//! use fibregrasp::analysis::morphology::width::spread;
//! let s = spread(&[4.0, 3.0, 3.5, 3.0, 5.0, 3.25, 3.125, 3.75, 3.5, 3.625]);
//! assert_eq!((s.p10, s.median, s.p90), (3.0, 3.5, 4.0));
//! assert_eq!(spread(&[]).median, 0.0);
//! ```

use crate::contract::WidthSpread;
use crate::stats::quantile;

/// The median and the 10th and 90th percentiles of `widths` (any unit);
/// all 0 for none.
pub fn spread(widths: &[f64]) -> WidthSpread {
    let mut v: Vec<f64> = widths.iter().copied().filter(|w| w.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| quantile(&v, p).unwrap_or(0.0);
    WidthSpread {
        median: q(0.5),
        p10: q(0.1),
        p90: q(0.9),
    }
}

impl WidthSpread {
    /// The same spread in another unit: every figure times `k`.
    pub fn scaled(self, k: f64) -> WidthSpread {
        WidthSpread {
            median: self.median * k,
            p10: self.p10 * k,
            p90: self.p90 * k,
        }
    }
}
