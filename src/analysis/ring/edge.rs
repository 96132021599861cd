//! The ring's inner border to a fraction of a pixel, measured on the grey
//! image: beyond the paper, which fits the binary region's border.
//!
//! The rotary table turns the scene about the ring's centre, so the centre
//! must be exact. The circle fitted to the binary border (`ring.rs`) is pulled
//! inwards wherever fibres touch the ring: they are part of its blob, so
//! their outlines are border too, and with many of them the fit follows them.
//! Here the border is looked for along rays, evenly spread in angle, from
//! that first circle's centre, within a window on either side of it. On each
//! ray, walking inwards from the ring, the edge is where the grey level falls
//! halfway from the ring's level (measured on that ray, just beyond the edge)
//! to the background's, interpolated between samples: the middle of the
//! blurred step, whatever the ring's brightness there. A few hundred rays
//! read a few tens of samples each, not the whole image.
//!
//! A fibre touching the border on a ray carries the bright level inwards, so
//! there the edge appears too far in (or, for a long fibre, not within the
//! window at all). Such rays are outliers of the circle the others lie on:
//! the circles through three rays 120° apart vote, the best one's points
//! within [`CONSENSUS_TOL`] are fitted by geometric least squares, and that
//! fit is trimmed to its own spread until it holds still. A ring's border
//! that wobbles by a few tenths of a pixel in a few harmonics averages out
//! over rays spread evenly in angle.

use std::f64::consts::TAU;

use image::GrayImage;
use rayon::prelude::*;

use super::Circle;
use crate::analysis::params::PixelParams;
use crate::geom::dist;

/// Residual bound of the consensus (px): the border's wobble and the noise
/// of a ray's edge stay within it, where a fibre touches the border mostly not.
pub const CONSENSUS_TOL: f64 = 1.5;

/// Fewest border points a circle is fitted to.
pub const MIN_POINTS: usize = 12;

/// Step of the walk inwards to the threshold (px): finer than a fibre is wide.
const COARSE_STEP: f64 = 1.0;

/// Step of the walk to the half-way level (px), between whose samples the
/// crossing is interpolated.
const FINE_STEP: f64 = 0.25;

/// Fine samples: from 2 px beyond the threshold's crossing to 3 px within.
const FINE_SAMPLES: usize = 21;

/// Where beyond the threshold's crossing the ring's level is read (px): past
/// the blur of the edge. A line through these samples gives the level at the
/// edge itself, where a ring brighter (or darker) along its rim has it.
const RING_LEVEL_AT: [f64; 4] = [3.5, 4.5, 5.5, 6.5];
/// Their mean, and the sum of their squared distances from it.
const RING_LEVEL_MID: f64 = 5.0;
const RING_LEVEL_SPREAD: f64 = 5.0;

/// How the inner border is looked for in the grey image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeSearch {
    /// Rays, evenly spread in angle; 0 keeps the binary border's circle.
    pub rays: u32,
    /// How far (px) on either side of the first circle the edge is looked
    /// for: as far as fibres may have pulled that circle.
    pub reach: f64,
    /// The background's grey level, the low end of the edge.
    pub background: f64,
    /// The threshold T: the ring is at least this bright.
    pub threshold: f64,
}

impl EdgeSearch {
    /// The search the parameters ask for, between the image's levels.
    pub fn new(pp: &PixelParams, background: f64, threshold: f64) -> EdgeSearch {
        EdgeSearch {
            rays: pp.ring_edge_rays,
            reach: pp.ring_edge_search,
            background,
            threshold,
        }
    }
}

/// The ring's inner border measured on `grey`, starting from each of the
/// `firsts` circles in turn (the binary border's first) until one is held by
/// three quarters of the rays; the circle held by the most rays wins. `None`
/// when no start finds one: too few rays find the edge (the ring mostly
/// outside the image, or narrower than the search) or no circle holds a
/// third of them; then the binary border's circle stands.
pub fn refine(grey: &GrayImage, firsts: &[Circle], search: EdgeSearch) -> Option<Circle> {
    refine_on(grey, firsts, search, None)
}

/// [`refine`], with the rays read on `pool`'s threads if given: the same
/// circle.
pub(crate) fn refine_on(
    grey: &GrayImage,
    firsts: &[Circle],
    search: EdgeSearch,
    pool: Option<&rayon::ThreadPool>,
) -> Option<Circle> {
    if search.rays == 0 {
        return None;
    }
    let mut best: Option<(usize, Circle)> = None;
    for &first in firsts {
        if best.is_some_and(|(held, _)| 4 * held >= 3 * search.rays as usize) {
            break;
        }
        if let Some((held, c)) = refine_from(grey, first, &search, pool) {
            if best.is_none_or(|(h, _)| held > h) {
                best = Some((held, c));
            }
        }
    }
    best.map(|(_, c)| c)
}

/// [`refine`] from one start: the circle and how many rays hold it.
fn refine_from(
    grey: &GrayImage,
    first: Circle,
    search: &EdgeSearch,
    pool: Option<&rayon::ThreadPool>,
) -> Option<(usize, Circle)> {
    let mut circle = first;
    let mut held = 0;
    // A second look when the first moved the circle by a good part of the
    // window: its rays then saw the edge near the window's ends.
    for _ in 0..2 {
        let pts = match pool {
            Some(pool) => pool.install(|| border_points_par(grey, circle, search)),
            None => border_points(grey, circle, search),
        };
        let (next, n) = consensus(&pts)?;
        let moved = dist(next.center, circle.center) + (next.radius - circle.radius).abs();
        (circle, held) = (next, n);
        if moved <= search.reach / 4.0 {
            break;
        }
    }
    Some((held, circle))
}

/// The inner border's points along `search.rays` rays from `c`'s centre, in
/// order of angle; rays that find no edge are left out.
pub fn border_points(grey: &GrayImage, c: Circle, search: &EdgeSearch) -> Vec<[f64; 2]> {
    let Some(image) = Grey::new(grey) else {
        return Vec::new();
    };
    (0..search.rays as usize)
        .filter_map(|i| border_point(&image, c, search, i))
        .collect()
}

/// [`border_points`], the rays read in parallel (on the current rayon
/// pool): the same points in the same order.
fn border_points_par(grey: &GrayImage, c: Circle, search: &EdgeSearch) -> Vec<[f64; 2]> {
    let Some(image) = Grey::new(grey) else {
        return Vec::new();
    };
    (0..search.rays as usize)
        .into_par_iter()
        .with_min_len(32)
        .filter_map(|i| border_point(&image, c, search, i))
        .collect()
}

/// The inner border's point on ray `i` of `search.rays` from `c`'s centre,
/// if the ray finds the edge.
fn border_point(image: &Grey, c: Circle, search: &EdgeSearch, i: usize) -> Option<[f64; 2]> {
    let n = search.rays as usize;
    let lo = (c.radius - search.reach).max(0.0);
    let hi = c.radius + search.reach;
    let a = TAU * i as f64 / n as f64;
    let u = [a.cos(), a.sin()];
    let r = edge_on_ray(image, c.center, u, lo, hi, search)?;
    Some([c.center[0] + r * u[0], c.center[1] + r * u[1]])
}

/// The distance from `c` along the unit direction `u`, within `lo..hi`,
/// where the grey level falls (inwards) halfway from the ring's level at the
/// edge to the background's; `None` when the ray meets no ring, leaves the
/// image, or finds no such fall within the window.
fn edge_on_ray(
    grey: &Grey,
    c: [f64; 2],
    u: [f64; 2],
    lo: f64,
    hi: f64,
    search: &EdgeSearch,
) -> Option<f64> {
    let at = |r: f64| grey.sample(c[0] + r * u[0], c[1] + r * u[1]);
    let t = search.threshold;
    // Inwards from the window's outer end: into the ring (a narrow one may
    // end within the window), then out of it where the level drops below T.
    let mut r = hi;
    let mut in_ring = false;
    let coarse = loop {
        if r < lo {
            return None;
        }
        let v = at(r)?;
        if v >= t {
            in_ring = true;
        } else if in_ring {
            break r + COARSE_STEP / 2.0;
        }
        r -= COARSE_STEP;
    };
    // The ring's level: a line through the samples beyond the edge.
    let mut mean = 0.0;
    let mut slope = 0.0;
    for d in RING_LEVEL_AT {
        let v = at(coarse + d)?;
        mean += v / RING_LEVEL_AT.len() as f64;
        slope += (d - RING_LEVEL_MID) * v / RING_LEVEL_SPREAD;
    }
    if mean < t {
        return None;
    }
    let level = |r: f64| (mean + slope * (r - coarse - RING_LEVEL_MID)).clamp(t, 255.0);
    // The fine samples, from within the ring inwards past the edge.
    let start = coarse + 2.0;
    let mut fine = [0.0; FINE_SAMPLES];
    for (k, v) in fine.iter_mut().enumerate() {
        *v = at(start - k as f64 * FINE_STEP)?;
    }
    // Where they first fall below `half`, linear between samples.
    let crossing = |half: f64| {
        if fine[0] < half {
            return None;
        }
        let k = fine.iter().position(|&v| v < half)?;
        let f = (fine[k - 1] - half) / (fine[k - 1] - fine[k]);
        Some(start - (k as f64 - 1.0 + f) * FINE_STEP)
    };
    // Halfway to the ring's level at the threshold's crossing, then at the
    // edge so found.
    let bg = search.background;
    let e = crossing((level(coarse) + bg) / 2.0)?;
    crossing((level(e) + bg) / 2.0)
}

/// The grey image as the rays read it: its bytes and the last pixel centre's
/// coordinates, looked up once for the tens of thousands of reads of a search.
struct Grey<'a> {
    /// Row-major grey levels.
    raw: &'a [u8],
    /// Width and height in pixels.
    w: usize,
    h: usize,
    /// The last column's and row's coordinates: reads beyond them are outside.
    x_max: f64,
    y_max: f64,
}

impl<'a> Grey<'a> {
    /// `None` for an image less than two pixels wide or high, which holds no
    /// place to interpolate between.
    fn new(grey: &'a GrayImage) -> Option<Grey<'a>> {
        let (w, h) = grey.dimensions();
        (w >= 2 && h >= 2).then(|| Grey {
            raw: grey.as_raw(),
            w: w as usize,
            h: h as usize,
            x_max: (w - 1) as f64,
            y_max: (h - 1) as f64,
        })
    }

    /// The grey level at `(x, y)`, bilinear between the four nearest pixel
    /// centres; `None` outside the image. The arithmetic of the plain read
    /// (`sample`, kept for the tests), term by term; the floor is a truncation (`x` and `y` are not negative),
    /// which on the baseline x86_64 target is one instruction where
    /// `f64::floor` is a call into libm.
    #[inline]
    fn sample(&self, x: f64, y: f64) -> Option<f64> {
        if !(x >= 0.0 && y >= 0.0) || x > self.x_max || y > self.y_max {
            return None;
        }
        let (x0, y0) = (x as usize, y as usize);
        let (x1, y1) = ((x0 + 1).min(self.w - 1), (y0 + 1).min(self.h - 1));
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let (top_row, bottom_row) = (&self.raw[y0 * self.w..], &self.raw[y1 * self.w..]);
        let (p00, p10) = (top_row[x0] as f64, top_row[x1] as f64);
        let (p01, p11) = (bottom_row[x0] as f64, bottom_row[x1] as f64);
        let top = p00 + fx * (p10 - p00);
        let bottom = p01 + fx * (p11 - p01);
        Some(top + fy * (bottom - top))
    }
}

/// The grey level at `(x, y)`, bilinear between the four nearest pixel
/// centres; `None` outside the image. The plain read [`Grey::sample`] must
/// equal (a test compares them).
#[cfg(test)]
fn sample(grey: &GrayImage, x: f64, y: f64) -> Option<f64> {
    let (w, h) = grey.dimensions();
    if w < 2 || h < 2 || !(x >= 0.0 && y >= 0.0) {
        return None;
    }
    if x > (w - 1) as f64 || y > (h - 1) as f64 {
        return None;
    }
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let raw = grey.as_raw();
    let p = |x: u32, y: u32| raw[y as usize * w as usize + x as usize] as f64;
    let top = p(x0, y0) + fx * (p(x1, y0) - p(x0, y0));
    let bottom = p(x0, y1) + fx * (p(x1, y1) - p(x0, y1));
    Some(top + fy * (bottom - top))
}

/// The circle through three points; `None` when they are (nearly) collinear.
fn circle_through(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Option<Circle> {
    let (bx, by) = (b[0] - a[0], b[1] - a[1]);
    let (cx, cy) = (c[0] - a[0], c[1] - a[1]);
    let d = 2.0 * (bx * cy - by * cx);
    let scale = (bx * bx + by * by) * (cx * cx + cy * cy);
    if d * d <= 1e-12 * scale || !d.is_finite() {
        return None;
    }
    let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
    let ux = (cy * b2 - by * c2) / d;
    let uy = (bx * c2 - cx * b2) / d;
    Some(Circle {
        center: [a[0] + ux, a[1] + uy],
        radius: ux.hypot(uy),
    })
}

/// Signed distances of the points from the circle (positive outside).
fn residuals(pts: &[[f64; 2]], c: &Circle) -> Vec<f64> {
    pts.iter().map(|&p| dist(p, c.center) - c.radius).collect()
}

/// The circle minimising the sum of squared distances of the points from it
/// (geometric least squares, Gauss–Newton from `start`); `None` for fewer
/// than three points or when the iteration finds no circle.
///
/// ```
/// use fibregrasp::analysis::ring::{edge::fit_circle_geometric, Circle};
/// let pts: Vec<[f64; 2]> = (0..9)
///     .map(|i| { let t = i as f64 * 0.7; [5.0 + 3.0 * t.cos(), 2.0 + 3.0 * t.sin()] })
///     .collect();
/// let start = Circle { center: [4.0, 3.0], radius: 2.0 };
/// let c = fit_circle_geometric(&pts, start).unwrap();
/// assert!((c.center[0] - 5.0).abs() < 1e-9 && (c.center[1] - 2.0).abs() < 1e-9);
/// assert!((c.radius - 3.0).abs() < 1e-9);
/// ```
pub fn fit_circle_geometric(pts: &[[f64; 2]], start: Circle) -> Option<Circle> {
    if pts.len() < 3 {
        return None;
    }
    let [mut cx, mut cy] = start.center;
    let mut r = start.radius;
    for _ in 0..50 {
        // Normal equations JᵀJ·δ = −Jᵀe, J's rows (−ux, −uy, −1).
        let mut a = [[0.0f64; 3]; 3];
        let mut g = [0.0f64; 3];
        for p in pts {
            let (dx, dy) = (p[0] - cx, p[1] - cy);
            let d = dx.hypot(dy);
            if d <= 0.0 {
                continue;
            }
            let j = [-dx / d, -dy / d, -1.0];
            let e = d - r;
            for k in 0..3 {
                g[k] -= j[k] * e;
                for l in 0..3 {
                    a[k][l] += j[k] * j[l];
                }
            }
        }
        let step = solve3(a, g)?;
        cx += step[0];
        cy += step[1];
        r += step[2];
        if !(cx.is_finite() && cy.is_finite() && r.is_finite()) {
            return None;
        }
        if step[0].abs().max(step[1].abs()).max(step[2].abs()) < 1e-10 * (1.0 + r.abs()) {
            break;
        }
    }
    (r > 0.0).then_some(Circle {
        center: [cx, cy],
        radius: r,
    })
}

/// Solves `a·x = b` for a 3×3 system (Cramer's rule); `None` when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let norm = a.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
    if !d.is_finite() || d.abs() <= 1e-12 * norm.powi(3) {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = a;
        for row in 0..3 {
            m[row][k] = b[row];
        }
        *xk = det(m) / d;
    }
    Some(x)
}

/// The circle most of the points lie on, those that lie off it left out:
/// circles through three points a third of the list apart (120° apart for
/// points in order of angle all round) vote by how many points lie within
/// [`CONSENSUS_TOL`]; the winner is refitted geometrically to those, then to
/// the points within three robust standard deviations of the refit
/// (between 1 px and `CONSENSUS_TOL` + 0.5 px), until the set holds still.
/// `None` for fewer than [`MIN_POINTS`] points, or when the circle holds
/// fewer than a third of them.
pub fn fit_circle_consensus(pts: &[[f64; 2]]) -> Option<Circle> {
    consensus(pts).map(|(c, _)| c)
}

/// [`fit_circle_consensus`]'s circle and how many points it holds.
fn consensus(pts: &[[f64; 2]]) -> Option<(Circle, usize)> {
    let n = pts.len();
    if n < MIN_POINTS {
        return None;
    }
    let third = n / 3;
    let step = (third / 64).max(1);
    let mut best: Option<(usize, f64, Circle)> = None;
    for i in (0..third).step_by(step) {
        let Some(c) = circle_through(pts[i], pts[i + third], pts[i + 2 * third]) else {
            continue;
        };
        let (mut k, mut sq) = (0usize, 0.0);
        for e in pts.iter().map(|&p| dist(p, c.center) - c.radius) {
            if e.abs() <= CONSENSUS_TOL {
                k += 1;
                sq += e * e;
            }
        }
        if best.is_none_or(|(bk, bsq, _)| k > bk || (k == bk && sq < bsq)) {
            best = Some((k, sq, c));
        }
    }
    let (_, _, mut c) = best?;
    let mut kept: Vec<bool> = residuals(pts, &c)
        .iter()
        .map(|e| e.abs() <= CONSENSUS_TOL)
        .collect();
    for _ in 0..8 {
        let inliers: Vec<[f64; 2]> = pts
            .iter()
            .zip(&kept)
            .filter(|(_, &k)| k)
            .map(|(p, _)| *p)
            .collect();
        if inliers.len() < MIN_POINTS.max(n / 3) {
            return None;
        }
        c = fit_circle_geometric(&inliers, c)?;
        let res = residuals(pts, &c);
        let mut spread: Vec<f64> = res
            .iter()
            .zip(&kept)
            .filter(|(_, &k)| k)
            .map(|(e, _)| e.abs())
            .collect();
        spread.sort_by(f64::total_cmp);
        let mad = spread[spread.len() / 2];
        let tol = (3.0 * 1.4826 * mad).clamp(1.0, CONSENSUS_TOL + 0.5);
        let next: Vec<bool> = res.iter().map(|e| e.abs() <= tol).collect();
        if next == kept {
            break;
        }
        kept = next;
    }
    let held = kept.iter().filter(|&&k| k).count();
    (held >= MIN_POINTS.max(n / 3)).then_some((c, held))
}

#[cfg(test)]
mod tests;
