//! One edge stepping out while the other goes straight on (beyond the
//! paper): where a fibre lying along another ends.
//!
//! Two fibres lying along each other, one partly over the other, make one
//! object a little wider than either. The width tests (`width.rs`) compare
//! widths, and the pair's width is only 1.25–1.35 times its host's where
//! the partner stands 0.5–1.9 px beyond the host's edge, while a single
//! fibre's own width wanders as much along it. What the pair shows and a
//! single fibre does not is *where* the width changes: at the partner's
//! tip, one edge steps out and stays out, and the other edge goes straight
//! on. A single fibre's width wanders, and twists, with both edges at once;
//! a bend or a kink moves both edges the same way.
//!
//! At every point of the centreline's core, each edge is fitted by a line
//! over a window on either side ([`WINDOW_PX`]), leaving out a gap about
//! the point ([`GAP_PX`]: the partner's rounded tip and the blur), in the
//! frame of that point (its tangent and normal), so that the fits are the
//! same for both edges of a bend and cancel. The jump of each edge across
//! the point is the difference of its two fits there. A point shows a step
//! when:
//! - one edge jumps by at least [`MIN_STEP_PX`] (what an image shows of a
//!   partner's edge beyond its host's), and that jump, less twice the other
//!   edge's, is at least `edge_step_sigmas` times the edges' own noise (the
//!   spread of their position along the object);
//! - the fits over windows twice as long show the same (less twice the
//!   other edge's jump, at least [`LONG_AGREES`] of it): a single noisy
//!   stretch does not;
//! - the wider side's median width stays at least half the step (and at
//!   least [`STAY_MIN_PX`]) wider over [`STAY_PX`] than the narrower
//!   side's: a speck on the edge is a bump, not a step;
//! - the centreline turns less than [`MAX_TURN_DEG`] between the windows
//!   (a kink's inner and outer edges differ);
//! - the peak grey level does not dip about the point below
//!   [`super::width::TWIST_PEAK_FRACTION`] of the sides' (a twist, darker
//!   than both its sides, where the fibre is drawn wider on one side).
//!
//! The edges' noise is the fibre's own: the spread of both edges' jumps
//! at every point of its core ([`jump_noise`]), so that a hair's rough
//! edge asks a larger step than a smooth paper fibre's.
//!
//! Hand-written: the fits are sums over windows, read from prefix sums of
//! the edge points' coordinates, O(1) a point; the obvious fit (summing
//! each window) is the property test's reference. The test costs 4.5 M
//! instructions per analysis of the bench's 50-fibre frame, 3.2 % of the
//! analysis (callgrind, `docs/notes/evaluation.md`).
//!
//! On the 19 generated sets (`edge_step_sigmas` = 3.5): false graspable
//! objects 20 → 12, graspable objects of two fibres 15 → 9, no graspable
//! fibre lost; the graspable single fibres' largest score is 1.7, the
//! hair scans' 2.9; the caught pairs score 4.3–54.

use crate::stats::{median, median_in_place};

/// Each edge's fit on either side of a point (px along the centreline).
pub const WINDOW_PX: f64 = 8.0;
/// Left out on either side of the point (px): a partner's rounded tip and
/// the blur spread the step over about this much.
pub const GAP_PX: f64 = 2.0;
/// The smallest step (px): a partner standing less beyond its host's edge
/// is not one the image shows.
pub const MIN_STEP_PX: f64 = 0.5;
/// The long windows' step, less twice their other edge's, is at least
/// this fraction of the short windows'.
pub const LONG_AGREES: f64 = 0.6;
/// The wider side stays wider over this far (px).
pub const STAY_PX: f64 = 20.0;
/// ... by at least this much (px), and half the step.
pub const STAY_MIN_PX: f64 = 0.3;
/// ... and by at most this many times the step: a width that grows much
/// more than the step is the fibre's own, wandering on its wider side.
pub const STAY_MAX_STEPS: f64 = 2.0;
/// The most the centreline turns between the two windows (degrees).
pub const MAX_TURN_DEG: f64 = 20.0;
/// The least noise assumed (px): edges of a noise-free image are not
/// exact either (the sampling).
pub const NOISE_FLOOR_PX: f64 = 0.02;

/// The rule, in samples of the centreline.
#[derive(Debug, Clone, Copy)]
pub struct EdgeStepRule {
    /// `edge_step_sigmas`: how many times the edges' noise the step (less
    /// twice the other edge's move) must be; 0: the test is off.
    pub sigmas: f64,
    /// Arc length between centreline points (px), for the windows.
    pub spacing: f64,
    /// The background's grey level: the peaks' dip is judged above it.
    pub background: f64,
}

/// A step found: where, by how much, and against what noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeStep {
    /// The centreline point of the step.
    pub at: usize,
    /// The stepping edge's jump (px), outward towards the wider side.
    pub step_px: f64,
    /// The other edge's jump (px, outward positive).
    pub other_px: f64,
    /// The edges' noise (px).
    pub noise_px: f64,
    /// (step − 2·|other|) / noise: what `edge_step_sigmas` is held against.
    pub sigmas: f64,
    /// The median widths (px) of the narrower and the wider side.
    pub widths_px: [f64; 2],
    /// The wider side's stretch (centreline points, inclusive).
    pub wide: [usize; 2],
}

/// Each point's normal, as [`super::width::half_max_edges`] takes it.
fn normals(pts: &[[f64; 2]]) -> Vec<Option<[f64; 2]>> {
    let n = pts.len();
    let span = super::width::NORMAL_SPAN;
    (0..n)
        .map(|i| {
            let (a, b) = (pts[i.saturating_sub(span)], pts[(i + span).min(n - 1)]);
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            (l > 0.0).then(|| [-(b[1] - a[1]) / l, (b[0] - a[0]) / l])
        })
        .collect()
}

/// The edge points of one side (image px, relative to `origin`), `None`
/// where no edge was measured.
fn edge_points(
    pts: &[[f64; 2]],
    nrm: &[Option<[f64; 2]>],
    edges: &[[f64; 2]],
    side: usize,
    origin: [f64; 2],
) -> Vec<Option<[f64; 2]>> {
    (0..pts.len())
        .map(|i| {
            let n = nrm[i]?;
            if edges[i] == [0.0, 0.0] {
                return None;
            }
            let e = edges[i][side];
            Some([
                pts[i][0] + e * n[0] - origin[0],
                pts[i][1] + e * n[1] - origin[1],
            ])
        })
        .collect()
}

/// Prefix sums of an edge's points: count, x, y, xx, xy, yy, and how many
/// points were missing.
struct Sums {
    s: Vec<[f64; 6]>,
    missing: Vec<usize>,
}

impl Sums {
    fn new(q: &[Option<[f64; 2]>]) -> Self {
        let mut s = vec![[0.0; 6]; q.len() + 1];
        let mut missing = vec![0; q.len() + 1];
        for (i, p) in q.iter().enumerate() {
            let mut t = s[i];
            match p {
                Some([x, y]) => {
                    t[0] += 1.0;
                    t[1] += x;
                    t[2] += y;
                    t[3] += x * x;
                    t[4] += x * y;
                    t[5] += y * y;
                    missing[i + 1] = missing[i];
                }
                None => missing[i + 1] = missing[i] + 1,
            }
            s[i + 1] = t;
        }
        Sums { s, missing }
    }

    /// The line fitted to points `a..b` in the frame of `p` (tangent `t`,
    /// normal `n`), read at `p`: the edge's offset there along `n`.
    fn offset_at(&self, a: usize, b: usize, p: [f64; 2], t: [f64; 2], n: [f64; 2]) -> Option<f64> {
        if self.missing[b] != self.missing[a] {
            return None;
        }
        let mut w = [0.0; 6];
        for (k, v) in w.iter_mut().enumerate() {
            *v = self.s[b][k] - self.s[a][k];
        }
        let c = w[0];
        if c < 2.0 {
            return None;
        }
        // Sums of d = q − p.
        let (dx, dy) = (w[1] - c * p[0], w[2] - c * p[1]);
        let dxx = w[3] - 2.0 * p[0] * w[1] + c * p[0] * p[0];
        let dxy = w[4] - p[0] * w[2] - p[1] * w[1] + c * p[0] * p[1];
        let dyy = w[5] - 2.0 * p[1] * w[2] + c * p[1] * p[1];
        fit_at_zero(c, [dx, dy], [dxx, dxy, dyy], t, n)
    }
}

/// The line v = α + β·u through points with sums `d` (Σdx, Σdy) and `m`
/// (Σdx², Σdxdy, Σdy²), u along `t` and v along `n`: α.
fn fit_at_zero(c: f64, d: [f64; 2], m: [f64; 3], t: [f64; 2], n: [f64; 2]) -> Option<f64> {
    let su = d[0] * t[0] + d[1] * t[1];
    let sv = d[0] * n[0] + d[1] * n[1];
    let suu = t[0] * t[0] * m[0] + 2.0 * t[0] * t[1] * m[1] + t[1] * t[1] * m[2];
    let suv = t[0] * n[0] * m[0] + (t[0] * n[1] + t[1] * n[0]) * m[1] + t[1] * n[1] * m[2];
    let det = c * suu - su * su;
    if det.abs() < 1e-9 {
        return None;
    }
    Some((sv * suu - su * suv) / det)
}

/// Each edge's position, a 3-sample median along the fibre: one sample
/// whose walk stopped in a dark hole does not tilt a fit.
pub fn median3(edges: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = edges.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            if [a, i, b].iter().any(|&j| edges[j] == [0.0, 0.0]) {
                return edges[i];
            }
            let m = |s: usize| median_in_place(&mut [edges[a][s], edges[i][s], edges[b][s]]);
            [m(0), m(1)]
        })
        .collect()
}

/// The edges' noise (px): the robust spread (1.4826 × the median absolute
/// deviation) of both edges' jumps at every point of the core. A fibre's
/// own wandering edge, noise or structure, sets how large a jump means
/// nothing on it: a hair's rough edge as much as a noisy image.
pub fn jump_noise(jumps: impl Iterator<Item = [f64; 2]>) -> f64 {
    let all: Vec<f64> = jumps.flatten().collect();
    let Some(m) = median(&all) else {
        return NOISE_FLOOR_PX;
    };
    let mut a: Vec<f64> = all.iter().map(|v| (v - m).abs()).collect();
    (1.4826 * median_in_place(&mut a)).max(NOISE_FLOOR_PX)
}

/// The strongest step of the centreline `pts` (edges `edges` from
/// [`super::width::half_max_edges`], peaks `peaks`) within points
/// `core[0]..core[1]`, `None` when no point shows one or the rule is off.
///
/// ```
/// use fibregrasp::analysis::edge_step::{edge_step, EdgeStepRule};
/// // A fibre 3 px wide along x; from x = 60 on, a partner stands 1 px
/// // beyond its upper edge (offsets −1.5 and +1.5, then +2.5).
/// let pts: Vec<[f64; 2]> = (0..120).map(|x| [x as f64, 50.0]).collect();
/// let edges: Vec<[f64; 2]> = (0..120)
///     .map(|x| [-1.5 + 0.03 * ((x * 7) % 5) as f64, if x < 60 { 1.5 } else { 2.5 }])
///     .collect();
/// let peaks = vec![150.0; 120];
/// let rule = EdgeStepRule { sigmas: 5.5, spacing: 1.0, background: 10.0 };
/// let s = edge_step(&pts, &edges, &peaks, [0, 120], &rule).unwrap();
/// assert!((s.step_px - 1.0).abs() < 0.05 && s.at.abs_diff(60) <= 2, "{s:?}");
/// // The same width change with both edges moving half as far: a single
/// // fibre's own.
/// let both: Vec<[f64; 2]> = edges.iter().enumerate()
///     .map(|(x, e)| [if x < 60 { e[0] } else { e[0] - 0.5 }, if x < 60 { 1.5 } else { 2.0 }])
///     .collect();
/// assert_eq!(edge_step(&pts, &both, &peaks, [0, 120], &rule), None);
/// ```
pub fn edge_step(
    pts: &[[f64; 2]],
    edges: &[[f64; 2]],
    peaks: &[f64],
    core: [usize; 2],
    rule: &EdgeStepRule,
) -> Option<EdgeStep> {
    let n = pts.len();
    if rule.sigmas <= 0.0 || edges.len() != n || peaks.len() != n || n == 0 {
        return None;
    }
    let core = [core[0].min(n), core[1].min(n)];
    let samples = |px: f64| ((px / rule.spacing.max(1e-9)).round() as usize).max(1);
    let (w, g, stay) = (samples(WINDOW_PX), samples(GAP_PX), samples(STAY_PX));
    let long = 2 * w;
    if core[1] < core[0] + 2 * (g + long) + 1 {
        return None;
    }
    let edges = median3(edges);
    let nrm = normals(pts);
    let origin = pts[0];
    let sums: Vec<Sums> = (0..2)
        .map(|side| Sums::new(&edge_points(pts, &nrm, &edges, side, origin)))
        .collect();
    let max_turn = MAX_TURN_DEG.to_radians();
    let heading = |a: [f64; 2], b: [f64; 2]| (b[1] - a[1]).atan2(b[0] - a[0]);
    let width_median = |a: usize, b: usize| -> Option<f64> {
        let v: Vec<f64> = (a..b)
            .filter(|&i| edges[i] != [0.0, 0.0])
            .map(|i| edges[i][1] - edges[i][0])
            .collect();
        median(&v)
    };
    let peak_median = |a: usize, b: usize| -> Option<f64> { median(&peaks[a..b]) };
    // The outward jumps of both edges across k, fitted over `win` samples
    // on either side within the core, where the centreline turns less
    // than `max_turn` between them.
    let jumps = |k: usize, win: usize| -> Option<[f64; 2]> {
        let (b0, b1) = (k.checked_sub(g + win)?, k.checked_sub(g)?);
        let (a0, a1) = (k + g + 1, k + g + 1 + win);
        if b0 < core[0] || a1 > core[1] {
            return None;
        }
        let mut turn = heading(pts[b0], pts[b1]) - heading(pts[a0 - 1], pts[a1 - 1]);
        turn =
            (turn + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        if turn.abs() > max_turn {
            return None;
        }
        let nk = nrm[k]?;
        let tk = [nk[1], -nk[0]];
        let p = [pts[k][0] - origin[0], pts[k][1] - origin[1]];
        let mut j = [0.0; 2];
        for (side, s) in sums.iter().enumerate() {
            let before = s.offset_at(b0, b1, p, tk, nk)?;
            let after = s.offset_at(a0, a1, p, tk, nk)?;
            j[side] = after - before;
        }
        // Outward: the left edge lies at negative offsets.
        Some([-j[0], j[1]])
    };
    // The short windows' jumps, once: for the noise and for the search.
    let short: Vec<Option<[f64; 2]>> = (0..n)
        .map(|k| {
            (k >= core[0] + g + w && k + g + w < core[1])
                .then(|| jumps(k, w))
                .flatten()
        })
        .collect();
    let noise = jump_noise(short.iter().flatten().copied());
    let mut best: Option<EdgeStep> = None;
    for k in core[0] + g + long..core[1] - g - long {
        let Some(j) = short[k] else { continue };
        let side = usize::from(j[1].abs() > j[0].abs());
        let (step, other) = (j[side], j[1 - side]);
        let sigmas = (step.abs() - 2.0 * other.abs()) / noise;
        if step.abs() < MIN_STEP_PX || sigmas < rule.sigmas {
            continue;
        }
        if best.is_some_and(|b| b.sigmas >= sigmas) {
            continue;
        }
        // The long windows agree.
        let Some(lj) = jumps(k, long) else { continue };
        let (lstep, lother) = (lj[side], lj[1 - side]);
        if lstep * step <= 0.0 || lstep.abs() - 2.0 * lother.abs() < LONG_AGREES * step.abs() {
            continue;
        }
        // The wider side stays wider: after k when the edge steps out
        // going on, before k otherwise.
        let before = [k.saturating_sub(g + stay).max(core[0]), k - g];
        let after = [k + g + 1, (k + g + 1 + stay).min(core[1])];
        let (wide, narrow) = if step > 0.0 {
            (after, before)
        } else {
            (before, after)
        };
        if wide[1] - wide[0] < stay || narrow[1] - narrow[0] < w {
            continue;
        }
        let (Some(ww), Some(wn)) = (
            width_median(wide[0], wide[1]),
            width_median(narrow[0], narrow[1]),
        ) else {
            continue;
        };
        let stays = ww - wn;
        if stays < STAY_MIN_PX.max(0.5 * step.abs()) || stays > STAY_MAX_STEPS * step.abs() {
            continue;
        }
        // Not a twist: the peak does not dip about k.
        let dip = peaks[k.saturating_sub(g + w / 2).max(core[0])..(k + g + w / 2 + 1).min(core[1])]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let sides = match (
            peak_median(before[0], before[1]),
            peak_median(after[0], after[1]),
        ) {
            (Some(a), Some(b)) => a.min(b),
            _ => continue,
        };
        if dip - rule.background < super::width::TWIST_PEAK_FRACTION * (sides - rule.background) {
            continue;
        }
        best = Some(EdgeStep {
            at: k,
            step_px: step.abs(),
            other_px: other * step.signum(),
            noise_px: noise,
            sigmas,
            widths_px: [wn, ww],
            wide: [wide[0], wide[1] - 1],
        });
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The obvious fit: each window's points summed anew.
    fn offset_direct(
        q: &[Option<[f64; 2]>],
        a: usize,
        b: usize,
        p: [f64; 2],
        t: [f64; 2],
        n: [f64; 2],
    ) -> Option<f64> {
        let pts: Vec<[f64; 2]> = q[a..b].iter().copied().collect::<Option<Vec<_>>>()?;
        let c = pts.len() as f64;
        let (mut d, mut m) = ([0.0; 2], [0.0; 3]);
        for q in &pts {
            let (x, y) = (q[0] - p[0], q[1] - p[1]);
            d[0] += x;
            d[1] += y;
            m[0] += x * x;
            m[1] += x * y;
            m[2] += y * y;
        }
        if c < 2.0 {
            return None;
        }
        fit_at_zero(c, d, m, t, n)
    }

    proptest! {
        #[test]
        fn prefix_sum_fits_match_the_obvious_fit(
            pts in proptest::collection::vec((0.0f64..2000.0, 0.0f64..2000.0, proptest::bool::weighted(0.95)), 12..60),
            a in 0usize..6, len in 3usize..6, angle in 0.0f64..6.3,
        ) {
            let q: Vec<Option<[f64; 2]>> = pts.iter().map(|&(x, y, ok)| ok.then_some([x, y])).collect();
            let s = Sums::new(&q);
            let b = (a + len).min(q.len());
            let p = [q.len() as f64, 7.0];
            let (t, n) = ([angle.cos(), angle.sin()], [-angle.sin(), angle.cos()]);
            let fast = s.offset_at(a, b, p, t, n);
            let slow = offset_direct(&q, a, b, p, t, n);
            match (fast, slow) {
                (Some(f), Some(s)) => prop_assert!((f - s).abs() <= 1e-6 * (1.0 + s.abs()), "{f} {s}"),
                (f, s) => prop_assert_eq!(f.is_some(), s.is_some()),
            }
        }
    }

    /// A straight fibre along x, width 3 px, with a partner from x = 60
    /// standing `stick` px beyond its upper edge, and noise of about
    /// `noise` px on each edge.
    fn fibre(stick: f64, noise: f64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>, Vec<f64>) {
        let n = 140;
        let pts: Vec<[f64; 2]> = (0..n).map(|x| [x as f64, 40.0]).collect();
        let jitter = |x: usize, s: usize| noise * (((x * 37 + s * 11) % 13) as f64 / 6.0 - 1.0);
        let edges = (0..n)
            .map(|x| {
                [
                    -1.5 + jitter(x, 0),
                    1.5 + if x >= 60 { stick } else { 0.0 } + jitter(x, 1),
                ]
            })
            .collect();
        (pts, edges, vec![150.0; n])
    }

    const RULE: EdgeStepRule = EdgeStepRule {
        sigmas: 5.5,
        spacing: 1.0,
        background: 10.0,
    };

    #[test]
    fn a_partner_ending_along_a_fibre_is_a_step_of_one_edge() {
        let (pts, edges, peaks) = fibre(1.0, 0.1);
        let s = edge_step(&pts, &edges, &peaks, [3, 137], &RULE).expect("a step");
        assert!(s.at.abs_diff(60) <= 2, "{s:?}");
        assert!((s.step_px - 1.0).abs() < 0.15, "{s:?}");
        assert!(
            s.wide[0] >= 60 && s.widths_px[1] > s.widths_px[0] + 0.8,
            "{s:?}"
        );
    }

    #[test]
    fn a_step_smaller_than_the_image_shows_or_the_noise_is_none() {
        let (pts, edges, peaks) = fibre(0.4, 0.02);
        assert_eq!(edge_step(&pts, &edges, &peaks, [3, 137], &RULE), None);
        let (pts, edges, peaks) = fibre(0.7, 0.3);
        assert_eq!(edge_step(&pts, &edges, &peaks, [3, 137], &RULE), None);
    }

    #[test]
    fn a_speck_on_the_edge_is_a_bump_not_a_step() {
        let (pts, mut edges, peaks) = fibre(0.0, 0.05);
        for e in &mut edges[60..68] {
            e[1] += 1.0;
        }
        assert_eq!(edge_step(&pts, &edges, &peaks, [3, 137], &RULE), None);
    }

    #[test]
    fn a_twist_darker_than_its_sides_is_not_a_step() {
        let (pts, edges, mut peaks) = fibre(1.0, 0.05);
        assert!(edge_step(&pts, &edges, &peaks, [3, 137], &RULE).is_some());
        for p in &mut peaks[57..63] {
            *p = 60.0;
        }
        assert_eq!(edge_step(&pts, &edges, &peaks, [3, 137], &RULE), None);
    }

    #[test]
    fn a_kink_moves_both_edges_and_is_not_a_step() {
        // The centreline turns 40 degrees at x = 60: the edges' fits in the
        // frame of the kink differ on its inner and outer side.
        let n = 140;
        let turn = 40f64.to_radians();
        let pts: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                if i < 60 {
                    [i as f64, 40.0]
                } else {
                    let s = (i - 60) as f64;
                    [60.0 + s * turn.cos(), 40.0 + s * turn.sin()]
                }
            })
            .collect();
        let edges = vec![[-1.5, 1.5]; n];
        assert_eq!(
            edge_step(&pts, &edges, &vec![150.0; n], [3, 137], &RULE),
            None
        );
    }

    #[test]
    fn the_rule_at_zero_is_off() {
        let (pts, edges, peaks) = fibre(1.5, 0.02);
        let off = EdgeStepRule {
            sigmas: 0.0,
            ..RULE
        };
        assert_eq!(edge_step(&pts, &edges, &peaks, [3, 137], &off), None);
    }
}
