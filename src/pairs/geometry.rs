//! The plane geometry of crossings: centrelines made from skeletons, their
//! tangents and straightness, where two centrelines cross, and a grid of
//! the frame's skeleton points for the nearest other object.
//!
//! All in image pixels; the planner and the check convert µm once.

use crate::analysis::foreground::Foreground;
use crate::analysis::polyline::Polyline;
use crate::contract::FibreObject;
use crate::geom::{dist, dist2, fit_line};
use crate::track::Rigid;

/// Skeleton pixels averaged over this many neighbours on each side: the
/// staircase of an 8-connected chain smoothed away (its arc length
/// otherwise overestimates a diagonal fibre's by up to 8 %), while a bend
/// of a fibre (tens of pixels) is kept.
pub const SMOOTH_HALF: usize = 2;

/// The centreline of an ordered skeleton: the pixels' moving average,
/// ends kept.
///
/// ```
/// use fibregrasp::pairs::geometry::centreline;
/// let line = centreline(&[[0, 0], [1, 1], [2, 1], [3, 2], [4, 2], [5, 3]]);
/// assert_eq!(line.len(), 6);
/// assert_eq!(line.points()[0], [0.0, 0.0]);
/// assert_eq!(line.points()[5], [5.0, 3.0]);
/// assert!(line.length() < 5.0f64.hypot(3.0) + 0.5);
/// ```
pub fn centreline(skeleton: &[[u32; 2]]) -> Polyline {
    let n = skeleton.len();
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let h = SMOOTH_HALF.min(i).min(n - 1 - i);
            let (lo, hi) = (i - h, i + h);
            let mut s = [0.0, 0.0];
            for p in &skeleton[lo..=hi] {
                s[0] += p[0] as f64;
                s[1] += p[1] as f64;
            }
            let k = (hi - lo + 1) as f64;
            [s[0] / k, s[1] / k]
        })
        .collect();
    Polyline::new(pts)
}

/// The polyline moved by `m`.
pub fn moved(line: &Polyline, m: &Rigid) -> Polyline {
    Polyline::new(line.points().iter().map(|&p| m.apply(p)).collect())
}

/// The unit tangent at arc length `s`: from the point `h` before to the
/// point `h` after (clamped to the ends).
pub fn tangent(line: &Polyline, s: f64, h: f64) -> [f64; 2] {
    let a = line.point_at((s - h).max(0.0));
    let b = line.point_at((s + h).min(line.length()));
    let d = dist(a, b).max(1e-12);
    [(b[0] - a[0]) / d, (b[1] - a[1]) / d]
}

/// How far (px) the vertices within `h` of arc length `s` stray from the
/// line fitted through them: 0 for a straight stretch.
///
/// ```
/// use fibregrasp::analysis::polyline::Polyline;
/// use fibregrasp::pairs::geometry::deviation;
/// let bent = Polyline::new((0..=40).map(|i| [i as f64, if i > 20 { (i - 20) as f64 } else { 0.0 }]).collect());
/// assert!(deviation(&bent, 5.0, 5.0) < 1e-9);
/// assert!(deviation(&bent, 20.0, 15.0) > 2.0);
/// ```
pub fn deviation(line: &Polyline, s: f64, h: f64) -> f64 {
    let cum = line.cumulative();
    let lo = cum.partition_point(|c| *c < s - h);
    let hi = cum.partition_point(|c| *c <= s + h);
    let window = &line.points()[lo..hi];
    if window.len() < 2 {
        return f64::INFINITY;
    }
    let Some((c, u, _)) = fit_line(window.iter().copied()) else {
        return f64::INFINITY;
    };
    window
        .iter()
        .map(|p| ((p[0] - c[0]) * u[1] - (p[1] - c[1]) * u[0]).abs())
        .fold(0.0, f64::max)
}

/// The arc length of the vertex of `line` nearest to `p`.
pub fn arc_of_nearest(line: &Polyline, p: [f64; 2]) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for (q, c) in line.points().iter().zip(line.cumulative()) {
        let d = dist2(*q, p);
        if d < best.0 {
            best = (d, *c);
        }
    }
    best.1
}

/// Where two centrelines cross.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// The point (px).
    pub at: [f64; 2],
    /// Its arc length along the first line (px).
    pub s_a: f64,
    /// Its arc length along the second line (px).
    pub s_b: f64,
}

/// The crossing of `a` and `b` nearest to `near` (their segments'
/// intersections), `None` when they do not cross.
///
/// ```
/// use fibregrasp::analysis::polyline::Polyline;
/// use fibregrasp::pairs::geometry::crossing;
/// let a = Polyline::new(vec![[0.0, 5.0], [10.0, 5.0]]);
/// let b = Polyline::new(vec![[3.0, 0.0], [3.0, 10.0]]);
/// let c = crossing(&a, &b, [0.0, 0.0]).unwrap();
/// assert_eq!((c.at, c.s_a, c.s_b), ([3.0, 5.0], 3.0, 5.0));
/// let far = Polyline::new(vec![[20.0, 0.0], [20.0, 10.0]]);
/// assert!(crossing(&a, &far, [0.0, 0.0]).is_none());
/// ```
pub fn crossing(a: &Polyline, b: &Polyline, near: [f64; 2]) -> Option<Crossing> {
    let (pa, ca) = (a.points(), a.cumulative());
    let (pb, cb) = (b.points(), b.cumulative());
    let bb = bbox(pb);
    let mut best: Option<(f64, Crossing)> = None;
    for i in 1..pa.len() {
        let (p, q) = (pa[i - 1], pa[i]);
        if p[0].max(q[0]) < bb[0] || p[0].min(q[0]) > bb[2] {
            continue;
        }
        if p[1].max(q[1]) < bb[1] || p[1].min(q[1]) > bb[3] {
            continue;
        }
        for j in 1..pb.len() {
            let (r, s) = (pb[j - 1], pb[j]);
            if let Some((t, u)) = segments(p, q, r, s) {
                let at = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
                let c = Crossing {
                    at,
                    s_a: ca[i - 1] + t * (ca[i] - ca[i - 1]),
                    s_b: cb[j - 1] + u * (cb[j] - cb[j - 1]),
                };
                let d = dist2(at, near);
                if best.as_ref().is_none_or(|(bd, _)| d < *bd) {
                    best = Some((d, c));
                }
            }
        }
    }
    best.map(|(_, c)| c)
}

/// The parameters `(t, u)` in 0..=1 where the segments `p`–`q` and `r`–`s`
/// meet, if they do (parallel ones never).
fn segments(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> Option<(f64, f64)> {
    let d1 = [q[0] - p[0], q[1] - p[1]];
    let d2 = [s[0] - r[0], s[1] - r[1]];
    let den = d1[0] * d2[1] - d1[1] * d2[0];
    if den.abs() < 1e-12 {
        return None;
    }
    let w = [r[0] - p[0], r[1] - p[1]];
    let t = (w[0] * d2[1] - w[1] * d2[0]) / den;
    let u = (w[0] * d1[1] - w[1] * d1[0]) / den;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then_some((t, u))
}

/// `[x0, y0, x1, y1]` of points.
pub fn bbox(points: &[[f64; 2]]) -> [f64; 4] {
    points.iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

/// The angle (degrees, 0..=90) between two directions, either way along
/// each.
///
/// ```
/// use fibregrasp::pairs::geometry::line_angle_deg;
/// assert!((line_angle_deg([1.0, 0.0], [0.0, -1.0]) - 90.0).abs() < 1e-9);
/// assert!((line_angle_deg([1.0, 0.0], [-1.0, 0.1]) - 5.71).abs() < 0.01);
/// ```
pub fn line_angle_deg(u: [f64; 2], v: [f64; 2]) -> f64 {
    let cross = (u[0] * v[1] - u[1] * v[0]).abs();
    let dot = (u[0] * v[0] + u[1] * v[1]).abs();
    cross.atan2(dot).to_degrees()
}

/// The foreground's edge pixels sampled as [`Foreground::edge_samples`]
/// gives them (the same points in the same order), each with its object
/// (the unlisted as `unlisted`, one past the result's last): each row's
/// neighbours above and below walked along once, not searched for at
/// every run or pixel, and a run's inside skipped where both cover it.
///
/// ```
/// use fibregrasp::analysis::foreground::Foreground;
/// use fibregrasp::analysis::label::Run;
/// use fibregrasp::pairs::geometry::edge_points;
/// let runs = vec![Run { y: 1, x0: 3, x1: 8 }, Run { y: 2, x0: 3, x1: 5 }];
/// let f = Foreground { width: 20, height: 3, runs, owner: vec![Some(0), None] };
/// let want: Vec<(usize, [f64; 2])> = f
///     .edge_samples(2)
///     .into_iter()
///     .map(|(p, o)| (o.map_or(1, |o| o as usize), [p[0] as f64, p[1] as f64]))
///     .collect();
/// assert_eq!(edge_points(&f, 2, 1), want);
/// ```
pub fn edge_points(f: &Foreground, step: u32, unlisted: usize) -> Vec<(usize, [f64; 2])> {
    let step = step.max(1) as usize;
    let h = f.height as usize;
    // Where each row's runs start.
    let mut row_start = vec![0usize; h + 2];
    for r in &f.runs {
        row_start[(r.y as usize).min(h) + 1] += 1;
    }
    for y in 1..row_start.len() {
        row_start[y] += row_start[y - 1];
    }
    let row = |y: i64| -> &[crate::analysis::label::Run] {
        if y < 0 || y >= h as i64 {
            &[]
        } else {
            &f.runs[row_start[y as usize]..row_start[y as usize + 1]]
        }
    };
    let mut out = Vec::with_capacity(f.runs.len() * 4);
    // The first run of each neighbouring row not ending before the run's
    // first pixel: the runs of a row come in order, so these only move
    // on along a row.
    let (mut row_y, mut ia, mut ib) = (u32::MAX, 0usize, 0usize);
    for (r, &o) in f.runs.iter().zip(&f.owner) {
        let o = o.map_or(unlisted, |o| (o as usize).min(unlisted));
        let y = r.y as i64;
        out.push((o, [r.x0 as f64, r.y as f64]));
        let (above, below) = (row(y - 1), row(y + 1));
        if r.y != row_y {
            (row_y, ia, ib) = (r.y, 0, 0);
        }
        while ia < above.len() && above[ia].x1 < r.x0 + 1 {
            ia += 1;
        }
        while ib < below.len() && below[ib].x1 < r.x0 + 1 {
            ib += 1;
        }
        let (mut ja, mut jb) = (ia, ib);
        let mut x = r.x0 + 1;
        while x < r.x1 {
            while ja < above.len() && above[ja].x1 < x {
                ja += 1;
            }
            while jb < below.len() && below[jb].x1 < x {
                jb += 1;
            }
            let on =
                |rows: &[crate::analysis::label::Run], i: usize| i < rows.len() && rows[i].x0 <= x;
            if on(above, ja) && on(below, jb) {
                // Inside on both sides up to the nearer run's end: on to
                // the first step past it.
                let end = above[ja].x1.min(below[jb].x1);
                x += ((end - x) / step as u32 + 1) * step as u32;
                continue;
            }
            out.push((o, [x as f64, r.y as f64]));
            x += step as u32;
        }
        if r.x1 > r.x0 {
            out.push((o, [r.x1 as f64, r.y as f64]));
        }
    }
    out
}

/// Every object's skeleton pixels as points, each with its object's index
/// in `objects`: what the grid holds when no foreground is at hand.
pub fn skeleton_points(objects: &[FibreObject]) -> Vec<(usize, [f64; 2])> {
    objects
        .iter()
        .enumerate()
        .flat_map(|(i, o)| {
            o.skeleton_px
                .iter()
                .map(move |p| (i, [p[0] as f64, p[1] as f64]))
        })
        .collect()
}

/// One skeleton point of an object, as the grid keeps it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Owned {
    /// Index of the object in the result.
    pub object: usize,
    /// The point (px).
    pub at: [f64; 2],
}

/// The skeleton points of a frame's objects in square cells, for the
/// nearest point of another object within a short reach. The cells cover
/// the frame densely (points outside it go to its border cells).
///
/// Hand-written rather than a spatial index crate's tree: the queries are
/// all of one short reach, and the points lie in one flat list, cell by
/// cell and row by row, so that a query reads one slice of points per row
/// of cells it covers (5 slices for the plan's reach, where one list per
/// cell made it 25), and building it is one count, one sum and one pass
/// (`docs/notes/pairs.md`, "The plan's grid in one list").
#[derive(Debug, Clone, Default)]
pub struct Grid {
    /// Side of a cell (px).
    cell: f64,
    /// Cells across and down.
    size: [i64; 2],
    /// Where each cell's points begin in `points`, row by row, and one
    /// more, where the last cell's points end.
    start: Vec<u32>,
    /// Every point, cell after cell: a row of cells' points lie together.
    points: Vec<Owned>,
}

impl Grid {
    fn key(&self, p: [f64; 2]) -> (i64, i64) {
        // Truncated, not floored: the same cell once clamped (a point below
        // 0 goes to the first cell either way), without a call to `floor`.
        (
            ((p[0] / self.cell) as i64).clamp(0, self.size[0] - 1),
            ((p[1] / self.cell) as i64).clamp(0, self.size[1] - 1),
        )
    }

    /// A grid of cells `cell` px wide over a frame `width` × `height` px
    /// holding `points` (each with its object).
    ///
    /// ```
    /// use fibregrasp::pairs::geometry::Grid;
    /// let g = Grid::from_points(10.0, 200, 100, &[(0, [1.0, 1.0]), (1, [3.0, 4.0])]);
    /// assert_eq!(g.nearest([0.0, 0.0], 20.0, |o| o != 0).map(|(o, d)| (o.object, d)), Some((1, 5.0)));
    /// ```
    pub fn from_points(cell: f64, width: u32, height: u32, points: &[(usize, [f64; 2])]) -> Grid {
        let cell = cell.max(1.0);
        let size = [
            ((width as f64 / cell).ceil() as i64).max(1),
            ((height as f64 / cell).ceil() as i64).max(1),
        ];
        let mut g = Grid {
            cell,
            size,
            start: Vec::new(),
            points: Vec::new(),
        };
        let cells = (size[0] * size[1]) as usize;
        let keys: Vec<u32> = points
            .iter()
            .map(|(_, p)| {
                let (x, y) = g.key(*p);
                (y * size[0] + x) as u32
            })
            .collect();
        // Each cell's count, then where it begins; the points go in at
        // their cell's next free place, in their order.
        let mut start = vec![0u32; cells + 1];
        for &k in &keys {
            start[k as usize + 1] += 1;
        }
        for i in 1..start.len() {
            start[i] += start[i - 1];
        }
        let mut next = start.clone();
        let mut placed = vec![
            Owned {
                object: 0,
                at: [0.0, 0.0]
            };
            points.len()
        ];
        for (&k, &(object, at)) in keys.iter().zip(points) {
            let slot = &mut next[k as usize];
            placed[*slot as usize] = Owned { object, at };
            *slot += 1;
        }
        g.start = start;
        g.points = placed;
        g
    }

    /// The points of the cells `x0..=x1` of row `y` (all within the grid).
    fn row(&self, y: i64, x0: i64, x1: i64) -> &[Owned] {
        let base = y * self.size[0];
        let (a, b) = (
            self.start[(base + x0) as usize] as usize,
            self.start[(base + x1 + 1) as usize] as usize,
        );
        &self.points[a..b]
    }

    /// The points of the cells within `reach` of `p`'s cell (the square
    /// about it), one slice a row of cells. (Reading only the cells the
    /// disc spans in each row cost more, by callgrind, than the points it
    /// spared.)
    fn around(&self, p: [f64; 2], reach: f64) -> impl Iterator<Item = &[Owned]> {
        let r = (reach / self.cell).ceil() as i64;
        // An empty grid (the default, no cells) reads no rows.
        let (kx, ky) = if self.start.is_empty() {
            (0, 0)
        } else {
            self.key(p)
        };
        let (x0, x1) = ((kx - r).max(0), (kx + r).min(self.size[0] - 1));
        ((ky - r).max(0)..=(ky + r).min(self.size[1] - 1)).map(move |y| self.row(y, x0, x1))
    }

    /// The nearest point within `reach` of `p` among those `keep` accepts,
    /// and its distance.
    ///
    /// ```
    /// use fibregrasp::pairs::geometry::Grid;
    /// let g = Grid::from_points(10.0, 200, 100, &[(0, [0.0, 0.0]), (1, [3.0, 4.0])]);
    /// let (o, d) = g.nearest([0.0, 0.0], 20.0, |o| o != 0).unwrap();
    /// assert_eq!((o.object, d), (1, 5.0));
    /// assert!(g.nearest([100.0, 0.0], 20.0, |_| true).is_none());
    /// ```
    pub fn nearest(
        &self,
        p: [f64; 2],
        reach: f64,
        keep: impl Fn(usize) -> bool,
    ) -> Option<(Owned, f64)> {
        self.nearest_where(p, reach, |o| keep(o.object))
    }

    /// The nearest point within `reach` of `p` among those `keep` accepts
    /// (by their object and place), and its distance.
    pub fn nearest_where(
        &self,
        p: [f64; 2],
        reach: f64,
        keep: impl Fn(&Owned) -> bool,
    ) -> Option<(Owned, f64)> {
        let mut best: Option<(Owned, f64)> = None;
        let reach2 = reach * reach;
        for row in self.around(p, reach) {
            for o in row {
                let d = dist2(o.at, p);
                if d <= reach2 && best.is_none_or(|(_, b)| d < b) && keep(o) {
                    best = Some((*o, d));
                }
            }
        }
        best.map(|(o, d)| (o, d.sqrt()))
    }

    /// The point within `reach` of `p`, among those `keep` accepts, whose
    /// object's edge is nearest (its distance less the object's `half`
    /// width), and that edge distance.
    ///
    /// ```
    /// use fibregrasp::pairs::geometry::Grid;
    /// let g = Grid::from_points(10.0, 200, 100, &[(0, [4.0, 0.0]), (1, [6.0, 0.0])]);
    /// let half = |o: usize| if o == 1 { 3.0 } else { 0.0 };
    /// let (o, gap) = g.least_gap([0.0, 0.0], 20.0, |_| true, half).unwrap();
    /// assert_eq!((o.object, gap), (1, 3.0));
    /// ```
    pub fn least_gap(
        &self,
        p: [f64; 2],
        reach: f64,
        keep: impl Fn(usize) -> bool,
        half: impl Fn(usize) -> f64,
    ) -> Option<(Owned, f64)> {
        let mut best: Option<(Owned, f64)> = None;
        let reach2 = reach * reach;
        for row in self.around(p, reach) {
            for o in row {
                let d2 = dist2(o.at, p);
                if d2 > reach2 || !keep(o.object) {
                    continue;
                }
                let h = half(o.object);
                // No nearer edge than the best (the root spared).
                if best.is_some_and(|(_, b)| b + h <= 0.0 || d2 >= (b + h) * (b + h)) {
                    continue;
                }
                best = Some((*o, d2.sqrt() - h));
            }
        }
        best
    }
}

impl Grid {
    /// The points of the two objects whose edges are nearest to `p`
    /// (within `reach` of it, among those `keep` accepts, two different
    /// objects), nearest first, and their edge distances: as
    /// [`Grid::least_gap`] twice, the second time without the first's
    /// object, in one pass.
    ///
    /// ```
    /// use fibregrasp::pairs::geometry::Grid;
    /// let pts = [(0, [4.0, 0.0]), (0, [5.0, 0.0]), (1, [6.0, 0.0]), (2, [50.0, 0.0])];
    /// let g = Grid::from_points(10.0, 200, 100, &pts);
    /// let half = |o: usize| if o == 1 { 3.0 } else { 0.0 };
    /// let [first, second] = g.two_least_gaps([0.0, 0.0], 20.0, |_| true, half);
    /// assert_eq!(first.map(|(o, d)| (o.object, d)), Some((1, 3.0)));
    /// assert_eq!(second.map(|(o, d)| (o.object, d)), Some((0, 4.0)));
    /// ```
    pub fn two_least_gaps(
        &self,
        p: [f64; 2],
        reach: f64,
        keep: impl Fn(usize) -> bool,
        half: impl Fn(usize) -> f64,
    ) -> [Option<(Owned, f64)>; 2] {
        let mut best: [Option<(Owned, f64)>; 2] = [None, None];
        let reach2 = reach * reach;
        for row in self.around(p, reach) {
            for o in row {
                let d2 = dist2(o.at, p);
                if d2 > reach2 || !keep(o.object) {
                    continue;
                }
                let g = d2.sqrt() - half(o.object);
                match best {
                    [Some((b, d)), _] if b.object == o.object => {
                        if g < d {
                            best[0] = Some((*o, g));
                        }
                    }
                    [Some((_, d)), _] if g >= d => {
                        if best[1].is_none_or(|(_, d2)| g < d2) {
                            best[1] = Some((*o, g));
                        }
                    }
                    _ => {
                        // A new nearest: the old one is second (what
                        // was second is this object's, or farther).
                        best[1] = best[0];
                        best[0] = Some((*o, g));
                    }
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tangent_follows_the_line_and_a_moved_line_is_moved() {
        let l = Polyline::new(vec![[0.0, 0.0], [10.0, 10.0]]);
        let t = tangent(&l, 5.0, 2.0);
        assert!((t[0] - t[1]).abs() < 1e-9 && t[0] > 0.0);
        let m = moved(
            &l,
            &Rigid::about(std::f64::consts::FRAC_PI_2, [0.0, 0.0], [1.0, 0.0]),
        );
        let p = m.points()[1];
        assert!(
            (p[0] + 9.0).abs() < 1e-9 && (p[1] - 10.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!((arc_of_nearest(&l, [9.0, 11.0]) - l.length()).abs() < 1e-9);
    }

    /// Every point, asked one by one: the obvious rule the grid's cells
    /// must agree with.
    fn least_gap_by_every_point(
        points: &[(usize, [f64; 2])],
        p: [f64; 2],
        reach: f64,
        keep: impl Fn(usize) -> bool,
        half: impl Fn(usize) -> f64,
    ) -> Option<f64> {
        points
            .iter()
            .filter(|(o, q)| dist2(*q, p) <= reach * reach && keep(*o))
            .map(|(o, q)| dist2(*q, p).sqrt() - half(*o))
            .min_by(f64::total_cmp)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        /// The grid finds what asking every point finds, whatever the
        /// cells, the reach and where the points and the query lie (beyond
        /// the frame too, where the border cells hold them).
        #[test]
        fn the_grid_finds_what_asking_every_point_finds(
            pts in proptest::collection::vec((0usize..4, -20.0f64..140.0, -20.0f64..100.0), 0..200),
            query in (-30.0f64..150.0, -30.0f64..110.0),
            cell in 1.0f64..30.0,
            reach in 0.0f64..60.0,
        ) {
            let points: Vec<(usize, [f64; 2])> = pts.iter().map(|&(o, x, y)| (o, [x, y])).collect();
            let g = Grid::from_points(cell, 120, 80, &points);
            proptest::prop_assert!(Grid::default().nearest([query.0, query.1], reach, |_| true).is_none());
            let p = [query.0, query.1];
            let half = |o: usize| 0.5 * o as f64;
            let keep = |o: usize| o != 2;
            let want = least_gap_by_every_point(&points, p, reach, keep, half);
            let got = g.least_gap(p, reach, keep, half).map(|(_, d)| d);
            proptest::prop_assert_eq!(got, want);
            let near = g.nearest(p, reach, keep).map(|(_, d)| d);
            let near_want = least_gap_by_every_point(&points, p, reach, keep, |_| 0.0);
            proptest::prop_assert_eq!(near, near_want);
            let [first, second] = g.two_least_gaps(p, reach, keep, half);
            proptest::prop_assert_eq!(first.map(|(_, d)| d), want);
            if let Some((o, _)) = first {
                let other = least_gap_by_every_point(&points, p, reach, |x| keep(x) && x != o.object, half);
                proptest::prop_assert_eq!(second.map(|(_, d)| d), other);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        /// The edge points walked along the rows are the foreground's own
        /// edge samples, on foregrounds of long runs (where the walk skips
        /// the inside) and short ones, at any step.
        #[test]
        fn edge_points_are_the_foregrounds_edge_samples(
            rows in proptest::collection::vec(proptest::collection::vec((0u32..6, 0u32..14), 0..6), 1..9),
            step in 1u32..4,
        ) {
            use crate::analysis::foreground::Foreground;
            use crate::analysis::label::Run;
            let (mut runs, mut owner) = (Vec::new(), Vec::new());
            for (y, row) in rows.iter().enumerate() {
                let mut x = 0u32;
                for (i, &(gap, len)) in row.iter().enumerate() {
                    let x0 = x + gap + u32::from(i > 0);
                    runs.push(Run { y: y as u32, x0, x1: x0 + len });
                    owner.push((len % 3 != 0).then_some(len % 2));
                    x = x0 + len + 1;
                }
            }
            let f = Foreground { width: 120, height: rows.len() as u32, runs, owner };
            let want: Vec<(usize, [f64; 2])> = f
                .edge_samples(step)
                .into_iter()
                .map(|(p, o)| (o.map_or(2, |o| o as usize), [p[0] as f64, p[1] as f64]))
                .collect();
            proptest::prop_assert_eq!(edge_points(&f, step, 2), want);
        }
    }
}
