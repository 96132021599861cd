//! Kinks: abrupt changes of a fibre centreline's direction.
//!
//! A kink is a change of direction of at least [`KinkRule::min_angle_deg`]
//! (10°) that happens within the *kink arc*, [`KinkRule::arc_widths`] (3)
//! fibre widths of centreline: its turn's arc (the central 80 % of the
//! turn, over 0.8) is at most that, or [`MIN_KINK_ARC_PX`] for thin
//! fibres, and the stretches are fitted beyond it ([`MIN_ARC_PX`] at
//! least). Its angle is the
//! angle between the directions of the straight stretches before and after
//! that arc, each a line fitted to [`KinkRule::stretch_widths`] (4) fibre
//! widths of centreline (at least [`MIN_STRETCH_PX`] px), never taken from
//! neighbouring pixels: so the pixel steps of a skeleton, a few pixels
//! long, move no fitted direction by more than a degree or two, and are no
//! kinks.
//!
//! A curly fibre also turns across the kink arc, smoothly: by its
//! curvature times the distance between the two stretches. That bend is
//! taken out. The fibre's curvature at every point is the turn between the
//! stretches before and after it, per px; its bend at a centre is the
//! running median of that curvature over the window, which a kink (a
//! spike of curvature two stretches wide) moves little; the detection runs
//! twice, the second time with the curvature next to the kinks found the
//! first time left out of the median, so that a kink's own turn neither
//! hides it nor makes a ghost one beside it. A curl whose curvature
//! changes over less than about 80 px of arc (at 11 µm/px, 0.9 mm) is
//! followed only in part: it may show as kinks of a little over 10°.
//!
//! ```text
//!   ── B (a stretch) ── ┊  kink arc  ┊ ── C (a stretch) ──
//!                       ┊     ↑      ┊
//!                       centre c: turn = dir(C) − dir(B) − bend
//! ```
//!
//! The turn is computed at every pixel of arc; where it stays beyond the
//! minimum angle, with one sign, is one candidate, centred on the turn's
//! weighted middle; of candidates closer than the window's reach (the arc
//! and a stretch) only the strongest is kept. So two kinks closer than
//! that are seen as one, and kinks nearer a tip than half the arc and a
//! stretch are not seen at all (the stretches do not fit).
//!
//! ```
//! use fibregrasp::analysis::morphology::kinks::find_kinks;
//! // Two straight legs of 60 px meeting at 60°, 3 px wide.
//! let mut pts: Vec<[f64; 2]> = (0..=60).map(|i| [i as f64, 0.0]).collect();
//! let (c, s) = (60f64.to_radians().cos(), 60f64.to_radians().sin());
//! pts.extend((1..=60).map(|i| [60.0 + i as f64 * c, i as f64 * s]));
//! let k = find_kinks(&pts, 3.0);
//! assert_eq!(k.len(), 1);
//! assert!((k[0].angle_deg - 60.0).abs() < 1.0, "{k:?}");
//! assert!((k[0].at[0] - 60.0).abs() < 2.0 && k[0].at[1].abs() < 2.0, "{k:?}");
//! // A half circle of radius 40 px turns by 180°, smoothly: curl, no kink.
//! let arc: Vec<[f64; 2]> = (0..=180).map(|d| {
//!     let a = (d as f64).to_radians();
//!     [40.0 * a.cos(), 40.0 * a.sin()]
//! }).collect();
//! assert!(find_kinks(&arc, 3.0).is_empty());
//! // A skeleton's pixel staircase, rising 1 px every 3: no kink either.
//! let stairs: Vec<[f64; 2]> = (0..150).map(|i| [i as f64, (i / 3) as f64]).collect();
//! assert!(find_kinks(&stairs, 3.0).is_empty());
//! ```

use crate::geom::dist;

/// What counts as a kink, in fibre widths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinkRule {
    /// The kink arc: the most centreline a kink may take, in fibre widths;
    /// a change of direction spread over more is curl.
    pub arc_widths: f64,
    /// Length of each straight stretch fitted before and after, in widths.
    pub stretch_widths: f64,
    /// The smallest change of direction that is a kink (degrees).
    pub min_angle_deg: f64,
}

/// The rule the analysis applies: a kink arc of 3 fibre widths, stretches
/// of 4, and 10° as the analysers count kinks.
pub const KINK_RULE: KinkRule = KinkRule {
    arc_widths: 3.0,
    stretch_widths: 4.0,
    min_angle_deg: 10.0,
};

/// The shortest kink arc (px) between the stretches, for thin fibres.
pub const MIN_ARC_PX: f64 = 8.0;

/// The shortest arc (px) a turn may take and still be a kink: the
/// centreline's smoothing rounds even a sharp corner over some 8–10 px.
pub const MIN_KINK_ARC_PX: f64 = 12.0;

/// The shortest stretch fitted (px): a line fitted to fewer pixels of a
/// sub-pixel centreline is off by a degree or more.
pub const MIN_STRETCH_PX: f64 = 10.0;

/// A kink found on a centreline, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FoundKink {
    /// Where it is centred, on the centreline (`[x, y]` px).
    pub at: [f64; 2],
    /// Its arc length from the centreline's first point (px).
    pub s: f64,
    /// The angle between the stretches before and after (degrees, 0–180).
    pub angle_deg: f64,
    /// The arc it takes (px): the central 80 % of its turn, over 0.8.
    pub arc_px: f64,
}

/// The kinks of the centreline `points` of a fibre `width_px` wide, by
/// [`KINK_RULE`], in order along it.
pub fn find_kinks(points: &[[f64; 2]], width_px: f64) -> Vec<FoundKink> {
    find_kinks_by(points, width_px, &KINK_RULE)
}

/// The kinks of `points` by `rule` (see the module's header).
pub fn find_kinks_by(points: &[[f64; 2]], width_px: f64, rule: &KinkRule) -> Vec<FoundKink> {
    let w = if width_px.is_finite() && width_px > 0.0 {
        width_px
    } else {
        1.0
    };
    let h = ((rule.arc_widths * w).max(MIN_ARC_PX) / 2.0).ceil() as usize;
    let l = (rule.stretch_widths * w).max(MIN_STRETCH_PX).ceil() as usize;
    let q = resample(points);
    let n = q.len();
    if n < 2 * (h + l) + 1 {
        return Vec::new();
    }
    let f = Fits {
        sums: Sums::new(&q),
        q: &q,
        h,
        l,
        min_turn: rule.min_angle_deg.to_radians(),
        max_arc: (rule.arc_widths * w).max(MIN_KINK_ARC_PX),
    };
    // The fibre's own curvature at every point: the turn between the
    // stretches before and after it, per px.
    let mut kappa = vec![f64::NAN; n];
    for (j, v) in kappa.iter_mut().enumerate().take(n - l).skip(l) {
        *v = wrap(f.direction(j, j + l) - f.direction(j - l, j)) / l as f64;
    }
    // Twice: the second time with the curvature near the kinks found the
    // first time left out of the fibre's bend, which they would bend.
    let first = f.kinks(&kappa);
    if first.is_empty() {
        return first;
    }
    for k in &first {
        let reach = l as f64 + k.arc_px / 2.0 + 1.0;
        let (a, z) = (
            (k.s - reach).max(0.0) as usize,
            ((k.s + reach) as usize).min(n - 1),
        );
        kappa[a..=z].fill(f64::NAN);
    }
    f.kinks(&kappa)
}

/// A resampled centreline with what the detector fits on it.
struct Fits<'a> {
    /// The prefix sums of `q`.
    sums: Sums,
    /// The centreline, a point every pixel of arc.
    q: &'a [[f64; 2]],
    /// Half the kink arc (px).
    h: usize,
    /// A stretch (px).
    l: usize,
    /// The minimum angle (radians).
    min_turn: f64,
    /// The most arc a kink's turn may take (px): a turn over more is curl.
    max_arc: f64,
}

impl Fits<'_> {
    /// The direction of the line fitted to points `a..=b`.
    fn direction(&self, a: usize, b: usize) -> f64 {
        self.sums.direction(self.q, a, b)
    }

    /// The kinks, with `kappa` the fibre's curvature (NaN where unknown):
    /// the turn at every centre where the stretches B and C fit, less the
    /// fibre's bend between them (the running median of `kappa` over the
    /// window times the distance between the stretches); its runs beyond
    /// the minimum angle, each at its weighted middle; of those within one
    /// window's reach, the strongest.
    fn kinks(&self, kappa: &[f64]) -> Vec<FoundKink> {
        let (h, l, n) = (self.h, self.l, self.q.len());
        let (lo_c, hi_c) = (h + l, n - h - l);
        let lever = (2 * h + l) as f64;
        let background = running_median(kappa, 2 * h + 2 * l);
        let mut turn = vec![0.0; n];
        for c in lo_c..hi_c {
            let raw = wrap(self.direction(c + h, c + h + l) - self.direction(c - h - l, c - h));
            turn[c] = raw - background[c] * lever;
        }
        let mut found: Vec<(f64, FoundKink)> = Vec::new();
        let mut c = lo_c;
        while c < hi_c {
            if turn[c].abs() < self.min_turn {
                c += 1;
                continue;
            }
            let sign = turn[c].signum();
            let start = c;
            while c < hi_c && turn[c] * sign >= self.min_turn {
                c += 1;
            }
            // The strongest turn, smoothed over three centres.
            let avg = |i: usize| {
                let (a, z) = (i.saturating_sub(1).max(lo_c), (i + 1).min(hi_c - 1));
                (a..=z).map(|j| turn[j] * sign).sum::<f64>() / (z - a + 1) as f64
            };
            let peak_at = (start..c)
                .max_by(|&a, &z| avg(a).total_cmp(&avg(z)))
                .unwrap_or(start);
            let peak = avg(peak_at);
            // A turn still rising at the end of the centres tested is a
            // kink cut off by a tip, not seen whole; a peak below the
            // minimum once smoothed is noise.
            if peak < self.min_turn || peak_at == lo_c || peak_at == hi_c - 1 {
                continue;
            }
            // Centred on the weighted middle of the turn above half its peak.
            let (mut lo, mut hi) = (peak_at, peak_at);
            while lo > lo_c && turn[lo - 1] * sign >= peak / 2.0 {
                lo -= 1;
            }
            while hi + 1 < hi_c && turn[hi + 1] * sign >= peak / 2.0 {
                hi += 1;
            }
            let (mut sw, mut st) = (0.0, 0.0);
            for (j, t) in turn.iter().enumerate().take(hi + 1).skip(lo) {
                sw += t * sign;
                st += t * sign * j as f64;
            }
            let centre = if sw > 0.0 { st / sw } else { peak_at as f64 };
            let ci = (centre.round() as usize).clamp(lo_c, hi_c - 1);
            let arc_px = kink_arc(&self.sums, self.q, ci, h, l, background[ci]);
            if arc_px > self.max_arc {
                // A bend, however strong, spread over more than the kink
                // arc: the curl of a curly fibre.
                continue;
            }
            found.push((
                peak,
                FoundKink {
                    at: self.q[ci],
                    s: centre,
                    angle_deg: peak.to_degrees().min(180.0),
                    arc_px,
                },
            ));
        }
        found.sort_by(|a, z| z.0.total_cmp(&a.0));
        let mut kept: Vec<FoundKink> = Vec::new();
        for (_, k) in found {
            if kept.iter().all(|o| (o.s - k.s).abs() >= lever) {
                kept.push(k);
            }
        }
        kept.sort_by(|a, z| a.s.total_cmp(&z.s));
        kept
    }
}

/// The median of the finite values of `v` within `reach` of each index
/// (0 where there are none), by a sorted window slid along.
fn running_median(v: &[f64], reach: usize) -> Vec<f64> {
    let n = v.len();
    let mut window: Vec<f64> = Vec::with_capacity(2 * reach + 2);
    let insert = |w: &mut Vec<f64>, x: f64| {
        if x.is_finite() {
            let i = w.partition_point(|&y| y < x);
            w.insert(i, x);
        }
    };
    let remove = |w: &mut Vec<f64>, x: f64| {
        if x.is_finite() {
            let i = w.partition_point(|&y| y < x);
            if i < w.len() {
                w.remove(i);
            }
        }
    };
    for &x in v.iter().take(reach) {
        insert(&mut window, x);
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if i + reach < n {
            insert(&mut window, v[i + reach]);
        }
        if i > reach {
            remove(&mut window, v[i - reach - 1]);
        }
        out.push(crate::stats::quantile(&window, 0.5).unwrap_or(0.0));
    }
    out
}

/// The arc (px) a kink centred at `c` takes: between where 10 % and 90 %
/// of the turn across the window (the fibre's bend `k` per px taken out)
/// have happened, over 0.8; within 1 px and the window between the
/// stretches' middles.
fn kink_arc(sums: &Sums, q: &[[f64; 2]], c: usize, h: usize, l: usize, k: f64) -> f64 {
    let half = h + l / 2;
    let (a, z) = (c - half, c + half);
    let local = |j: usize| sums.direction(q, j.saturating_sub(2), (j + 2).min(q.len() - 1));
    let first = local(a);
    let mut cum = Vec::with_capacity(z - a + 1);
    let mut prev = first;
    let mut acc = 0.0;
    for j in a..=z {
        let d = local(j);
        acc += wrap(d - prev);
        prev = d;
        cum.push(acc - k * (j - a) as f64);
    }
    let total = *cum.last().unwrap_or(&0.0);
    if total.abs() < 1e-9 {
        return 1.0;
    }
    let frac = |f: f64| {
        cum.iter()
            .position(|&v| v / total >= f)
            .unwrap_or(cum.len() - 1)
    };
    let (j10, j90) = (frac(0.1), frac(0.9));
    (j90.saturating_sub(j10) as f64 / 0.8).clamp(1.0, (z - a) as f64)
}

/// `points` resampled at every pixel of arc length, from the first point;
/// the last point kept.
fn resample(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(points.len() + 1);
    let Some(&first) = points.first() else {
        return out;
    };
    out.push(first);
    let mut next = 1.0; // arc length of the next sample
    let mut acc = 0.0;
    for w in points.windows(2) {
        let seg = dist(w[0], w[1]);
        while seg > 0.0 && acc + seg >= next {
            let t = (next - acc) / seg;
            out.push([
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ]);
            next += 1.0;
        }
        acc += seg;
    }
    if let Some(&last) = points.last() {
        if out.last().is_some_and(|&p| dist(p, last) > 0.25) {
            out.push(last);
        }
    }
    out
}

/// Prefix sums of a centreline's coordinates (relative to its first
/// point), for the line through any run of its points in constant time.
struct Sums {
    /// Σx, Σy, Σx², Σxy, Σy² of the points before each index, the first
    /// point subtracted from all (so that the sums keep their precision).
    s: Vec<[f64; 5]>,
}

impl Sums {
    fn new(q: &[[f64; 2]]) -> Sums {
        let o = q[0];
        let mut s = Vec::with_capacity(q.len() + 1);
        let mut acc = [0.0; 5];
        s.push(acc);
        for p in q {
            let (x, y) = (p[0] - o[0], p[1] - o[1]);
            acc[0] += x;
            acc[1] += y;
            acc[2] += x * x;
            acc[3] += x * y;
            acc[4] += y * y;
            s.push(acc);
        }
        Sums { s }
    }

    /// The direction (radians) of the line fitted to points `a..=b`
    /// (their principal axis), pointing from `a` towards `b`.
    fn direction(&self, q: &[[f64; 2]], a: usize, b: usize) -> f64 {
        let (lo, hi) = (self.s[a], self.s[b + 1]);
        let n = (b + 1 - a) as f64;
        let m: [f64; 5] = std::array::from_fn(|i| (hi[i] - lo[i]) / n);
        let (vxx, vxy, vyy) = (m[2] - m[0] * m[0], m[3] - m[0] * m[1], m[4] - m[1] * m[1]);
        let phi = 0.5 * (2.0 * vxy).atan2(vxx - vyy);
        let chord = [q[b][0] - q[a][0], q[b][1] - q[a][1]];
        if chord[0] * phi.cos() + chord[1] * phi.sin() < 0.0 {
            phi + std::f64::consts::PI
        } else {
            phi
        }
    }
}

/// An angle folded into (−π, π].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI {
        r - t
    } else {
        r
    }
}

#[cfg(test)]
mod tests;
