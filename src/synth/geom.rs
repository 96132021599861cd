//! Plane geometry for the ground truth: distances to variable-width
//! polylines; Feret diameters and minimum-area rectangles through the
//! analysis's [`geometry`] (tested there against brute force). Distances
//! between points and to segments are [`crate::geom`]'s.
//!
//! Written here rather than taken from a crate because the ground truth needs
//! them on `f64` sub-pixel points with per-vertex half-widths, which the
//! image crates (integer pixel geometry) do not offer.

use crate::analysis::geometry;
use crate::geom::{dist, point_segment};

/// Segments in chunks of this many, each with a bounding circle, so that a
/// distance query skips most of a long fibre.
const CHUNK: usize = 16;

/// A polyline with a half-width at every vertex (a fibre's shape: every
/// point within the interpolated half-width of the centreline), prepared for
/// fast "distance to the edge" queries.
#[derive(Debug, Clone)]
pub struct WidePolyline {
    points: Vec<[f64; 2]>,
    half_widths: Vec<f64>,
    /// (centre, radius) of the vertices of each chunk of segments.
    chunks: Vec<([f64; 2], f64)>,
    max_half_width: f64,
}

impl WidePolyline {
    /// Prepares the queries; `half_widths` has one value per point.
    pub fn new(points: &[[f64; 2]], half_widths: &[f64]) -> Self {
        assert_eq!(points.len(), half_widths.len());
        let mut chunks = Vec::new();
        let nseg = points.len().saturating_sub(1).max(1);
        let mut start = 0;
        while start < nseg {
            let end = (start + CHUNK).min(points.len() - 1);
            let pts = &points[start..=end];
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in pts {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
            let r = pts
                .iter()
                .map(|p| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt())
                .fold(0.0, f64::max);
            chunks.push((c, r));
            start += CHUNK;
        }
        WidePolyline {
            points: points.to_vec(),
            half_widths: half_widths.to_vec(),
            chunks,
            max_half_width: half_widths.iter().copied().fold(0.0, f64::max),
        }
    }

    /// The centreline's vertices.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// The half-width at each vertex.
    pub fn half_widths(&self) -> &[f64] {
        &self.half_widths
    }

    /// Distance from `p` to this shape's edge (negative inside), if it is
    /// below `cap`; `None` otherwise.
    pub fn edge_distance(&self, p: [f64; 2], cap: f64) -> Option<f64> {
        let mut best = cap;
        let mut found = false;
        if self.points.len() == 1 {
            let d = dist(p, self.points[0]) - self.half_widths[0];
            return (d < cap).then_some(d);
        }
        for (ci, &(c, r)) in self.chunks.iter().enumerate() {
            if dist(p, c) - r - self.max_half_width >= best {
                continue;
            }
            let start = ci * CHUNK;
            let end = (start + CHUNK).min(self.points.len() - 1);
            for i in start..end {
                let (d, t) = point_segment(p, self.points[i], self.points[i + 1]);
                let hw = self.half_widths[i] + t * (self.half_widths[i + 1] - self.half_widths[i]);
                let e = d - hw;
                if e < best {
                    best = e;
                    found = true;
                }
            }
        }
        found.then_some(best)
    }

    /// Axis-aligned bounding box of the shape, `[x0, y0, x1, y1]`.
    pub fn bbox(&self) -> [f64; 4] {
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in &self.points {
            b[0] = b[0].min(p[0]);
            b[1] = b[1].min(p[1]);
            b[2] = b[2].max(p[0]);
            b[3] = b[3].max(p[1]);
        }
        let m = self.max_half_width;
        [b[0] - m, b[1] - m, b[2] + m, b[3] + m]
    }
}

/// Whether two boxes, each grown by `margin`, intersect.
pub fn boxes_near(a: [f64; 4], b: [f64; 4], margin: f64) -> bool {
    a[0] - margin <= b[2] && b[0] - margin <= a[2] && a[1] - margin <= b[3] && b[1] - margin <= a[3]
}

/// The largest distance between two of the points (Feret diameter), by the
/// analysis's rotating calipers: truth and analysis measure alike.
pub fn feret_diameter(points: &[[f64; 2]]) -> f64 {
    geometry::diameter(&geometry::convex_hull(points.to_vec()))
}

/// The long side of the minimum-area rectangle enclosing the points (F_max
/// of the paper's curl), by the analysis's rotating calipers.
pub fn min_area_rect_long_side(points: &[[f64; 2]]) -> f64 {
    geometry::min_area_rect(&geometry::convex_hull(points.to_vec())).long
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feret_of_a_square_with_inner_points() {
        let pts = [
            [0.0, 0.0],
            [1.0, 1.0],
            [2.0, 0.0],
            [2.0, 2.0],
            [0.0, 2.0],
            [1.0, 0.5],
        ];
        assert!((feret_diameter(&pts) - 8f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn min_area_rect_of_a_tilted_rectangle() {
        // A 10 x 2 rectangle rotated by 30 degrees.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let pts: Vec<[f64; 2]> = [[0.0, 0.0], [10.0, 0.0], [10.0, 2.0], [0.0, 2.0]]
            .iter()
            .map(|p| [p[0] * c - p[1] * s, p[0] * s + p[1] * c])
            .collect();
        assert!((min_area_rect_long_side(&pts) - 10.0).abs() < 1e-9);
    }

    #[test]
    fn edge_distance_matches_brute_force() {
        let pts: Vec<[f64; 2]> = (0..100)
            .map(|i| [i as f64, (i as f64 * 0.1).sin() * 10.0])
            .collect();
        let hws: Vec<f64> = (0..100).map(|i| 1.0 + (i % 7) as f64 * 0.3).collect();
        let w = WidePolyline::new(&pts, &hws);
        for q in [[50.0, 30.0], [-5.0, 0.0], [20.0, 1.0], [99.0, -20.0]] {
            let mut brute = f64::INFINITY;
            for i in 0..99 {
                let (d, t) = point_segment(q, pts[i], pts[i + 1]);
                brute = brute.min(d - (hws[i] + t * (hws[i + 1] - hws[i])));
            }
            let got = w.edge_distance(q, 1e9).unwrap();
            assert!((got - brute).abs() < 1e-9, "{q:?}: {got} vs {brute}");
        }
        assert_eq!(w.edge_distance([50.0, 300.0], 10.0), None);
    }
}
