//! Polylines parametrised by arc length: the centreline of a fibre as the
//! grasp search and the length measurement see it.

// The distance between vertices, here for the stages that measure along
// polylines.
use crate::geom::dist;

/// A polyline with its cumulative length L(i) at every vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    points: Vec<[f64; 2]>,
    cum: Vec<f64>,
}

impl Polyline {
    /// Builds the polyline; repeated consecutive points are dropped.
    ///
    /// ```
    /// use fibregrasp::analysis::polyline::Polyline;
    /// let p = Polyline::new(vec![[0.0, 0.0], [3.0, 4.0], [3.0, 4.0], [3.0, 10.0]]);
    /// assert_eq!(p.len(), 3);
    /// assert_eq!(p.length(), 11.0);
    /// assert_eq!(p.point_at(5.0), [3.0, 4.0]);
    /// assert_eq!(p.point_at(8.0), [3.0, 7.0]);
    /// ```
    pub fn new(points: Vec<[f64; 2]>) -> Self {
        let mut pts: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        for p in points {
            if pts.last() != Some(&p) {
                pts.push(p);
            }
        }
        let mut cum = Vec::with_capacity(pts.len());
        let mut acc = 0.0;
        for i in 0..pts.len() {
            if i > 0 {
                acc += dist(pts[i - 1], pts[i]);
            }
            cum.push(acc);
        }
        Polyline { points: pts, cum }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no vertices.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The vertices.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// L(i) for every vertex.
    pub fn cumulative(&self) -> &[f64] {
        &self.cum
    }

    /// L(n): the total length (0 for fewer than two vertices).
    pub fn length(&self) -> f64 {
        self.cum.last().copied().unwrap_or(0.0)
    }

    /// The point at arc length `s`, clamped to the ends.
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        let n = self.points.len();
        if n == 0 {
            return [0.0, 0.0];
        }
        if s <= 0.0 || n == 1 {
            return self.points[0];
        }
        if s >= self.length() {
            return self.points[n - 1];
        }
        // First vertex with cum > s.
        let i = self.cum.partition_point(|&c| c <= s);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let seg = self.cum[i] - self.cum[i - 1];
        let t = (s - self.cum[i - 1]) / seg;
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// The same curve, traversed from the other end.
    pub fn reversed(&self) -> Polyline {
        let mut p = self.points.clone();
        p.reverse();
        Polyline::new(p)
    }
}

/// The angle at `vertex` between the rays to `p` and to `q`, in degrees, 0..=180.
///
/// ```
/// use fibregrasp::analysis::polyline::angle_deg;
/// assert!((angle_deg([1.0, 0.0], [0.0, 0.0], [-1.0, 0.0]) - 180.0).abs() < 1e-9);
/// assert!((angle_deg([1.0, 0.0], [0.0, 0.0], [0.0, 1.0]) - 90.0).abs() < 1e-9);
/// ```
pub fn angle_deg(p: [f64; 2], vertex: [f64; 2], q: [f64; 2]) -> f64 {
    let u = [p[0] - vertex[0], p[1] - vertex[1]];
    let v = [q[0] - vertex[0], q[1] - vertex[1]];
    let cross = u[0] * v[1] - u[1] * v[0];
    let dot = u[0] * v[0] + u[1] * v[1];
    cross.abs().atan2(dot).to_degrees()
}
