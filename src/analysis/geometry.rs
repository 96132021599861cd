//! Blob geometry: convex hull, Feret diameter and the minimum-area rotated
//! bounding rectangle (whose long side is the paper's F_max).
//!
//! Both measures are taken on the convex hull by rotating calipers
//! (Shamos 1978; Toussaint 1983): the diameter is attained by an antipodal
//! vertex pair, and the minimum-area rectangle has a side collinear with a
//! hull edge (Freeman & Shapira 1975), so walking the edges with pointers to
//! the extreme vertices finds both in linear time.
//!
//! A blob's pixels are unit squares: its hull is taken over pixel centres
//! and [`PIXEL_EXTENT`] is added to lengths, so a run of n pixels measures n.

use super::label::Labelling;

/// What a blob's extent adds to the distance between its outermost pixel
/// centres: half a pixel at each end.
pub const PIXEL_EXTENT: f64 = 1.0;

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn d2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// The convex hull, counter-clockwise in a y-up frame (Andrew's monotone
/// chain), without collinear vertices. Fewer than three distinct points give
/// those points.
///
/// ```
/// use fibregrasp::analysis::geometry::convex_hull;
/// let h = convex_hull(vec![[0.0, 0.0], [2.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 2.0], [1.0, 0.0]]);
/// assert_eq!(h.len(), 4);
/// ```
pub fn convex_hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    // Unstable: points that compare equal are equal, and go in the dedup.
    pts.sort_unstable_by(|a, b| a.partial_cmp(b).expect("finite coordinates"));
    pts.dedup();
    monotone_chain(pts)
}

/// [`convex_hull`] of points given in increasing (y, x) order without
/// repeats, as a blob's rows give them: the same hull, vertex for vertex,
/// without the sort (which was most of the hull's cost). The chain runs on
/// the points with their axes swapped, which are in its order; swapping
/// mirrors the plane, so its hull comes back clockwise, and is reversed and
/// started at the smallest (x, y) vertex as [`convex_hull`]'s is.
///
/// ```
/// use fibregrasp::analysis::geometry::{convex_hull, convex_hull_of_rows};
/// let rows = [[1.0, 0.0], [3.0, 0.0], [0.0, 1.0], [4.0, 1.0], [2.0, 2.0]];
/// assert_eq!(convex_hull_of_rows(&rows), convex_hull(rows.to_vec()));
/// ```
pub fn convex_hull_of_rows(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    debug_assert!(pts
        .windows(2)
        .all(|w| (w[0][1], w[0][0]) < (w[1][1], w[1][0])));
    if pts.len() < 3 {
        let mut v = pts.to_vec();
        v.sort_unstable_by(|a, b| a.partial_cmp(b).expect("finite coordinates"));
        return v;
    }
    let swapped = pts.iter().map(|p| [p[1], p[0]]).collect();
    let mut hull: Vec<[f64; 2]> = monotone_chain(swapped)
        .iter()
        .rev()
        .map(|q| [q[1], q[0]])
        .collect();
    let first = (0..hull.len())
        .min_by(|&i, &j| hull[i].partial_cmp(&hull[j]).expect("finite coordinates"))
        .unwrap_or(0);
    hull.rotate_left(first);
    hull
}

/// Andrew's monotone chain over points sorted in (x, y) order without
/// repeats (fewer than three: those points).
fn monotone_chain(pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(pts.len() + 1);
    for &p in &pts {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower = hull.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

/// The hull of a blob's pixel centres, from the first and last pixel of each
/// row (the only candidates for hull vertices).
pub fn blob_hull(lab: &Labelling, blob: usize) -> Vec<[f64; 2]> {
    let b = &lab.blobs[blob];
    let rows = (b.bbox[3] - b.bbox[1] + 1) as usize;
    let mut ext = vec![(u32::MAX, 0u32); rows];
    for r in lab.blob_runs(blob) {
        let e = &mut ext[(r.y - b.bbox[1]) as usize];
        e.0 = e.0.min(r.x0);
        e.1 = e.1.max(r.x1);
    }
    let mut pts = Vec::with_capacity(2 * rows);
    for (i, &(a, z)) in ext.iter().enumerate() {
        if a == u32::MAX {
            continue;
        }
        let y = (b.bbox[1] as usize + i) as f64;
        pts.push([a as f64, y]);
        if z != a {
            pts.push([z as f64, y]);
        }
    }
    convex_hull_of_rows(&pts)
}

/// The largest distance between two hull vertices (the Feret diameter of the
/// hull's points), by rotating calipers.
///
/// ```
/// use fibregrasp::analysis::geometry::{convex_hull, diameter};
/// let h = convex_hull(vec![[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]);
/// assert_eq!(diameter(&h), 5.0);
/// ```
pub fn diameter(hull: &[[f64; 2]]) -> f64 {
    let n = hull.len();
    match n {
        0 | 1 => return 0.0,
        2 => return d2(hull[0], hull[1]).sqrt(),
        _ => {}
    }
    let mut best = 0.0f64;
    let mut j = 1;
    for i in 0..n {
        let a = hull[i];
        let b = hull[(i + 1) % n];
        // Advance j while the triangle (a, b, hull[j]) grows.
        while cross(a, b, hull[(j + 1) % n]).abs() > cross(a, b, hull[j]).abs() {
            j = (j + 1) % n;
        }
        best = best.max(d2(a, hull[j])).max(d2(b, hull[j]));
    }
    best.sqrt()
}

/// A rotated rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotatedRect {
    /// Centre `[x, y]`.
    pub center: [f64; 2],
    /// Long side.
    pub long: f64,
    /// Short side.
    pub short: f64,
    /// Direction of the long side, degrees in (−90, 90].
    pub angle_deg: f64,
}

/// The minimum-area rectangle enclosing a convex hull, by rotating calipers.
///
/// ```
/// use fibregrasp::analysis::geometry::{convex_hull, min_area_rect};
/// // A 45°-tilted 4×2 rectangle.
/// let s = std::f64::consts::FRAC_1_SQRT_2;
/// let pts = vec![[0.0, 0.0], [4.0 * s, 4.0 * s], [4.0 * s - 2.0 * s, 4.0 * s + 2.0 * s], [-2.0 * s, 2.0 * s]];
/// let r = min_area_rect(&convex_hull(pts));
/// assert!((r.long - 4.0).abs() < 1e-9 && (r.short - 2.0).abs() < 1e-9);
/// assert!((r.angle_deg - 45.0).abs() < 1e-9);
/// ```
pub fn min_area_rect(hull: &[[f64; 2]]) -> RotatedRect {
    let n = hull.len();
    if n < 3 {
        let (a, b) = match n {
            0 => ([0.0, 0.0], [0.0, 0.0]),
            1 => (hull[0], hull[0]),
            _ => (hull[0], hull[1]),
        };
        let angle = (b[1] - a[1]).atan2(b[0] - a[0]).to_degrees();
        return RotatedRect {
            center: [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0],
            long: d2(a, b).sqrt(),
            short: 0.0,
            angle_deg: crate::contract::fold_axis_deg(angle),
        };
    }
    let dot = |p: [f64; 2], u: [f64; 2]| p[0] * u[0] + p[1] * u[1];
    let mut best: Option<(f64, RotatedRect)> = None;
    // Pointers to the vertices extreme along the edge (max), across it (max
    // distance from the edge line) and against it (min).
    let (mut jmax, mut jfar, mut jmin) = (1usize, 1usize, 0usize);
    for i in 0..n {
        let a = hull[i];
        let b = hull[(i + 1) % n];
        let len = d2(a, b).sqrt();
        let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let v = [-u[1], u[0]];
        if i == 0 {
            jmin = (0..n)
                .min_by(|&p, &q| dot(hull[p], u).total_cmp(&dot(hull[q], u)))
                .expect("n >= 3");
        }
        while dot(hull[(jmax + 1) % n], u) > dot(hull[jmax], u) + 1e-12 {
            jmax = (jmax + 1) % n;
        }
        // Interior points lie left of every edge (counter-clockwise hull).
        while cross(a, b, hull[(jfar + 1) % n]) > cross(a, b, hull[jfar]) + 1e-12 {
            jfar = (jfar + 1) % n;
        }
        while dot(hull[(jmin + 1) % n], u) < dot(hull[jmin], u) - 1e-12 {
            jmin = (jmin + 1) % n;
        }
        let (lo, hi) = (dot(hull[jmin], u), dot(hull[jmax], u));
        let (h0, h1) = (dot(a, v), dot(hull[jfar], v));
        let (w, h) = (hi - lo, (h1 - h0).abs());
        let area = w * h;
        if best.as_ref().is_none_or(|(ba, _)| area < *ba - 1e-9) {
            let cu = (lo + hi) / 2.0;
            let cv = (h0 + h1) / 2.0;
            let center = [cu * u[0] + cv * v[0], cu * u[1] + cv * v[1]];
            let (long, short, dir) = if w >= h { (w, h, u) } else { (h, w, v) };
            let angle = dir[1].atan2(dir[0]).to_degrees();
            best = Some((
                area,
                RotatedRect {
                    center,
                    long,
                    short,
                    angle_deg: crate::contract::fold_axis_deg(angle),
                },
            ));
        }
    }
    best.expect("n >= 3").1
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        /// The hull of a blob's rows without the sort is the sorted one's,
        /// vertex for vertex: rows of random extents, some empty, some of
        /// one pixel (a vertical line, a single point).
        #[test]
        fn the_hull_of_rows_is_the_convex_hull(
            rows in prop::collection::vec(prop::option::of((0u32..40, 0u32..12)), 1..30),
        ) {
            let mut pts = Vec::new();
            for (y, r) in rows.iter().enumerate() {
                if let Some((a, len)) = *r {
                    pts.push([a as f64, y as f64]);
                    if len > 0 {
                        pts.push([(a + len) as f64, y as f64]);
                    }
                }
            }
            prop_assert_eq!(convex_hull_of_rows(&pts), convex_hull(pts.clone()));
        }
    }

    fn brute_diameter(pts: &[[f64; 2]]) -> f64 {
        let mut b = 0.0f64;
        for &p in pts {
            for &q in pts {
                b = b.max(d2(p, q));
            }
        }
        b.sqrt()
    }

    /// The slow obvious minimum-area rectangle: try every hull edge's
    /// direction and project every point.
    fn brute_rect(pts: &[[f64; 2]], hull: &[[f64; 2]]) -> (f64, f64) {
        let n = hull.len();
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..n {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            let len = d2(a, b).sqrt();
            let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
            let v = [-u[1], u[0]];
            let pu: Vec<f64> = pts.iter().map(|p| p[0] * u[0] + p[1] * u[1]).collect();
            let pv: Vec<f64> = pts.iter().map(|p| p[0] * v[0] + p[1] * v[1]).collect();
            let w = pu.iter().cloned().fold(f64::MIN, f64::max)
                - pu.iter().cloned().fold(f64::MAX, f64::min);
            let h = pv.iter().cloned().fold(f64::MIN, f64::max)
                - pv.iter().cloned().fold(f64::MAX, f64::min);
            if w * h < best.0 {
                best = (w * h, w.max(h));
            }
        }
        best
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn calipers_equal_brute_force(pts in proptest::collection::vec((0i32..40, 0i32..40), 3..40)) {
            let pts: Vec<[f64; 2]> = pts.into_iter().map(|(x, y)| [x as f64, y as f64]).collect();
            let hull = convex_hull(pts.clone());
            prop_assert!((diameter(&hull) - brute_diameter(&pts)).abs() < 1e-9);
            if hull.len() >= 3 {
                let r = min_area_rect(&hull);
                let (area, _) = brute_rect(&pts, &hull);
                prop_assert!((r.long * r.short - area).abs() < 1e-6 * area.max(1.0), "{:?} vs {}", r, area);
                // Every point lies inside the rectangle.
                let t = r.angle_deg.to_radians();
                let (u, v) = ([t.cos(), t.sin()], [-t.sin(), t.cos()]);
                for p in &pts {
                    let q = [p[0] - r.center[0], p[1] - r.center[1]];
                    prop_assert!((q[0] * u[0] + q[1] * u[1]).abs() <= r.long / 2.0 + 1e-6);
                    prop_assert!((q[0] * v[0] + q[1] * v[1]).abs() <= r.short / 2.0 + 1e-6);
                }
            }
        }
    }

    #[test]
    fn hull_of_collinear_points_is_its_ends() {
        let h = convex_hull(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]);
        assert_eq!(h, vec![[0.0, 0.0], [3.0, 3.0]]);
        assert!((diameter(&h) - 18f64.sqrt()).abs() < 1e-12);
        let r = min_area_rect(&h);
        assert_eq!(r.short, 0.0);
        assert!((r.angle_deg - 45.0).abs() < 1e-9);
    }
}
