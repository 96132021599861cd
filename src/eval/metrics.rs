//! The small statistics of the evaluation: confusion counts, mean ± sd,
//! quantiles of absolute errors.

use serde::{Deserialize, Serialize};

use crate::stats::quantile;

/// Counts of a binary decision against the truth.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    /// Positive in truth and decided positive.
    pub tp: u32,
    /// Negative in truth, decided positive.
    pub fp: u32,
    /// Negative in truth and decided negative.
    pub tn: u32,
    /// Positive in truth, decided negative.
    #[serde(rename = "fn")]
    pub fn_: u32,
}

impl Confusion {
    /// Adds one decision.
    pub fn add(&mut self, truth: bool, decided: bool) {
        match (truth, decided) {
            (true, true) => self.tp += 1,
            (false, true) => self.fp += 1,
            (false, false) => self.tn += 1,
            (true, false) => self.fn_ += 1,
        }
    }

    /// Adds another table's counts.
    pub fn merge(&mut self, o: &Confusion) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.tn += o.tn;
        self.fn_ += o.fn_;
    }

    /// TP / (TP + FN) (the paper's eq. 3); `None` without positives.
    ///
    /// ```
    /// use fibregrasp::eval::metrics::Confusion;
    /// let c = Confusion { tp: 8, fn_: 2, tn: 5, fp: 0 };
    /// assert_eq!(c.sensitivity(), Some(0.8));
    /// assert_eq!(c.specificity(), Some(1.0));
    /// assert_eq!(Confusion::default().sensitivity(), None);
    /// ```
    pub fn sensitivity(&self) -> Option<f64> {
        let p = self.tp + self.fn_;
        (p > 0).then(|| self.tp as f64 / p as f64)
    }

    /// TN / (TN + FP) (the paper's eq. 4); `None` without negatives.
    pub fn specificity(&self) -> Option<f64> {
        let n = self.tn + self.fp;
        (n > 0).then(|| self.tn as f64 / n as f64)
    }
}

/// Mean and standard deviation of a sample.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MeanSd {
    /// Sample size.
    pub n: usize,
    /// Mean (0 for an empty sample).
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 below two values).
    pub sd: f64,
}

impl MeanSd {
    /// Of the values.
    ///
    /// ```
    /// use fibregrasp::eval::metrics::MeanSd;
    /// let m = MeanSd::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
    /// assert_eq!((m.n, m.mean), (8, 5.0));
    /// assert!((m.sd - 2.138).abs() < 1e-3);
    /// ```
    pub fn of(v: &[f64]) -> MeanSd {
        let n = v.len();
        if n == 0 {
            return MeanSd::default();
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        MeanSd { n, mean, sd }
    }
}

/// Median and 95th percentile of absolute values.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct AbsQuantiles {
    /// Sample size.
    pub n: usize,
    /// Median of |x| (0 for an empty sample).
    pub median_abs: f64,
    /// 95th percentile of |x| (nearest rank).
    pub p95_abs: f64,
}

impl AbsQuantiles {
    /// Of the values' absolute values.
    ///
    /// ```
    /// use fibregrasp::eval::metrics::AbsQuantiles;
    /// let q = AbsQuantiles::of(&[-3.0, 1.0, 2.0]);
    /// assert_eq!((q.median_abs, q.p95_abs), (2.0, 3.0));
    /// ```
    pub fn of(v: &[f64]) -> AbsQuantiles {
        let mut a: Vec<f64> = v.iter().map(|x| x.abs()).collect();
        a.sort_by(f64::total_cmp);
        AbsQuantiles {
            n: a.len(),
            median_abs: quantile(&a, 0.5).unwrap_or(0.0),
            p95_abs: quantile(&a, 0.95).unwrap_or(0.0),
        }
    }
}

/// `part / whole` in percent (0 when `whole` is 0).
pub fn percent(part: usize, whole: usize) -> f64 {
    if whole == 0 {
        0.0
    } else {
        100.0 * part as f64 / whole as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confusion_counts_each_cell() {
        let mut c = Confusion::default();
        for (t, d) in [
            (true, true),
            (true, false),
            (false, false),
            (false, true),
            (true, true),
        ] {
            c.add(t, d);
        }
        assert_eq!(
            c,
            Confusion {
                tp: 2,
                fp: 1,
                tn: 1,
                fn_: 1
            }
        );
        assert_eq!(c.sensitivity(), Some(2.0 / 3.0));
        assert_eq!(c.specificity(), Some(0.5));
    }

    #[test]
    fn abs_quantiles_of_an_empty_sample_are_zero() {
        assert_eq!(AbsQuantiles::of(&[]).n, 0);
        assert_eq!(AbsQuantiles::of(&[]).median_abs, 0.0);
        assert_eq!(AbsQuantiles::of(&[]).p95_abs, 0.0);
    }
}
