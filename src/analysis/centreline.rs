//! The ordered, smoothed centreline of a single fibre: the curve on which
//! length, curl and the grasp search are measured.
//!
//! 1. **Order.** The pruned skeleton of a single fibre is a path; it is
//!    walked from the end point that comes first in the paper's scan order
//!    (top-most, then left-most), so the order is deterministic.
//! 2. **Smooth.** Counting chain steps (1 per edge step, √2 per diagonal)
//!    overstates the length of a digital curve by up to 8 % (about 5 % on
//!    average over directions), because the chain zig-zags around the true
//!    curve. The chain is smoothed with a Gaussian over its own arc length
//!    (σ = [`SMOOTHING_SIGMA`] px), which removes the pixel staircase (its
//!    periods are a few pixels) while keeping bends of fibre scale: a bend
//!    of radius R shortens by a factor of about σ²/2R², 0.5 % at R = 30 px.
//!    The ends are padded by point reflection (p₋ₖ = 2p₀ − pₖ), which keeps
//!    a straight end straight and leaves each end point where it was.
//!    Smoothing comes before any angle is measured, so Conditions I and II
//!    see the fibre, not its pixels, and a rotated image gives the same
//!    answer.
//! 3. **Tips.** Thinning stops about half a fibre width short of each tip.
//!    Each end is extended along its tangent (taken over the last
//!    [`TANGENT_SPAN`] px) to where the image's grey level along that ray
//!    falls to halfway between the fibre's own brightness near that end and
//!    the background: the tip's edge, to a fraction of a pixel. If the ray
//!    finds no such edge, the extension is half the fibre's width.

use super::polyline::Polyline;
use super::skeleton::NEIGHBOURS;
use crate::geom::dist;

/// σ of the Gaussian smoothing of the skeleton chain, in pixels of arc length.
pub const SMOOTHING_SIGMA: f64 = 3.0;

/// Arc length over which each end's tangent is taken (px).
pub const TANGENT_SPAN: f64 = 6.0;

/// Walks a path skeleton (padded buffer, every pixel with ≤ 2 neighbours)
/// from `start`, returning buffer indices in order.
pub fn order_path(buf: &[u8], w: usize, start: usize) -> Vec<usize> {
    let mut out = vec![start];
    let mut prev = usize::MAX;
    let mut cur = start;
    loop {
        let next = NEIGHBOURS.iter().find_map(|&(dx, dy)| {
            let j = (cur as isize + dx as isize + dy as isize * w as isize) as usize;
            (buf[j] != 0 && j != prev && j != start).then_some(j)
        });
        match next {
            Some(j) if out.len() < buf.len() => {
                prev = cur;
                cur = j;
                out.push(j);
            }
            _ => return out,
        }
    }
}

/// Gaussian smoothing over arc length with point-reflected ends.
///
/// ```
/// use fibregrasp::analysis::centreline::smooth;
/// // A digital line of slope 1/3: the staircase goes, the ends stay.
/// let chain: Vec<[f64; 2]> = (0..31).map(|x| [x as f64, (x as f64 / 3.0).round()]).collect();
/// let s = smooth(&chain, 3.0);
/// assert_eq!(s[0], chain[0]);
/// assert_eq!(s[30], chain[30]);
/// for p in &s[6..25] { assert!((p[1] - p[0] / 3.0).abs() < 0.15, "{p:?}"); }
/// ```
pub fn smooth(chain: &[[f64; 2]], sigma: f64) -> Vec<[f64; 2]> {
    let is_pixel = |v: f64| v == (v as i64) as f64;
    let remember = chain.iter().all(|p| is_pixel(p[0]) && is_pixel(p[1]));
    smooth_weighted(chain, sigma, remember)
}

/// [`smooth`], the Gaussian's weights remembered by their exponent's bits
/// when `remember` (a chain of pixel centres steps by 1 or √2 only, so its
/// weights take a few dozen values), each an `exp` call otherwise.
fn smooth_weighted(chain: &[[f64; 2]], sigma: f64, remember: bool) -> Vec<[f64; 2]> {
    let n = chain.len();
    if n < 3 || sigma <= 0.0 {
        return chain.to_vec();
    }
    let mut s = Vec::with_capacity(n);
    let mut acc = 0.0;
    for i in 0..n {
        if i > 0 {
            acc += dist(chain[i - 1], chain[i]);
        }
        s.push(acc);
    }
    let total = acc;
    let reach = 3.0 * sigma;
    let inv = -1.0 / (2.0 * sigma * sigma);
    let mut weights = remember.then(GaussWeights::new);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let si = s[i];
        let (mut wx, mut wy, mut wsum) = (0.0, 0.0, 0.0);
        let mut add = |p: [f64; 2], sj: f64| {
            let d = sj - si;
            if d.abs() <= reach {
                let x = d * d * inv;
                let wt = match &mut weights {
                    Some(known) => known.exp(x),
                    None => x.exp(),
                };
                wx += wt * p[0];
                wy += wt * p[1];
                wsum += wt;
            }
        };
        // The chain itself, within reach.
        let lo = s.partition_point(|&v| v < si - reach);
        let hi = s.partition_point(|&v| v <= si + reach);
        for j in lo..hi {
            add(chain[j], s[j]);
        }
        // Reflections through the first and last point.
        if si < reach {
            let (p0, end) = (chain[0], s.partition_point(|&v| v <= reach - si));
            for j in 1..end.min(n) {
                add(
                    [2.0 * p0[0] - chain[j][0], 2.0 * p0[1] - chain[j][1]],
                    -s[j],
                );
            }
        }
        if total - si < reach {
            let pn = chain[n - 1];
            for j in (0..n - 1).rev() {
                if total - s[j] > reach {
                    break;
                }
                add(
                    [2.0 * pn[0] - chain[j][0], 2.0 * pn[1] - chain[j][1]],
                    2.0 * total - s[j],
                );
            }
        }
        out.push([wx / wsum, wy / wsum]);
    }
    // The reflection keeps the ends in place; make it exact.
    out[0] = chain[0];
    out[n - 1] = chain[n - 1];
    out
}

/// The smoothing's weights `exp(x)` remembered by the bits of `x`: a chain
/// of pixel centres steps by 1 or √2 only, so along the whole chain its
/// arc-length differences, and the weights, take a few dozen values, each
/// of which would cost a call into libm at every point within reach.
/// Direct-mapped: a slot holds the last exponent that fell into it.
struct GaussWeights {
    /// The exponents' bits; 1.0's in a slot not yet used (the exponents
    /// are never positive).
    keys: [u64; 256],
    /// `exp` of each slot's exponent.
    values: [f64; 256],
}

impl GaussWeights {
    fn new() -> GaussWeights {
        GaussWeights {
            keys: [1.0f64.to_bits(); 256],
            values: [std::f64::consts::E; 256],
        }
    }

    /// `x.exp()`, to the bit.
    #[inline]
    fn exp(&mut self, x: f64) -> f64 {
        let k = x.to_bits();
        let slot = ((k ^ (k >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as usize;
        if self.keys[slot] != k {
            self.keys[slot] = k;
            self.values[slot] = x.exp();
        }
        self.values[slot]
    }
}

/// Moves every point of a smoothed centreline across the fibre to the
/// centroid of the grey level above the local background, sampled along the
/// normal up to `reach` px on either side (half-pixel steps, bilinear).
///
/// Thinning puts the skeleton on pixel centres and, for an even number of
/// pixels across, half a pixel to one side — to which side depends on the
/// peeling order, hence on the image's orientation. The intensity centroid
/// of a symmetric fibre profile is its axis to a small fraction of a pixel,
/// whatever the orientation. The local background is the lower of the mean
/// levels at the two ends of the normal; a point whose profile has no
/// signal above it stays where it is.
///
/// ```
/// use fibregrasp::analysis::centreline::refine_by_centroid;
/// // A fibre whose axis is y = 5.3, on a background of 10.
/// let f = |p: [f64; 2]| 10.0 + 150.0 * (2.0 - (p[1] - 5.3).abs()).clamp(0.0, 1.0);
/// let pts: Vec<[f64; 2]> = (0..10).map(|x| [x as f64, 5.0]).collect();
/// let r = refine_by_centroid(&pts, f, 4.0);
/// assert!(r.iter().all(|p| (p[1] - 5.3).abs() < 0.02), "{r:?}");
/// ```
pub fn refine_by_centroid(
    pts: &[[f64; 2]],
    sample: impl Fn([f64; 2]) -> f64,
    reach: f64,
) -> Vec<[f64; 2]> {
    let n = pts.len();
    if n < 2 {
        return pts.to_vec();
    }
    let steps = (reach / 0.5).ceil() as i32;
    let mut vals = Vec::with_capacity(2 * steps as usize + 1);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (a, b) = (pts[i.saturating_sub(1)], pts[(i + 1).min(n - 1)]);
        let l = dist(a, b);
        if l <= 0.0 {
            out.push(pts[i]);
            continue;
        }
        let nrm = [-(b[1] - a[1]) / l, (b[0] - a[0]) / l];
        vals.clear();
        for k in -steps..=steps {
            let t = k as f64 * 0.5;
            vals.push((t, sample([pts[i][0] + t * nrm[0], pts[i][1] + t * nrm[1]])));
        }
        let m = vals.len();
        let edge = 2.min(m / 2);
        let lo = vals[..edge].iter().map(|v| v.1).sum::<f64>() / edge as f64;
        let hi = vals[m - edge..].iter().map(|v| v.1).sum::<f64>() / edge as f64;
        let base = lo.min(hi);
        let (mut sw, mut st) = (0.0, 0.0);
        for &(t, v) in &vals {
            let wgt = (v - base).max(0.0);
            sw += wgt;
            st += wgt * t;
        }
        if sw <= 0.0 {
            out.push(pts[i]);
            continue;
        }
        let off = (st / sw).clamp(-1.0, 1.0);
        out.push([pts[i][0] + off * nrm[0], pts[i][1] + off * nrm[1]]);
    }
    out
}

/// The unit tangent pointing out of the centreline at its first end
/// (`at_start`) or last end, over `span` of arc length.
pub fn end_tangent(line: &Polyline, at_start: bool, span: f64) -> Option<[f64; 2]> {
    let len = line.length();
    if len <= 0.0 {
        return None;
    }
    let span = span.min(len);
    let (end, inner) = if at_start {
        (line.point_at(0.0), line.point_at(span))
    } else {
        (line.point_at(len), line.point_at(len - span))
    };
    let d = dist(end, inner);
    (d > 1e-9).then(|| [(end[0] - inner[0]) / d, (end[1] - inner[1]) / d])
}

/// How far beyond `end`, along `dir`, the grey level `sample` first falls
/// below `level`, searched up to `max` px in quarter-pixel steps and
/// interpolated linearly; `None` if it never does.
///
/// ```
/// use fibregrasp::analysis::centreline::tip_extension;
/// // Brightness 200 up to x = 10.4, then a one-pixel ramp down to 0.
/// let f = |p: [f64; 2]| 200.0 * (10.9 - p[0]).clamp(0.0, 1.0);
/// let e = tip_extension(f, [7.0, 3.0], [1.0, 0.0], 100.0, 10.0).unwrap();
/// assert!((e - 3.4).abs() < 0.05, "{e}");
/// ```
pub fn tip_extension(
    sample: impl Fn([f64; 2]) -> f64,
    end: [f64; 2],
    dir: [f64; 2],
    level: f64,
    max: f64,
) -> Option<f64> {
    const STEP: f64 = 0.25;
    let at = |s: f64| sample([end[0] + s * dir[0], end[1] + s * dir[1]]);
    let mut prev = at(0.0);
    if prev < level {
        return Some(0.0);
    }
    let mut s = 0.0;
    while s < max {
        let next_s = s + STEP;
        let v = at(next_s);
        if v < level {
            let t = (prev - level) / (prev - v);
            return Some(s + t * STEP);
        }
        prev = v;
        s = next_s;
    }
    None
}

/// The centreline with each end extended along its tangent by `ext[0]`
/// (first end) and `ext[1]` (last end) pixels.
pub fn extend(line: &Polyline, ext: [f64; 2]) -> Polyline {
    let mut pts = line.points().to_vec();
    if pts.len() >= 2 {
        if let Some(t) = end_tangent(line, true, TANGENT_SPAN) {
            let p = pts[0];
            pts.insert(0, [p[0] + ext[0] * t[0], p[1] + ext[0] * t[1]]);
        }
        if let Some(t) = end_tangent(line, false, TANGENT_SPAN) {
            let p = *pts.last().expect("non-empty");
            pts.push([p[0] + ext[1] * t[0], p[1] + ext[1] * t[1]]);
        }
    }
    Polyline::new(pts)
}

/// How [`bridge_tip`] follows a fibre through a dim stretch to a cut-off tip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeRule {
    /// The local background level.
    pub background: f64,
    /// The threshold T: foreground from here up.
    pub threshold: f64,
    /// Inside a dim stretch the ridge must stay at or above this level
    /// (clearly above the background); where it falls below, the fibre ends.
    pub bridge_level: f64,
    /// Longest dim stretch bridged (px).
    pub max_gap: f64,
    /// Longest walk in all (px): tips longer than this are not tips.
    pub max_len: f64,
    /// Half the breadth across which the ridge is re-centred (px).
    pub reach: f64,
}

/// Follows the ridge of grey level from a centreline's `end`, outwards along
/// `dir`, through a dim stretch below the threshold to a piece of the fibre
/// beyond it (a tip cut off by a twist seen edge-on), and returns the path
/// from `end` to that piece's own tip — where its ridge falls halfway from
/// its brightness to the background — in half-pixel steps. `None` when the
/// ridge falls to the background first (the fibre ends here), when the dim
/// stretch is longer than `max_gap`, or when the walk exceeds `max_len`.
///
/// At each step the point moves half a pixel along the current direction,
/// then across it to the grey-level centroid (by at most half a step), and
/// the direction turns a quarter of the way towards the step taken, so the
/// walk follows a gently curved fibre. Inside the dim stretch it is the
/// ridge — the brightest point across the walk, within `reach` — that must
/// stay at or above `bridge_level`, not the walked point: a centreline whose
/// end the hysteresis left ragged starts the walk a pixel or two off the
/// ridge of a narrow stretch, and the walk needs a few steps to centre.
///
/// ```
/// use fibregrasp::analysis::centreline::{bridge_tip, BridgeRule};
/// // A fibre along y = 5 on a background of 10: bright up to x = 20, dim
/// // (level 40, below the threshold 60) up to x = 26, bright again up to
/// // x = 35, then background.
/// let f = |p: [f64; 2]| {
///     let across = (2.0 - (p[1] - 5.0).abs()).clamp(0.0, 1.0);
///     let level = if p[0] < 20.0 { 150.0 } else if p[0] < 26.0 { 40.0 }
///         else if p[0] < 35.0 { 150.0 } else { 10.0 };
///     10.0 + (level - 10.0) * across
/// };
/// let rule = BridgeRule { background: 10.0, threshold: 60.0, bridge_level: 25.0,
///     max_gap: 10.0, max_len: 40.0, reach: 3.0 };
/// let path = bridge_tip(f, [15.0, 5.0], [1.0, 0.0], &rule).unwrap();
/// let tip = path.last().unwrap();
/// assert!((tip[0] - 35.0).abs() < 0.6 && (tip[1] - 5.0).abs() < 0.1, "{tip:?}");
/// // A dim stretch longer than max_gap is not bridged.
/// assert!(bridge_tip(f, [15.0, 5.0], [1.0, 0.0], &BridgeRule { max_gap: 4.0, ..rule }).is_none());
/// ```
pub fn bridge_tip(
    sample: impl Fn([f64; 2]) -> f64,
    end: [f64; 2],
    dir: [f64; 2],
    rule: &BridgeRule,
) -> Option<Vec<[f64; 2]>> {
    const STEP: f64 = 0.5;
    #[derive(PartialEq)]
    enum State {
        Fibre,
        Gap(f64),
        Tip(f64),
    }
    let mut state = State::Fibre;
    let (mut p, mut d) = (end, dir);
    let mut prev_v = sample(end);
    let mut path = vec![end];
    let steps = (rule.max_len / STEP).ceil() as usize;
    let across = (rule.reach / 0.5).ceil() as i32;
    for _ in 0..steps {
        let mut q = [p[0] + STEP * d[0], p[1] + STEP * d[1]];
        // Re-centre across the direction of travel.
        let nrm = [-d[1], d[0]];
        let (mut sw, mut st, mut ridge) = (0.0, 0.0, f64::NEG_INFINITY);
        for k in -across..=across {
            let t = k as f64 * 0.5;
            let v = sample([q[0] + t * nrm[0], q[1] + t * nrm[1]]);
            ridge = ridge.max(v);
            let wgt = (v - rule.background).max(0.0);
            sw += wgt;
            st += wgt * t;
        }
        if sw > 0.0 {
            let off = (st / sw).clamp(-STEP / 2.0, STEP / 2.0);
            q = [q[0] + off * nrm[0], q[1] + off * nrm[1]];
        }
        let (sx, sy) = (q[0] - p[0], q[1] - p[1]);
        let sl = sx.hypot(sy);
        if sl > 0.0 {
            let (nx, ny) = (0.75 * d[0] + 0.25 * sx / sl, 0.75 * d[1] + 0.25 * sy / sl);
            let nl = nx.hypot(ny);
            d = [nx / nl, ny / nl];
        }
        let v = sample(q);
        match state {
            State::Fibre => {
                if v < rule.threshold {
                    state = State::Gap(0.0);
                }
            }
            State::Gap(len) => {
                if ridge < rule.bridge_level || len + STEP > rule.max_gap {
                    return None;
                }
                state = if v >= rule.threshold {
                    State::Tip(v)
                } else {
                    State::Gap(len + STEP)
                };
            }
            State::Tip(peak) => {
                let peak = peak.max(v);
                let level = (peak + rule.background) / 2.0;
                if v < level {
                    // The tip's edge, between the last point and this one.
                    let f = ((prev_v - level) / (prev_v - v)).clamp(0.0, 1.0);
                    let last = path[path.len() - 1];
                    path.push([
                        last[0] + f * (q[0] - last[0]),
                        last[1] + f * (q[1] - last[1]),
                    ]);
                    return Some(path);
                }
                state = State::Tip(peak);
            }
        }
        prev_v = v;
        p = q;
        path.push(p);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_a_digital_diagonal_line_gives_its_true_length() {
        // A digital line at 22.5°, where chain counting is worst (~8 % long).
        let n = 200;
        let chain: Vec<[f64; 2]> = (0..=n)
            .map(|x| [x as f64, (x as f64 * 0.41421356).round()])
            .collect();
        let true_len = dist(chain[0], chain[n]);
        let chain_len = Polyline::new(chain.clone()).length();
        assert!(chain_len / true_len > 1.05);
        let smoothed = Polyline::new(smooth(&chain, SMOOTHING_SIGMA)).length();
        assert!(
            (smoothed / true_len - 1.0).abs() < 0.003,
            "{smoothed} vs {true_len}"
        );
    }

    #[test]
    fn smoothing_keeps_a_circle_of_fibre_scale() {
        let r = 40.0;
        let chain: Vec<[f64; 2]> = (0..=300)
            .map(|i| {
                let t = i as f64 / 300.0 * std::f64::consts::PI;
                [(r * t.cos()).round(), (r * t.sin()).round()]
            })
            .collect();
        let len = Polyline::new(smooth(&chain, SMOOTHING_SIGMA)).length();
        let want = std::f64::consts::PI * r;
        assert!((len / want - 1.0).abs() < 0.01, "{len} vs {want}");
    }

    /// [`smooth`] with every weight a call to `exp`: what the remembered
    /// weights must equal to the bit.
    fn smooth_plain(chain: &[[f64; 2]], sigma: f64) -> Vec<[f64; 2]> {
        smooth_weighted(chain, sigma, false)
    }

    #[test]
    fn remembered_weights_smooth_to_the_bit_as_exp_does() {
        // Digital curves (pixel centres: the remembered weights) at many
        // angles and bends, long and short, and the same curves moved off
        // the pixel centres (every weight computed).
        let bits = |v: &[[f64; 2]]| v.iter().map(|p| p.map(f64::to_bits)).collect::<Vec<_>>();
        for k in 0..40 {
            let (a, bend) = (k as f64 * 0.079, (k % 5) as f64 * 0.004);
            let n = 3 + k * 17;
            let chain: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let t = a + bend * i as f64;
                    [
                        (i as f64 * t.cos()).round() + 500.0,
                        (i as f64 * t.sin()).round() - 7.0,
                    ]
                })
                .collect();
            let off: Vec<[f64; 2]> = chain.iter().map(|p| [p[0] + 0.3, p[1] - 0.17]).collect();
            for sigma in [SMOOTHING_SIGMA, 1.3] {
                assert_eq!(
                    bits(&smooth(&chain, sigma)),
                    bits(&smooth_plain(&chain, sigma))
                );
                assert_eq!(bits(&smooth(&off, sigma)), bits(&smooth_plain(&off, sigma)));
            }
        }
    }

    #[test]
    fn order_walks_from_the_start() {
        let w = 6;
        let mut b = vec![0u8; w * 5];
        for &(x, y) in &[(1, 1), (2, 2), (3, 2), (4, 3)] {
            b[y * w + x] = 1;
        }
        let o = order_path(&b, w, w + 1);
        assert_eq!(o, vec![w + 1, 2 * w + 2, 2 * w + 3, 3 * w + 4]);
    }

    #[test]
    fn extension_continues_the_tangent() {
        let line = Polyline::new(vec![[0.0, 0.0], [10.0, 0.0]]);
        let e = extend(&line, [2.0, 3.0]);
        assert_eq!(e.points()[0], [-2.0, 0.0]);
        assert_eq!(*e.points().last().unwrap(), [13.0, 0.0]);
        assert_eq!(e.length(), 15.0);
    }
}
