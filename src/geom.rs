//! Plane geometry on `[x, y]` points in `f64`: the distance between two
//! points and from a point to a segment, and the line through a set of
//! points.
//!
//! It depends on nothing else in the crate but [`crate::mat2`], so that the analysis, the
//! synthetic scenes and the tracker can all use it without depending on each
//! other. Each function keeps the exact order of floating-point operations
//! its users were tuned with: the two point–segment distances below are not
//! interchangeable in the last bit (see [`point_segment_along`]).

/// Euclidean distance.
///
/// ```
/// use fibregrasp::geom::dist;
/// assert_eq!(dist([0.0, 0.0], [3.0, 4.0]), 5.0);
/// assert_eq!(dist([1.0, 1.0], [1.0, 1.0]), 0.0);
/// ```
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    dist2(a, b).sqrt()
}

/// Squared Euclidean distance, for comparisons that need no square root.
///
/// ```
/// use fibregrasp::geom::dist2;
/// assert_eq!(dist2([0.0, 0.0], [3.0, 4.0]), 25.0);
/// assert_eq!(dist2([3.0, 4.0], [0.0, 0.0]), 25.0);
/// ```
pub fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// The point of the segment `a`–`b` nearest to `p`, and its parameter `t`
/// in 0..=1 (`a + t·(b − a)`); `a` itself for a segment of no length.
fn nearest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> ([f64; 2], f64) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ([a[0] + t * dx, a[1] + t * dy], t)
}

/// Distance from `p` to the segment `a`–`b`, and the parameter `t` in 0..=1
/// of the nearest point.
///
/// ```
/// use fibregrasp::geom::point_segment;
/// assert_eq!(point_segment([1.0, 2.0], [0.0, 0.0], [4.0, 0.0]), (2.0, 0.25));
/// // Beyond an end: the distance to that end, t clamped.
/// assert_eq!(point_segment([7.0, 4.0], [0.0, 0.0], [4.0, 0.0]), (5.0, 1.0));
/// // A segment of no length is its point.
/// assert_eq!(point_segment([3.0, 4.0], [0.0, 0.0], [0.0, 0.0]), (5.0, 0.0));
/// ```
pub fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let (q, t) = nearest_on_segment(p, a, b);
    (dist(p, q), t)
}

/// Squared distance from `p` to the segment `a`–`b`: the square of
/// [`point_segment`]'s distance before its square root, so that a minimum
/// over many segments needs one root.
///
/// ```
/// use fibregrasp::geom::point_segment_dist2;
/// assert_eq!(point_segment_dist2([1.0, 2.0], [0.0, 0.0], [4.0, 0.0]), 4.0);
/// assert_eq!(point_segment_dist2([-3.0, 4.0], [0.0, 0.0], [4.0, 0.0]), 25.0);
/// ```
pub fn point_segment_dist2(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    dist2(p, nearest_on_segment(p, a, b).0)
}

/// Distance from `p` to the segment `a`–`b`, and how far along the line
/// from `a` towards `b` the foot of the perpendicular from `p` lies, in
/// length units and *not* clamped: negative before `a`, above |ab| beyond
/// `b` (0 for a segment of no length). What a renderer needs to cut a
/// stroke square at its ends.
///
/// The distance is taken with `hypot` from `p − a − t·(b − a)`, which can
/// differ from [`point_segment`]'s in the last bit; the drawn test scenes
/// are made with this one.
///
/// ```
/// use fibregrasp::geom::point_segment_along;
/// assert_eq!(point_segment_along([1.0, 2.0], [0.0, 0.0], [4.0, 0.0]), (2.0, 1.0));
/// // Before `a`: the distance to `a`, and a negative position along.
/// assert_eq!(point_segment_along([-3.0, 4.0], [0.0, 0.0], [4.0, 0.0]), (5.0, -3.0));
/// ```
pub fn point_segment_along(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2
    } else {
        0.0
    };
    let tc = t.clamp(0.0, 1.0);
    let d = (p[0] - a[0] - tc * dx).hypot(p[1] - a[1] - tc * dy);
    (d, t * l2.sqrt())
}

/// The line through `points`: their middle, the unit direction of their
/// principal axis ([`crate::mat2::principal_axis`] of their covariance;
/// pointing either way) and their number; `None` for none.
///
/// ```
/// use fibregrasp::geom::fit_line;
/// let pts = [[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0]];
/// assert_eq!(fit_line(pts.into_iter()), Some(([1.5, 1.0], [1.0, 0.0], 4.0)));
/// assert_eq!(fit_line(std::iter::empty()), None);
/// ```
pub fn fit_line(points: impl Iterator<Item = [f64; 2]>) -> Option<([f64; 2], [f64; 2], f64)> {
    let (mut n, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for [dx, dy] in points {
        n += 1.0;
        sx += dx;
        sy += dy;
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if n == 0.0 {
        return None;
    }
    let (cx, cy) = (sx / n, sy / n);
    let (vxx, vxy, vyy) = (sxx / n - cx * cx, sxy / n - cx * cy, syy / n - cy * cy);
    let u = crate::mat2::principal_axis([[vxx, vxy], [vxy, vyy]]);
    Some(([cx, cy], u, n))
}
