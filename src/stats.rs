//! Quantiles of a sample: the one definition the evaluation's error figures
//! and the load harness's latency figures share.

/// The `q`-quantile of values sorted in ascending order: the nearest rank
/// (the ⌈q·n⌉-th value, at least the first), except that the median
/// (`q` = 0.5) of an even count is the mean of the middle two. `None` for an
/// empty set, which has no quantile; each caller says what it reports then.
///
/// ```
/// use fibregrasp::stats::quantile;
/// assert_eq!(quantile(&[], 0.5), None);
/// assert_eq!(quantile(&[1.0, 2.0, 3.0], 0.5), Some(2.0));
/// assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.5), Some(2.5)); // the median
/// assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.9), Some(4.0)); // nearest rank
/// assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.0), Some(1.0));
/// ```
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    if q == 0.5 {
        return Some(if n % 2 == 1 {
            sorted[n / 2]
        } else {
            (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
        });
    }
    let rank = (q * n as f64).ceil().max(1.0) as usize;
    Some(sorted[rank.min(n) - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_use_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        assert_eq!(quantile(&v, 0.95), Some(95.0));
        assert_eq!(quantile(&v, 0.5), Some(50.5));
        assert_eq!(quantile(&[7.0], 0.95), Some(7.0));
    }

    #[test]
    fn the_top_quantiles_and_an_empty_set() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.99), Some(99.0));
        assert_eq!(quantile(&v, 1.0), Some(100.0));
        assert_eq!(quantile(&[7.0], 0.9), Some(7.0));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
