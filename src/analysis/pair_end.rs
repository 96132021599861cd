//! Where one fibre of a thin pair ends, seen in its width and its
//! brightness together (beyond the paper).
//!
//! A fibre only two or three σ of the blur wide measures the blur's width
//! as much as its own: a partner lying along it and standing a pixel or two
//! beyond its edge widens it by only 1.2–1.35 times, below the 1.4 of
//! `double_width_step_ratio` (measured: the visible pairs that came out
//! graspable on the generated sets step 3.5 → 4.7 px under σ 1.3 px). What
//! gives such a pair away is that the brightness steps at the same place:
//! where two fibres lie on each other the light through both adds up, and
//! the wider blurred bar peaks higher. A thin single fibre's width and
//! brightness do not step together: its own width wanders slowly, a dim
//! stretch of it darkens it at the same width, and where it is twisted
//! edge-on it is narrower and darker over a dip no longer than a twist,
//! with its width back on the far side — even at the fibre's end, where
//! the fibre's own width shows again between the twist and the tip.
//!
//! So a step counts here when, between two adjacent windows, the width
//! changes and the peak above the background with it the same way, by one
//! of the pairs of ratios of [`STEPS`], both within a pair's end's length,
//! and the narrow side does not widen and brighten again within a twist's
//! length, nor, where it runs to the profile's end, in the samples beyond
//! it ([`END_AGAIN`]), and no dip darker than both sides lies between the
//! windows (the edge of a twist, where a ribbon seen flat on one side and
//! turned on the other is wider and brighter on one side: 1 of the 9
//! graspable fibres this rule called pairs on the generated sets, and 1 of
//! the 10 missed on a set of other seeds).
//!
//! Measured on the generated sets (`docs/notes/evaluation.md`): the
//! visible two-fibre objects taken for one graspable fibre went from 13 to
//! 6 over thirteen sets, at the cost of a few single fibres whose width
//! changes where they also dim.

use super::width::{WidthFailure, WidthTest};
use super::width_shape::transition;

/// How many times wider the wide side must be, and how many times brighter
/// (the peak above the background) with it: the less the width steps, the
/// more the brightness must. A pair whose partner stands well beyond the
/// edge widens by 1.2 or more; one whose partner lies mostly on the host
/// widens less but brightens by half again or more, where the light passes
/// through both.
pub const STEPS: [(f64, f64); 2] = [(1.2, 1.3), (1.1, 1.6)];

/// How many of the samples left out at a profile's end, as wide and as
/// bright as the pair's side, show the fibre's own width beyond a twist at
/// its end: two, so that one noisy sample does not.
pub const END_AGAIN: usize = 2;

/// The rule, in samples of the profile.
#[derive(Debug, Clone, Copy)]
pub struct PairEnd {
    /// Each of the two adjacent windows (samples).
    pub window: usize,
    /// The longest a pair's end takes (samples), for the width and the
    /// brightness alike.
    pub edge: f64,
    /// How far (samples) the narrow side must stay narrow beyond its
    /// window, or reach the profile's end: the longest twist.
    pub stay: usize,
    /// The background's grey level, which the peaks are read above.
    pub background: f64,
    /// The threshold T as a grey level: samples whose peak is below it
    /// are a stretch the hysteresis held (a twist edge-on, dim), which
    /// the windows leave out.
    pub level: f64,
}

/// The first pair's end of `profile` (widths) and `peaks` (grey levels,
/// one per width) under `rule`, as a width step failure; `None` when there
/// is none.
///
/// ```
/// use fibregrasp::analysis::pair_end::{pair_end, PairEnd};
/// let rule = PairEnd { window: 10, edge: 4.0, stay: 20, background: 10.0, level: 60.0 };
/// // 3.5 px and a peak of 100 above the background, then a partner: 4.5 px, 150.
/// let w: Vec<f64> = (0..80).map(|i| if i < 40 { 3.5 } else { 4.5 }).collect();
/// let p: Vec<f64> = (0..80).map(|i| if i < 40 { 110.0 } else { 160.0 }).collect();
/// assert!(pair_end(&w, &p, [&[], &[]], &rule).is_some());
/// // The same width step at one brightness: a fibre's own width.
/// assert!(pair_end(&w, &vec![110.0; 80], [&[], &[]], &rule).is_none());
/// // Narrower and darker over a short dip, wide again beyond: a twist.
/// let tw: Vec<f64> = (0..80).map(|i| if (35..47).contains(&i) { 3.5 } else { 4.5 }).collect();
/// let tp: Vec<f64> = (0..80).map(|i| if (35..47).contains(&i) { 110.0 } else { 160.0 }).collect();
/// assert!(pair_end(&tw, &tp, [&[], &[]], &rule).is_none());
/// // Narrower and darker over the last 24 samples, to the profile's end: a
/// // pair's end, unless the samples left out beyond the end (towards the
/// // tip) are as wide and bright as the rest again: a twist at the end.
/// let ew: Vec<f64> = (0..80).map(|i| if i < 56 { 4.5 } else { 3.5 }).collect();
/// let ep: Vec<f64> = (0..80).map(|i| if i < 56 { 160.0 } else { 110.0 }).collect();
/// assert!(pair_end(&ew, &ep, [&[], &[]], &rule).is_some());
/// let tip = [(4.5, 160.0), (4.5, 160.0), (2.0, 60.0)];
/// assert!(pair_end(&ew, &ep, [&[], &tip], &rule).is_none());
/// // The first step with a dip darker than both sides between them (above
/// // T, below 0.6 of the darker side): the edge of a twist.
/// let mut dp = p.clone();
/// for v in &mut dp[38..42] { *v = 65.0; }
/// assert!(pair_end(&w, &dp, [&[], &[]], &rule).is_none());
/// ```
pub fn pair_end(
    profile: &[f64],
    peaks: &[f64],
    ends: [&[(f64, f64)]; 2],
    rule: &PairEnd,
) -> Option<WidthFailure> {
    let n = rule.window.max(2);
    if profile.len() != peaks.len() || profile.len() < 2 * n + 1 {
        return None;
    }
    let median = |w: &[f64]| {
        let mut b = w.to_vec();
        crate::stats::median_in_place(&mut b)
    };
    let above: Vec<f64> = peaks
        .iter()
        .map(|&p| (p - rule.background).max(0.0))
        .collect();
    // Each window's medians over its samples at or above T; a window
    // mostly below T has none (0).
    let held = |k: usize| peaks[k] < rule.level;
    let of = |s: &[f64], i: usize| -> f64 {
        let v: Vec<f64> = (i..i + n).filter(|&k| !held(k)).map(|k| s[k]).collect();
        if 2 * v.len() < n {
            0.0
        } else {
            median(&v)
        }
    };
    let m: Vec<f64> = (0..=profile.len() - n).map(|i| of(profile, i)).collect();
    let b: Vec<f64> = (0..=profile.len() - n).map(|i| of(&above, i)).collect();
    // Lightly smoothed, for how fast each changes.
    let smooth = |s: &[f64]| -> Vec<f64> {
        let len = s.len();
        (0..len)
            .map(|k| median(&[s[k.saturating_sub(1)], s[k], s[(k + 1).min(len - 1)]]))
            .collect()
    };
    let (sw, sb) = (smooth(profile), smooth(&above));
    let c = (n - 1) / 2;
    (0..m.len() - n - 1).find_map(|i| {
        let j = i + n + 1;
        let (narrow, wide) = if m[i] <= m[j] { (i, j) } else { (j, i) };
        if m[narrow] <= 0.0 || b[narrow] <= 0.0 {
            return None;
        }
        // A twist between the windows is darker than both its sides; a
        // pair's end is not (the generator's fibres, and ribbons, are
        // wider and brighter on one side of a twist than the other).
        let (lo, hi) = ((i + c).min(above.len() - 1), (j + c).min(above.len() - 1));
        let dip = above[lo..=hi].iter().copied().fold(f64::INFINITY, f64::min);
        if dip < super::width::TWIST_PEAK_FRACTION * b[i].min(b[j]) {
            return None;
        }
        let q = m[wide] / m[narrow];
        let bq = b[wide] / b[narrow];
        let &(limit, _) = STEPS.iter().find(|&&(wq, pq)| q >= wq && bq >= pq)?;
        let dir: isize = if wide > narrow { 1 } else { -1 };
        let fast = |s: &[f64], lo: f64, hi: f64| {
            transition(s, narrow + c, dir, lo, hi).is_some_and(|t| t as f64 <= rule.edge)
        };
        if !fast(&sw, m[narrow], m[wide]) || !fast(&sb, b[narrow], b[wide]) {
            return None;
        }
        // The narrow side stays narrow and dim over a twist's length
        // beyond its window (or to the profile's end).
        let mid = (m[wide] * m[narrow]).sqrt();
        let dim = (b[wide] * b[narrow]).sqrt();
        let mut to_end = false;
        let stays = (1..=rule.stay).all(|k| {
            let at = narrow as isize - dir * k as isize;
            let out = at < 0 || at as usize >= m.len();
            to_end |= out;
            out || (m[at as usize] < mid && b[at as usize] < dim)
        });
        if !stays {
            return None;
        }
        // Nor does it widen and brighten again between the profile's end
        // and the tip (the samples left out there), as a fibre does
        // beyond a twist at its end.
        let beyond = ends[if dir > 0 { 0 } else { 1 }];
        let again = beyond
            .iter()
            .filter(|&&(w, p)| w >= mid && p - rule.background >= dim)
            .count();
        if to_end && again >= END_AGAIN {
            return None;
        }
        let (mut lo, mut hi) = (wide, wide);
        while lo > 0 && m[lo - 1] > mid {
            lo -= 1;
        }
        while hi + 1 < m.len() && m[hi + 1] > mid {
            hi += 1;
        }
        Some(WidthFailure {
            test: WidthTest::PairEnd,
            stretch: [lo + c, hi + c],
            width: m[wide],
            value: q,
            limit,
            reference: m[narrow],
        })
    })
}
