//! Quantiles of a sample: the one definition the evaluation's error figures,
//! the load harness's latency figures and the analysis' medians (widths,
//! grey levels) share.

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

/// The median of `v` in any order (the mean of the middle two for an even
/// count): [`quantile`] at 0.5 of a sorted copy. `None` if empty.
///
/// ```
/// use fibregrasp::stats::median;
/// assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
/// assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
/// assert_eq!(median(&[]), None);
/// ```
pub fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    quantile(&s, 0.5)
}

/// [`median`] without its copy and sort, reordering `v` (a selection,
/// linear on average): the same value; 0 if empty.
///
/// ```
/// use fibregrasp::stats::median_in_place;
/// assert_eq!(median_in_place(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
/// assert_eq!(median_in_place(&mut []), 0.0);
/// ```
pub fn median_in_place(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    let (left, mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    let hi = *mid;
    if n % 2 == 1 {
        hi
    } else {
        let lo = left.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo + hi) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_in_place_is_the_median() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..500 {
            let n = rng.gen_range(1..40);
            let v: Vec<f64> = (0..n)
                .map(|_| (rng.gen_range(0..20) as f64) / 4.0)
                .collect();
            let mut w = v.clone();
            assert_eq!(median_in_place(&mut w), median(&v).unwrap(), "{v:?}");
        }
    }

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
