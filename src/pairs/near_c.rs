//! What the frame after the put-down shows near the crossing C: each
//! fibre's own straight fit there, for C and the angle, and whether A's
//! line runs on across B.
//!
//! The rigid fits of A's and B's pre-move centrelines ([`super::check`](mod@super::check))
//! place each fibre as a whole; near C a whole-fibre fit is off by what a
//! small turn moves its far parts, and the pre-move skeleton's own jitter.
//! So C is measured again from the pixels near it: each fibre's points
//! within the straight stretch the plan chose C on (half of
//! `straight_um` either side of C, and a few pixels beyond), the junction
//! where the two overlap left out ([`straight_crossing`]). The angle is of
//! the fibres' chords over that stretch, as the plan and the truth take a
//! fibre's tangent: each side of the junction fitted by its own straight
//! line, read at the chord's end. One line through both sides is not that
//! chord where a fibre bends near C (a thin fibre's bend a few pixels past
//! the junction tilted it by 3°). C is where the two fibres' centrelines
//! meet, each a parabola through both sides: a straight line across the
//! junction's gap misses a bent fibre's centreline at C by about its
//! sagitta (a pixel on a circle 100 px across). A fibre that ends a few
//! pixels past the junction has too little of that side for a line: its
//! other side's line alone says where it lies at C, and its direction is
//! halfway between that line and the rigid fit's tangent (each may be a
//! degree or two off: the line over the 10 px of one side by the pixels'
//! quantisation, the rigid fit by how the put-down turned the fibre).
//!
//! A's pre-move shape is the part of A the analysis saw then: a dim
//! stretch (a twist seen edge-on) may have cut A into pieces, of which
//! the check knows one. Whether A crosses B is then told by the frame
//! itself ([`runs_across`]): A's line, extended, shows foreground on both
//! sides of B next to it.

use super::extent::Mask;
use crate::analysis::polyline::Polyline;

/// How far (px) a point may lie from a fibre's fitted centreline to be
/// fitted near C: the rigid fit's error across the fibre, a straight
/// stretch's bow (`straight_dev_um`, about a pixel), and a pixel more for
/// a fibre that bends near C (a 30° bend 8 px past C is about 2 px off
/// the rigid fit's line by the chord's end, where its side's line is read).
const NEAR_LINE_PX: f64 = 3.0;

/// Points more than this (px) from their side's first straight fit are
/// left out of the second: a pixel's quantisation and more.
const OUTLIER_PX: f64 = 1.0;

/// Points each side of the junction a fibre's straight fit needs.
const PER_SIDE: usize = 3;

/// How far (px) beyond the chord's ends (half of `straight_um` from C)
/// each side's points are gathered: so that a side's line is read where
/// it has points on both sides, not at the end of its span, where a
/// pixel's quantisation tilts it most.
const BEYOND_END_PX: f64 = 4.0;

/// How far along (px) a side's points must spread for a line of their
/// own: over fewer pixels, a pixel's quantisation at a fibre's tip tilts
/// it by degrees where it is read, `half_window` from C.
const SIDE_SPAN_PX: f64 = 6.0;

/// Points the one side of a fibre that ends just past the junction needs
/// for its line alone to say where the fibre lies at C: most of a side's
/// span (about 11 px from the junction to the stretch's end and beyond,
/// a run's middle per pixel along a fibre near a pixel axis).
const ONE_SIDED_MIN: usize = 8;

/// How much farther (px) C may lie from the rigid fits' crossing than the
/// two lines' distance allows: a straight fit further off is not trusted.
const MOVE_MAX_PX: f64 = 3.0;

/// A fibre near C, as the rigid fit put it.
#[derive(Debug, Clone, Copy)]
pub struct Near {
    /// Its tangent at C (unit).
    pub tangent: [f64; 2],
    /// Its half width (px).
    pub half: f64,
}

/// One fibre as measured near C.
struct Measured {
    /// Its centreline's point at C (where the rigid fit crosses it): with
    /// `through`, the line C is met on.
    at: [f64; 2],
    /// Its direction there (unit), for where the two fibres meet.
    through: [f64; 2],
    /// Its chord over the stretch (unit): the direction the angle is of.
    chord: [f64; 2],
}

/// The line `y = a + b x` that fits `(x, y)` best (least squares); `None`
/// when the x do not spread.
fn line_of(pts: &[[f64; 2]]) -> Option<[f64; 2]> {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
    let (sxx, sxy) = pts.iter().fold((0.0, 0.0), |(xx, xy), p| {
        (xx + (p[0] - mx).powi(2), xy + (p[0] - mx) * (p[1] - my))
    });
    (sxx > 1e-6).then(|| [my - sxy / sxx * mx, sxy / sxx])
}

/// The parabola `y = a + b x + c x²` that fits `(x, y)` best (least
/// squares), as `[a, b]`: its height and slope at `x = 0`; `None` when the
/// x do not spread enough for it. `scale` is about the x's reach, for the
/// sums' sake.
fn parabola_at_0(pts: &[[f64; 2]], scale: f64) -> Option<[f64; 2]> {
    // The normal equations in x / scale, solved by Cramer's rule.
    let mut s = [0.0; 5];
    let mut t = [0.0; 3];
    for p in pts {
        let x = p[0] / scale;
        let mut xk = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += xk;
            if k < 3 {
                t[k] += xk * p[1];
            }
            xk *= x;
        }
    }
    let m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    let det3 = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(m);
    if d.abs() < 1e-9 * s[0].powi(3) {
        return None;
    }
    let with = |col: usize| {
        let mut c = m;
        for (row, v) in c.iter_mut().zip(t) {
            row[col] = v;
        }
        det3(c) / d
    };
    Some([with(0), with(1) / scale])
}

/// One fibre measured near C from `points`: those within
/// `half_window` + [`BEYOND_END_PX`] of C along the rigid fit's tangent
/// and [`NEAR_LINE_PX`] across it, the junction with the other fibre left
/// out, on each side of the junction a straight line (fitted twice, the
/// points more than [`OUTLIER_PX`] off the first left out of the second).
///
/// The chord is the line through the two sides' lines `half_window` px
/// before and after C: the fibre's tangent as the plan and the rigid fits
/// take it (`geometry::tangent` over half of `straight_um` either side).
/// One line through both sides is that only for a straight fibre: where
/// it bends a few pixels past the junction, the line follows the bend's
/// start and misses where it leads by the chord's end. Where the fibre
/// lies at C, and its direction there, are of a parabola fitted to both
/// sides: a line across the junction's gap misses a bent fibre's
/// centreline at C by about its sagitta (a pixel on a circle 100 px
/// across). A fibre whose points on one side spread over less than
/// [`SIDE_SPAN_PX`] (it ends just past the junction) lies at C where its
/// other side's line alone puts it, if that side has [`ONE_SIDED_MIN`]
/// points, and its chord is halfway between that line and the rigid
/// fit's tangent.
fn measure(
    points: &[[f64; 2]],
    c: [f64; 2],
    this: Near,
    other: Near,
    half_window: f64,
) -> Option<Measured> {
    let (u, v) = (this.tangent, other.tangent);
    let n = [-u[1], u[0]];
    // The junction: within both halves and a margin of the other's line.
    let junction = other.half + this.half + 2.0;
    let reach = half_window + BEYOND_END_PX;
    // Each point as (along u, across: along n) from C.
    let mut sides: [Vec<[f64; 2]>; 2] = [Vec::new(), Vec::new()];
    for p in points {
        let d = [p[0] - c[0], p[1] - c[1]];
        let along = d[0] * u[0] + d[1] * u[1];
        let across = d[0] * n[0] + d[1] * n[1];
        let from_other = (d[0] * v[1] - d[1] * v[0]).abs();
        if along.abs() <= reach && across.abs() <= NEAR_LINE_PX && from_other > junction {
            sides[(along > 0.0) as usize].push([along, across]);
        }
    }
    let to_frame = |x: f64, y: f64| [x * u[0] + y * n[0], x * u[1] + y * n[1]];
    let unit = |w: [f64; 2]| {
        let l = w[0].hypot(w[1]);
        [w[0] / l, w[1] / l]
    };
    // The straight line of one side, fitted twice.
    let side_line = |side: &mut Vec<[f64; 2]>| {
        let [a, b] = line_of(side)?;
        side.retain(|p| (p[1] - a - b * p[0]).abs() <= OUTLIER_PX);
        (side.len() >= PER_SIDE).then(|| line_of(side)).flatten()
    };
    let spans = |side: &Vec<[f64; 2]>| {
        let (lo, hi) = side
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p[0]), hi.max(p[0]))
            });
        side.len() >= PER_SIDE && hi - lo >= SIDE_SPAN_PX
    };
    let long_sides = [spans(&sides[0]), spans(&sides[1])];
    if long_sides == [false, false] {
        return None;
    }
    if long_sides != [true, true] {
        // The fibre ends within a few pixels past the junction (a put-down
        // that slid along itself to just beyond B): its one long side's
        // line, extended across the junction, is where it lies at C. Its
        // chord is halfway between that line and the rigid fit's tangent:
        // each was up to 2° off where the other was within 1° (the line
        // over some 10 px by the pixels' quantisation, placement 156 of
        // seeds 7001–7100; the rigid fit by the put-down's own turn,
        // placement 27), and the two errors are the measurements' own.
        let long = &mut sides[usize::from(long_sides[1])];
        if long.len() < ONE_SIDED_MIN {
            return None;
        }
        let [a, b] = side_line(long)?;
        let off = to_frame(0.0, a);
        let half_turn = b.atan() / 2.0;
        return Some(Measured {
            at: [c[0] + off[0], c[1] + off[1]],
            through: unit(to_frame(1.0, b)),
            chord: to_frame(half_turn.cos(), half_turn.sin()),
        });
    }
    let mut ends = [[0.0; 2]; 2];
    for (k, side) in sides.iter_mut().enumerate() {
        let [a, b] = side_line(side)?;
        let x = if k == 0 { -half_window } else { half_window };
        ends[k] = [x, a + b * x];
    }
    let both: Vec<[f64; 2]> = sides.concat();
    let [a, b] = parabola_at_0(&both, reach)?;
    let e = [ends[1][0] - ends[0][0], ends[1][1] - ends[0][1]];
    let off = to_frame(0.0, a);
    Some(Measured {
        at: [c[0] + off[0], c[1] + off[1]],
        through: unit(to_frame(1.0, b)),
        chord: unit(to_frame(e[0], e[1])),
    })
}

/// Where the lines through `p` along `u` and through `q` along `v` meet.
fn meet(p: [f64; 2], u: [f64; 2], q: [f64; 2], v: [f64; 2]) -> Option<[f64; 2]> {
    let den = u[0] * v[1] - u[1] * v[0];
    if den.abs() < 1e-6 {
        return None;
    }
    let w = [q[0] - p[0], q[1] - p[1]];
    let t = (w[0] * v[1] - w[1] * v[0]) / den;
    Some([p[0] + t * u[0], p[1] + t * u[1]])
}

/// C and the two directions (A's, B's) from each fibre's points near C
/// (`measure`): `points` (the frame's centreline points near `c`, the
/// rigid fits' crossing) within `half_window` px of C along it (and a few
/// beyond), the junction left out. C is where the two fibres' centrelines
/// meet; each direction is its fibre's chord over `half_window` either
/// side of C (a fibre with too little of one side, `SIDE_SPAN_PX`, lies
/// where its other side's line alone puts it, its chord halfway between
/// that line and the rigid fit's tangent). `None` when either fibre has
/// too few points on both sides of the junction, or C lies farther from
/// `c` than the fits can be off.
///
/// ```
/// use fibregrasp::pairs::near_c::{straight_crossing, Near};
/// // A along y = 10.4, B along x = 20.3; the rigid fits a pixel off.
/// let mut pts: Vec<[f64; 2]> = (0..40).map(|x| [x as f64, 10.4]).collect();
/// pts.extend((0..40).map(|y| [20.3, y as f64]));
/// let a = Near { tangent: [1.0, 0.0], half: 2.0 };
/// let b = Near { tangent: [0.0, 1.0], half: 2.0 };
/// let (c, u, v) = straight_crossing(&pts, [21.0, 11.0], a, b, 14.0).unwrap();
/// assert!((c[0] - 20.3).abs() < 1e-9 && (c[1] - 10.4).abs() < 1e-9);
/// assert!(u[1].abs() < 1e-9 && v[0].abs() < 1e-9);
/// ```
pub fn straight_crossing(
    points: &[[f64; 2]],
    c: [f64; 2],
    a: Near,
    b: Near,
    half_window: f64,
) -> Option<([f64; 2], [f64; 2], [f64; 2])> {
    let ma = measure(points, c, a, b, half_window)?;
    let mb = measure(points, c, b, a, half_window)?;
    let at = meet(ma.at, ma.through, mb.at, mb.through)?;
    let d = (at[0] - c[0]).hypot(at[1] - c[1]);
    (d <= MOVE_MAX_PX).then_some((at, ma.chord, mb.chord))
}

/// How far beyond B's edge (px, across B) A's foreground is looked for on
/// each side: from a blur's reach past B's edge, over a few pixels.
const BEYOND_EDGE_PX: [f64; 2] = [2.5, 6.5];

/// Share of the samples on each side that must be foreground.
const SIDE_SHARE: f64 = 0.75;

/// Whether A's line through `c` (B's crossing with it) along `u` shows
/// foreground on both sides of B next to it: from `BEYOND_EDGE_PX`
/// beyond B's edge (B along `v`, `b_half` px half wide), a pixel either
/// side of the line counted. A put-down that fell short of B has its
/// foreground on one side only.
///
/// ```
/// use fibregrasp::analysis::foreground::Foreground;
/// use fibregrasp::analysis::label::Run;
/// use fibregrasp::pairs::extent::Mask;
/// use fibregrasp::pairs::near_c::runs_across;
/// // B along y = 20 (rows 19..=21), A along x = 20 from y = 0 to `end`.
/// let frame = |end: u32| {
///     let mut runs = Vec::new();
///     for y in 0..40 {
///         if (19..=21).contains(&y) {
///             runs.push(Run { y, x0: 0, x1: 39 });
///         } else if y <= end {
///             runs.push(Run { y, x0: 19, x1: 21 });
///         }
///     }
///     Foreground { width: 40, height: 40, owner: vec![None; runs.len()], runs }
/// };
/// let mask = |f: &Foreground| Mask::new(f, [0.0, 0.0, 39.0, 39.0], |_| true);
/// let across = frame(39);
/// assert!(runs_across(&mask(&across), [20.0, 20.0], [0.0, 1.0], [1.0, 0.0], 1.5));
/// let short = frame(24);
/// assert!(!runs_across(&mask(&short), [20.0, 20.0], [0.0, 1.0], [1.0, 0.0], 1.5));
/// ```
pub fn runs_across(mask: &Mask, c: [f64; 2], u: [f64; 2], v: [f64; 2], b_half: f64) -> bool {
    let sin = (u[0] * v[1] - u[1] * v[0]).abs();
    if sin < 0.2 {
        return false;
    }
    let n = [-u[1], u[0]];
    [-1.0, 1.0].iter().all(|side| {
        let (mut fg, mut all) = (0usize, 0usize);
        let mut d = b_half + BEYOND_EDGE_PX[0];
        while d <= b_half + BEYOND_EDGE_PX[1] + 1e-9 {
            let t = side * d / sin;
            let p = [c[0] + t * u[0], c[1] + t * u[1]];
            all += 1;
            if [0.0, 1.0, -1.0]
                .iter()
                .any(|k| mask.at([p[0] + k * n[0], p[1] + k * n[1]]))
            {
                fg += 1;
            }
            d += 0.5;
        }
        fg as f64 >= SIDE_SHARE * all as f64
    })
}

/// `line` extended straight by `by` px beyond both ends (along its end
/// tangents): where A would reach if it went on past what of it the
/// check knows.
pub fn extended(line: &Polyline, by: f64) -> Polyline {
    let len = line.length();
    let mut pts = vec![super::extent::extended_point(line, -by)];
    pts.extend_from_slice(line.points());
    pts.push(super::extent::extended_point(line, len + by));
    Polyline::new(pts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::foreground::Foreground;
    use crate::pairs::geometry;

    /// The foreground of bands `half` px either side of each polyline
    /// (a pixel is foreground where its centre is that near), 100 px square.
    fn bands(lines: &[(&Polyline, f64)]) -> Foreground {
        let size = 100i64;
        let mask: Vec<u32> = (0..size * size)
            .map(|i| {
                let q = [(i % size) as f64, (i / size) as f64];
                let near = lines.iter().any(|(l, half)| {
                    l.points()
                        .windows(2)
                        .any(|w| crate::geom::point_segment(q, w[0], w[1]).0 <= *half)
                });
                u32::from(near)
            })
            .collect();
        crate::pairs::tests::foreground_of(&mask, size, size)
    }

    /// A fibre down +y through `c`, `before` px before it, turning by
    /// `turn_deg` (towards +x) about `at` px past C, over a few pixels (σ
    /// `spread` px of a Gaussian curvature, as the generator draws kinks),
    /// and on straight: a polyline of half-pixel steps.
    fn bent(c: [f64; 2], before: f64, at: f64, turn_deg: f64, spread: f64) -> Polyline {
        let (step, mut heading) = (0.5, std::f64::consts::FRAC_PI_2);
        let mut p = [c[0], c[1] - before];
        let mut pts = vec![p];
        let mut s = 0.0;
        while s < 2.0 * before {
            let z = (s - before - at) / spread;
            let k = turn_deg.to_radians() * (-0.5 * z * z).exp()
                / (spread * (2.0 * std::f64::consts::PI).sqrt());
            heading -= k * step;
            p = [p[0] + step * heading.cos(), p[1] + step * heading.sin()];
            pts.push(p);
            s += step;
        }
        Polyline::new(pts)
    }

    /// C and the angle near C measured on `fg`, against the truth: A along
    /// y = 50.3, B `b` (half width `b_half`), the rigid fits' C half a
    /// pixel off and their tangents A's and B's before the bend.
    fn errors(b: &Polyline, b_half: f64) -> (f64, f64) {
        let a = Polyline::new(vec![[5.0, 50.3], [95.0, 50.3]]);
        let fg = bands(&[(&a, 2.0), (b, b_half)]);
        let longest = 3.0 * 2.0f64.max(b_half) + 2.0;
        let pts = Mask::new(&fg, [0.0, 0.0, 99.0, 99.0], |_| true).middles(longest);
        let h = 300.0 / 11.0 / 2.0;
        let near_a = Near {
            tangent: [1.0, 0.0],
            half: 2.0,
        };
        let near_b = Near {
            tangent: [0.0, 1.0],
            half: b_half,
        };
        let (at, ua, ub) = straight_crossing(&pts, [50.8, 50.0], near_a, near_b, h).unwrap();
        let truth = geometry::crossing(&a, b, [50.4, 50.3]).unwrap();
        let true_angle = geometry::line_angle_deg(
            geometry::tangent(&a, truth.s_a, h),
            geometry::tangent(b, truth.s_b, h),
        );
        let angle = geometry::line_angle_deg(ua, ub);
        (crate::geom::dist(at, truth.at), (angle - true_angle).abs())
    }

    #[test]
    fn a_thin_fibre_bent_just_past_c_is_measured_by_its_chord() {
        // B 2.6 px wide, turning by 30° about 8 px past C (as placement 156
        // of the first set's A did): a straight line through both sides is
        // tilted by 3.3° from B's chord over half of `straight_um`.
        let b = bent([50.4, 50.3], 45.0, 8.0, 30.0, 3.0);
        let (c, angle) = errors(&b, 1.3);
        assert!(angle < 1.0, "angle {angle:.2}° off");
        assert!(c < 0.5, "C {c:.2} px off");
    }

    #[test]
    fn a_fibre_ending_just_past_c_is_measured_by_its_one_side() {
        // B ends 7.6 px past C (as placement 193 of the fifth set's
        // check): too few points beyond the junction for a line there, so
        // C was the rigid fits', 1.1 px off.
        let b = Polyline::new(vec![[50.4, 5.0], [50.4, 50.3 + 7.6]]);
        let (c, angle) = errors(&b, 1.5);
        assert!(c < 0.5, "C {c:.2} px off");
        assert!(angle < 1.0, "angle {angle:.2}° off");
    }

    #[test]
    fn c_on_a_fibre_bent_on_a_circle_is_where_its_centreline_is() {
        // B 3 px wide on a circle of radius 50 px through C (as placement
        // 168 of the first set's B): a straight line through both sides
        // misses its centreline at C by about a pixel.
        let (r, c) = (50.0, [50.4, 50.3]);
        let pts = (0..=160)
            .map(|i| {
                let t = (i as f64 - 80.0) / 100.0;
                [c[0] + r - r * t.cos(), c[1] + r * t.sin()]
            })
            .collect();
        let (c, angle) = errors(&Polyline::new(pts), 1.5);
        assert!(c < 0.5, "C {c:.2} px off");
        assert!(angle < 1.0, "angle {angle:.2}° off");
    }
}
