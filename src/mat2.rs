//! 2×2 matrices as `[[a, b], [c, d]]` (rows): the linear parts of the maps
//! between image pixels and stage µm, used by the calibration, its fit and
//! the simulated stage, and the principal axis of a scatter of points, used
//! by the valley division and the calibration's settling. Written once here;
//! it depends on nothing else in the crate.

/// A 2×2 matrix, rows first.
pub type Mat2 = [[f64; 2]; 2];

/// The determinant.
///
/// ```
/// assert_eq!(fibregrasp::mat2::det([[11.0, 0.0], [0.0, -11.0]]), -121.0);
/// ```
pub fn det(m: Mat2) -> f64 {
    m[0][0] * m[1][1] - m[0][1] * m[1][0]
}

/// `m · v`.
///
/// ```
/// assert_eq!(fibregrasp::mat2::mul_vec([[1.0, 2.0], [3.0, 4.0]], [1.0, -1.0]), [-1.0, -1.0]);
/// ```
pub fn mul_vec(m: Mat2, v: [f64; 2]) -> [f64; 2] {
    [
        m[0][0] * v[0] + m[0][1] * v[1],
        m[1][0] * v[0] + m[1][1] * v[1],
    ]
}

/// `a · b`.
///
/// ```
/// use fibregrasp::mat2::mul;
/// assert_eq!(mul([[1.0, 2.0], [3.0, 4.0]], [[0.0, 1.0], [1.0, 0.0]]), [[2.0, 1.0], [4.0, 3.0]]);
/// ```
pub fn mul(a: Mat2, b: Mat2) -> Mat2 {
    let col = |j: usize| mul_vec(a, [b[0][j], b[1][j]]);
    let (c0, c1) = (col(0), col(1));
    [[c0[0], c1[0]], [c0[1], c1[1]]]
}

/// The inverse, `None` when `m` is singular (or not finite).
///
/// ```
/// use fibregrasp::mat2::inverse;
/// assert_eq!(inverse([[2.0, 0.0], [0.0, -4.0]]), Some([[0.5, 0.0], [0.0, -0.25]]));
/// assert_eq!(inverse([[1.0, 2.0], [2.0, 4.0]]), None);
/// ```
pub fn inverse(m: Mat2) -> Option<Mat2> {
    let d = det(m);
    if !(d.is_finite() && d.abs() > 1e-12) {
        return None;
    }
    Some([[m[1][1] / d, -m[0][1] / d], [-m[1][0] / d, m[0][0] / d]])
}

/// The principal axis of a symmetric matrix (the scatter or covariance of a
/// set of points; `m[0][1]` is its off-diagonal term, `m[1][0]` is not
/// read): the unit eigenvector of its larger eigenvalue, pointing either
/// way, as `[cos θ, sin θ]` with θ in (−90°, 90°].
///
/// ```
/// use fibregrasp::mat2::principal_axis;
/// assert_eq!(principal_axis([[4.0, 0.0], [0.0, 1.0]]), [1.0, 0.0]);
/// // Points along the diagonal: the axis is the diagonal.
/// let [x, y] = principal_axis([[1.0, 1.0], [1.0, 1.0]]);
/// assert!((x - y).abs() < 1e-15 && (x - 0.5f64.sqrt()).abs() < 1e-15);
/// ```
pub fn principal_axis(m: Mat2) -> [f64; 2] {
    let angle = 0.5 * (2.0 * m[0][1]).atan2(m[0][0] - m[1][1]);
    [angle.cos(), angle.sin()]
}
