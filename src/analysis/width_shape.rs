//! The shape of a width change along a fibre (beyond the paper): what
//! tells a twist or a fibre's own slow change of width from where one
//! fibre of a pair ends, for the width rules ([`super::width`]).
//!
//! - **A twist is a dip.** A ribbon fibre twisted edge-on is narrower over
//!   a stretch and as wide as before on both sides of it; where one fibre
//!   of a pair ends, the width steps and stays there (the two sides differ
//!   by about a fibre). [`fill_dips`] raises each stretch narrower than
//!   what lies on both sides of it within a twist's length to the lower of
//!   the two sides, so that the rules see neither a narrow stretch nor a
//!   step there. A stretch between two wider ones that is longer than
//!   that, or one that runs to the end of the profile, stays.
//! - **A pair's end is abrupt.** The partner ends in its own rounded tip,
//!   so the width changes within about a fibre's width (and the blur); a
//!   single fibre's width wanders over many widths (wide fibres seen at a
//!   few µm per pixel change by up to 1.9 times over 0.5 mm).
//!   [`transition`] measures how long the change takes.

/// How far (samples) the width takes, walking from sample `from` in
/// direction `dir` (±1) of `s`, to go from the level `inside` to the level
/// `outside`: from the last sample within a quarter of the way (from
/// `inside`) to the first sample at three quarters of the way or beyond.
/// `None` when the walk reaches the end of `s` first.
///
/// ```
/// use fibregrasp::analysis::width_shape::transition;
/// // A step from 3 to 6 at sample 10, and a ramp from 3 to 6 over 20 samples.
/// let step: Vec<f64> = (0..30).map(|i| if i < 10 { 3.0 } else { 6.0 }).collect();
/// assert_eq!(transition(&step, 2, 1, 3.0, 6.0), Some(1));
/// let ramp: Vec<f64> = (0..40).map(|i| 3.0 + 3.0 * ((i as f64 - 10.0) / 20.0).clamp(0.0, 1.0)).collect();
/// assert_eq!(transition(&ramp, 2, 1, 3.0, 6.0), Some(10));
/// // Walking back from the wide side, the same.
/// assert_eq!(transition(&step, 20, -1, 6.0, 3.0), Some(1));
/// assert_eq!(transition(&step, 2, -1, 3.0, 6.0), None);
/// ```
pub fn transition(s: &[f64], from: usize, dir: isize, inside: f64, outside: f64) -> Option<usize> {
    let d = outside - inside;
    if s.is_empty() || d == 0.0 {
        return None;
    }
    let t = |v: f64| (v - inside) / d;
    let mut last = from.min(s.len() - 1);
    let mut k = last as isize;
    while k >= 0 && (k as usize) < s.len() {
        let v = t(s[k as usize]);
        if v >= 0.75 {
            return Some(k.abs_diff(last as isize));
        }
        if v <= 0.25 {
            last = k as usize;
        }
        k += dir;
    }
    None
}

/// The profile `p` with every dip filled: each sample raised to the lower
/// of the widest the profile is (its running median over `flank` samples,
/// so a flank is at least that long) within `reach` samples before it and
/// within `reach` after it, and at most to the profile's median, where
/// that is at least [`DIP_DEPTH`] times the sample and the lower side no
/// wider than `one_fibre` (the widest a single fibre is); elsewhere the
/// sample as it is. A dip is narrower than both its sides; a step (one side
/// narrower) and a bump (both sides narrower) are left as they are, and so
/// are the narrow stretches between the bumps of a pair twisted round each
/// other, which are the object's median width, not below it.
///
/// ```
/// use fibregrasp::analysis::width_shape::fill_dips;
/// // A twist: 10 px wide, 6 px over 12 samples, 10 px again.
/// let twist: Vec<f64> = (0..60).map(|i| if (24..36).contains(&i) { 6.0 } else { 10.0 }).collect();
/// assert!(fill_dips(&twist, 5, 20, 14.0).iter().all(|&w| w == 10.0));
/// // Where one fibre of a pair ends: 10 px, then 16 px. Nothing changes.
/// let step: Vec<f64> = (0..60).map(|i| if i < 30 { 10.0 } else { 16.0 }).collect();
/// assert_eq!(fill_dips(&step, 5, 20, 14.0), step);
/// // A pair along the middle: a bump, nothing changes.
/// let bump: Vec<f64> = twist.iter().map(|&w| 16.0 - w).collect();
/// assert_eq!(fill_dips(&bump, 5, 20, 14.0), bump);
/// // A narrow stretch longer than the reach is not filled in its middle.
/// let long: Vec<f64> = (0..120).map(|i| if (20..100).contains(&i) { 6.0 } else { 10.0 }).collect();
/// assert_eq!(fill_dips(&long, 5, 20, 14.0)[60], 6.0);
/// // A pair twisted round each other: bumps of one and a half widths
/// // (wider than one fibre) on a profile one wide; nothing is filled.
/// let pair: Vec<f64> = (0..120).map(|i| if i % 40 < 12 { 6.0 } else { 4.0 }).collect();
/// assert_eq!(fill_dips(&pair, 5, 30, 6.0), pair);
/// ```
pub fn fill_dips(p: &[f64], flank: usize, reach: usize, one_fibre: f64) -> Vec<f64> {
    let n = p.len();
    if n == 0 || reach == 0 {
        return p.to_vec();
    }
    let med = crate::stats::median(p).unwrap_or(0.0);
    let h = flank / 2;
    let mut buf = Vec::with_capacity(2 * h + 1);
    let s: Vec<f64> = (0..n)
        .map(|k| {
            buf.clear();
            buf.extend_from_slice(&p[k.saturating_sub(h)..(k + h + 1).min(n)]);
            crate::stats::median_in_place(&mut buf)
        })
        .collect();
    (0..n)
        .map(|k| {
            if k == 0 || k + 1 == n {
                return p[k];
            }
            let left = s[k.saturating_sub(reach)..k]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let right = s[k + 1..(k + reach + 1).min(n)]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let level = left.min(right);
            if level <= one_fibre && level.min(med) >= DIP_DEPTH * p[k] {
                level.min(med)
            } else {
                p[k]
            }
        })
        .collect()
}

/// A sample is in a dip when both its sides are at least this many times
/// wider: shallower changes are the width's own wandering and noise.
pub const DIP_DEPTH: f64 = 1.1;

/// The narrowest the profile `p` is over a stretch of `n` samples: the
/// least running median of `n` samples (the whole profile's median when it
/// is shorter); `None` for an empty profile. What the width rules'
/// exemptions hold against the blur (`width_basis.rs`).
///
/// ```
/// use fibregrasp::analysis::width_shape::narrowest;
/// // 6 px wide, 3 px over 10 samples: over 5 samples the narrowest is 3.
/// let p: Vec<f64> = (0..40).map(|i| if (15..25).contains(&i) { 3.0 } else { 6.0 }).collect();
/// assert_eq!(narrowest(&p, 5), Some(3.0));
/// // A single narrow sample is no stretch.
/// let mut q = vec![6.0; 40];
/// q[20] = 1.0;
/// assert_eq!(narrowest(&q, 5), Some(6.0));
/// assert_eq!(narrowest(&[], 5), None);
/// ```
pub fn narrowest(p: &[f64], n: usize) -> Option<f64> {
    if p.len() <= n.max(1) {
        return crate::stats::median(p);
    }
    let mut buf = Vec::with_capacity(n);
    p.windows(n.max(1))
        .map(|w| {
            buf.clear();
            buf.extend_from_slice(w);
            crate::stats::median_in_place(&mut buf)
        })
        .reduce(f64::min)
}
