//! What the frame after the put-down shows near the crossing C: each
//! fibre's own straight fit there, for C and the angle, and whether A's
//! line runs on across B.
//!
//! The rigid fits of A's and B's pre-move centrelines ([`super::check`])
//! place each fibre as a whole; near C a whole-fibre fit is off by what a
//! small turn moves its far parts, and the pre-move skeleton's own jitter.
//! So C is measured again from the pixels near it: each fibre's points
//! within the straight stretch the plan chose C on (half of
//! `straight_um` either side of C), the junction where the two overlap
//! left out, fitted by a straight line; C is where the two lines meet
//! ([`straight_crossing`]).
//!
//! A's pre-move shape is the part of A the analysis saw then: a dim
//! stretch (a twist seen edge-on) may have cut A into pieces, of which
//! the check knows one. Whether A crosses B is then told by the frame
//! itself ([`runs_across`]): A's line, extended, shows foreground on both
//! sides of B next to it.

use super::extent::Mask;
use crate::analysis::polyline::Polyline;
use crate::geom::fit_line;

/// How far (px) a point may lie from a fibre's fitted centreline to be
/// fitted near C: the rigid fit's error across the fibre and a straight
/// stretch's bow (`straight_dev_um`, about a pixel).
const NEAR_LINE_PX: f64 = 2.0;

/// Points more than this (px) from the first straight fit are left out of
/// the second: a pixel's quantisation and more.
const OUTLIER_PX: f64 = 1.0;

/// Points each side of the junction a fibre's straight fit needs.
const PER_SIDE: usize = 3;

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

/// The straight fit of one fibre: a point on it and its direction.
fn straight(
    points: &[[f64; 2]],
    c: [f64; 2],
    this: Near,
    other: Near,
    half_window: f64,
) -> Option<([f64; 2], [f64; 2])> {
    let (u, v) = (this.tangent, other.tangent);
    // The junction: within both halves and a margin of the other's line.
    let junction = other.half + this.half + 2.0;
    let chosen: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|p| {
            let d = [p[0] - c[0], p[1] - c[1]];
            let along = d[0] * u[0] + d[1] * u[1];
            let across = (d[0] * u[1] - d[1] * u[0]).abs();
            let from_other = (d[0] * v[1] - d[1] * v[0]).abs();
            along.abs() <= half_window && across <= NEAR_LINE_PX && from_other > junction
        })
        .collect();
    let sides = |pts: &[[f64; 2]]| {
        let before = pts
            .iter()
            .filter(|p| (p[0] - c[0]) * u[0] + (p[1] - c[1]) * u[1] < 0.0)
            .count();
        (before, pts.len() - before)
    };
    let (a, b) = sides(&chosen);
    if a < PER_SIDE || b < PER_SIDE {
        return None;
    }
    let (m, w, _) = fit_line(chosen.iter().copied())?;
    let kept: Vec<[f64; 2]> = chosen
        .into_iter()
        .filter(|p| ((p[0] - m[0]) * w[1] - (p[1] - m[1]) * w[0]).abs() <= OUTLIER_PX)
        .collect();
    let (a, b) = sides(&kept);
    if a < PER_SIDE || b < PER_SIDE {
        return None;
    }
    let (m, w, _) = fit_line(kept.into_iter())?;
    Some((m, w))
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

/// C and the two directions (A's, B's) from each fibre's straight fit to
/// `points` (the frame's centreline points near `c`, the rigid fits'
/// crossing) within `half_window` px of C along it, the junction left out;
/// `None` when either fibre has too few points on a side of the junction,
/// or the fits meet farther from `c` than they can be off.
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
    let (pa, ua) = straight(points, c, a, b, half_window)?;
    let (pb, ub) = straight(points, c, b, a, half_window)?;
    let at = meet(pa, ua, pb, ub)?;
    let d = (at[0] - c[0]).hypot(at[1] - c[1]);
    (d <= MOVE_MAX_PX).then_some((at, ua, ub))
}

/// How far beyond B's edge (px, across B) A's foreground is looked for on
/// each side: from a blur's reach past B's edge, over a few pixels.
const BEYOND_EDGE_PX: [f64; 2] = [2.5, 6.5];

/// Share of the samples on each side that must be foreground.
const SIDE_SHARE: f64 = 0.75;

/// Whether A's line through `c` (B's crossing with it) along `u` shows
/// foreground on both sides of B next to it: from [`BEYOND_EDGE_PX`]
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
