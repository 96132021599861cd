//! Beyond the paper: a blob of two fibres that only nearly touch, divided
//! along the grey-level valley between them.
//!
//! Two fibres lying side by side a pixel or two apart merge into one blob at
//! the threshold: the blur fills the gap to above T. The grey level still
//! dips between them, and the paper's tests downstream do not always catch
//! the pair (two thin fibres side by side are as wide as one thick fibre, and
//! a pair that ends together has no width step), so one object could be
//! graspable although it is two fibres. Divided along the valley, each fibre
//! is its own blob, and the clearance stage finds it `too_close` to the
//! other.
//!
//! A pixel of the blob is on a valley floor when, across it in one of four
//! directions (along a row, a column or a diagonal), the brightest pixel
//! within three pixels on each side — the ridges — is at least T, and the
//! pixel lies at least `depth` of the way down from the lower ridge to the
//! background. Grey levels are read smoothed over three pixels along the
//! valley ([1 2 1]), which halves the read noise and leaves a valley running
//! that way as deep as it is. The floor's pixels form lines; a line at least
//! `min_len` long (dim twists across a fibre, whose floor is no longer than
//! the fibre is wide, and noise, whose floors are specks, are shorter) is a
//! cut, made 4-connected where it steps diagonally so that it parts
//! 8-connected pixels. The blob is divided when the cuts leave at least two
//! parts each `min_len` long; the cut's pixels and any small pieces go to the
//! part they are reached from first, and the pixels where two parts meet to
//! neither (the lower of each touching pair), so the parts are blobs of
//! their own.
//!
//! Fibres that cross or lie over each other are not divided, whatever their
//! valleys: where they overlap they are brighter than either alone, so no
//! floor runs through the overlap and the blob stays in one piece, to be
//! found `overlapping` by the branch points or the width test.
//!
//! The test reads a handful of pixels per blob pixel and direction, only for
//! blobs long enough to be objects; the parts are made only for blobs with a
//! long floor.

use image::GrayImage;

use super::geometry::PIXEL_EXTENT;
use super::label::{label_runs, Connectivity, Labelling, Run};
use super::ring::Region;

/// What makes a valley, and when it divides a blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValleyRule {
    /// The threshold T: both ridges beside a valley floor are at least this
    /// bright, so the valley lies between two things above T.
    pub level: f64,
    /// The background's grey level, from which a ridge's height is counted.
    pub background: f64,
    /// How far down from the lower ridge towards the background the floor
    /// lies at least, as a fraction of that ridge's height above the
    /// background (so the test does not depend on the fibres' brightness);
    /// 0 turns the division off.
    pub depth: f64,
    /// The shortest floor line that divides (px), and the shortest part.
    pub min_len: f64,
}

/// A blob divided along valleys.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// The parts, each as runs in raster order; pixels of the blob where
    /// two parts met are in none.
    pub parts: Vec<Vec<Run>>,
    /// The evidence: the ends of each floor line that parts two of them.
    pub valleys: Vec<[[f64; 2]; 2]>,
    /// The longest of those lines (px).
    pub length: f64,
}

/// Where a blob of the new labelling came from a division.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitOrigin {
    /// The ends of each floor line that divided the blob it was part of.
    pub valleys: Vec<[[f64; 2]; 2]>,
    /// The longest of those lines (px).
    pub length: f64,
}

/// The steps across a valley, with the nearest and farthest step at which
/// a ridge is looked for: 2–3 px along rows and columns, 1.4–2.8 px along
/// diagonals. Not nearer: the top of a single fibre is curved enough over
/// two pixels that it shows no valley, but not over one.
const DIRECTIONS: [(i64, i64, i64, i64); 4] =
    [(1, 0, 2, 3), (0, 1, 2, 3), (1, 1, 1, 2), (1, -1, 1, 2)];

/// How many pixels along the valley the grey level is averaged over: a
/// fifth of the read noise's variance, and the valley of two straight
/// fibres stays as deep.
const ALONG: i64 = 5;

/// The grey image read with zeros outside.
struct Grey<'a> {
    /// The pixels, row by row.
    raw: &'a [u8],
    /// Width (px).
    w: i64,
    /// Height (px).
    h: i64,
}

impl Grey<'_> {
    /// The grey level at (x, y); 0 outside.
    #[inline]
    fn at(&self, x: i64, y: i64) -> i32 {
        if x < 0 || y < 0 || x >= self.w || y >= self.h {
            0
        } else {
            self.raw[(y * self.w + x) as usize] as i32
        }
    }

    /// The sum of [`ALONG`] grey levels centred on (x, y) along (ux, uy).
    #[inline]
    fn along(&self, x: i64, y: i64, ux: i64, uy: i64) -> i32 {
        let r = ALONG / 2;
        (-r..=r).map(|j| self.at(x + j * ux, y + j * uy)).sum()
    }
}

/// Whether pixel (x, y) lies on a valley floor across one of the four
/// directions ([`DIRECTIONS`]): the index of the direction across which it
/// is deepest (relative to the lower ridge's height) and the lower ridge's
/// grey level.
fn on_floor(g: &Grey, x: i64, y: i64, rule: &ValleyRule) -> Option<(usize, f64, bool)> {
    let (t, bg) = (rule.level, rule.background);
    let v = g.at(x, y);
    let mut best: Option<(usize, f64, f64)> = None;
    for (d, &(dx, dy, near, far)) in DIRECTIONS.iter().enumerate() {
        // First on the raw pixels: a ridge above T on both sides, brighter
        // than the pixel. Most pixels fail here after a few reads (at an
        // edge of the blob one side is background).
        let side = |s: i64| {
            (near..=far)
                .map(|k| g.at(x + s * k * dx, y + s * k * dy))
                .max()
        };
        let ridge = |m: Option<i32>| m.is_some_and(|m| m as f64 >= t && m > v);
        let a = side(-1);
        if !ridge(a) || !ridge(side(1)) {
            continue;
        }
        // Then averaged along the valley (perpendicular to the step).
        let (ux, uy) = (-dy, dx);
        let smooth = |s: i64| {
            (near..=far)
                .map(|k| g.along(x + s * k * dx, y + s * k * dy, ux, uy))
                .max()
        };
        let n = ALONG as f64;
        let m = smooth(-1).min(smooth(1)).unwrap_or(0) as f64 / n;
        let v = g.along(x, y, ux, uy) as f64 / n;
        let depth = (m - v) / (m - bg).max(1.0);
        if m >= t && depth >= WEAK * rule.depth && best.is_none_or(|b| depth > b.1) {
            best = Some((d, depth, m));
        }
    }
    best.map(|(d, depth, m)| (d, m, depth >= rule.depth))
}

/// A floor pixel only half as deep as `depth` is part of a line, but a line
/// divides only where at least half its length is as deep as `depth`: noise
/// leaves a shallow valley's floor with gaps, and one gap is a path between
/// the two fibres.
const WEAK: f64 = 0.5;

/// Whether floor directions `a` and `b` ([`DIRECTIONS`]) are at most 45°
/// apart: floor pixels across perpendicular directions belong to crossing
/// lines, not to one valley.
fn agree(a: usize, b: usize) -> bool {
    // 0 and 1 are the axes, 2 and 3 the diagonals.
    !matches!((a.min(b), a.max(b)), (0, 1) | (2, 3))
}

/// Whether image pixel (x, y) is blob `b`'s.
fn in_blob(lab: &Labelling, b: usize, x: i64, y: i64) -> bool {
    if x < 0 || y < 0 || x >= lab.width as i64 || y >= lab.height as i64 {
        return false;
    }
    let (x, y) = (x as u32, y as u32);
    lab.row(y)
        .any(|(r, q)| q as usize == b && r.x0 <= x && x <= r.x1)
}

/// The floor's gaps of up to three pixels along the valley filled: between
/// two floor pixels two to four pixels apart along the valley of the first
/// (one pixel aside at most), the pixels of the blob on the way are floor
/// too. Noise leaves such gaps in a shallow valley, and one gap is a path
/// between the two fibres.
fn fill_gaps(lab: &Labelling, b: usize, floor: &mut Vec<([u32; 2], usize, f64)>) {
    let key = |p: [u32; 2]| ((p[1] as u64) << 32) | p[0] as u64;
    let floor_dir = |f: &[([u32; 2], usize, f64)], x: i64, y: i64| {
        if x < 0 || y < 0 {
            return None;
        }
        f.binary_search_by_key(&key([x as u32, y as u32]), |e| key(e.0))
            .ok()
            .map(|i| f[i].1)
    };
    let is_floor = |f: &[([u32; 2], usize, f64)], x: i64, y: i64| floor_dir(f, x, y).is_some();
    let mut add: Vec<([u32; 2], usize, f64)> = Vec::new();
    for &(p, d, m) in floor.iter() {
        let (dx, dy, _, _) = DIRECTIONS[d];
        let (ux, uy) = (-dy, dx);
        let (x, y) = (p[0] as i64, p[1] as i64);
        for sign in [-1i64, 1] {
            'reach: for j in 2..=4i64 {
                for l in -1..=1i64 {
                    let (qx, qy) = (x + sign * j * ux + l * dx, y + sign * j * uy + l * dy);
                    if floor_dir(floor, qx, qy) != Some(d) {
                        continue;
                    }
                    if j == 2 && is_floor(floor, x + sign * ux, y + sign * uy) {
                        break 'reach;
                    }
                    for i in 1..j {
                        let s = ((i * l) as f64 / j as f64).round() as i64;
                        let (fx, fy) = (x + sign * i * ux + s * dx, y + sign * i * uy + s * dy);
                        if !is_floor(floor, fx, fy) && in_blob(lab, b, fx, fy) {
                            add.push(([fx as u32, fy as u32], d, m));
                        }
                    }
                    break 'reach;
                }
            }
        }
    }
    floor.extend(add);
    floor.sort_unstable_by_key(|e| key(e.0));
    floor.dedup_by_key(|e| key(e.0));
}

/// A floor line lengthened at both ends by up to [`EXTEND`] pixels along
/// its valley, through pixels of the blob no brighter than its ridges: where
/// one fibre of a pair ends, its rounded tip leaves the ridge before the
/// pair's blob parts, and the line would stop short of that. Where two
/// fibres cross they overlap, brighter than either, and the line stops.
fn extend_line(
    g: &Grey,
    lab: &Labelling,
    b: usize,
    line: &mut Vec<[u32; 2]>,
    ends: [[f64; 2]; 2],
    which: [bool; 2],
    at: &[(usize, f64)],
) {
    for (k, end) in ends.iter().enumerate() {
        if !which[k] {
            continue;
        }
        let other = ends[1 - k];
        let e = [end[0] as u32, end[1] as u32];
        let Some(i) = line.iter().position(|&p| p == e) else {
            continue;
        };
        let (d, m) = at[i];
        let (dx, dy, _, _) = DIRECTIONS[d];
        let (mut ux, mut uy) = (-dy, dx);
        if (end[0] - other[0]) * ux as f64 + (end[1] - other[1]) * (uy as f64) < 0.0 {
            (ux, uy) = (-ux, -uy);
        }
        for j in 1..=EXTEND {
            let (x, y) = (e[0] as i64 + j * ux, e[1] as i64 + j * uy);
            if !in_blob(lab, b, x, y) || g.at(x, y) as f64 > m {
                break;
            }
            line.push([x as u32, y as u32]);
        }
    }
}

/// How far a floor line is lengthened at its ends (px).
const EXTEND: i64 = 6;

/// Connected groups (8-connected, where their directions [`agree`]) of
/// floor pixels given in raster order with their directions: the group of
/// each pixel.
fn groups(px: &[[u32; 2]], dir: &[usize]) -> Vec<usize> {
    let key = |p: [u32; 2]| ((p[1] as u64) << 32) | p[0] as u64;
    let find_px = |x: i64, y: i64| -> Option<usize> {
        if x < 0 || y < 0 {
            return None;
        }
        px.binary_search_by_key(&key([x as u32, y as u32]), |&p| key(p))
            .ok()
    };
    let mut parent: Vec<usize> = (0..px.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (i, p) in px.iter().enumerate() {
        let (x, y) = (p[0] as i64, p[1] as i64);
        for (nx, ny) in [(x - 1, y), (x - 1, y - 1), (x, y - 1), (x + 1, y - 1)] {
            if let Some(j) = find_px(nx, ny).filter(|&j| agree(dir[i], dir[j])) {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    (0..px.len()).map(|i| root(&mut parent, i)).collect()
}

/// The two pixels at the ends of a floor line: its extremes along the longer
/// side of its bounding box.
fn line_ends(px: &[[u32; 2]]) -> [[f64; 2]; 2] {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    for p in px {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let axis = usize::from(y1 - y0 > x1 - x0);
    let lo = px.iter().min_by_key(|p| p[axis]).expect("non-empty");
    let hi = px.iter().max_by_key(|p| p[axis]).expect("non-empty");
    [[lo[0] as f64, lo[1] as f64], [hi[0] as f64, hi[1] as f64]]
}

/// Blob `b` of `lab` divided along its valleys, or `None` if no floor line
/// of `rule.min_len` leaves two parts that long.
pub fn split_blob(grey: &GrayImage, lab: &Labelling, b: usize, rule: &ValleyRule) -> Option<Split> {
    if rule.depth <= 0.0 {
        return None;
    }
    let g = Grey {
        raw: grey.as_raw(),
        w: grey.width() as i64,
        h: grey.height() as i64,
    };
    // The floor's pixels, in raster order, with their direction and ridge.
    let mut strong: Vec<[u32; 2]> = Vec::new();
    let mut floor: Vec<([u32; 2], usize, f64)> = lab
        .blob_pixels(b)
        .filter_map(|p| {
            let (d, m, deep) = on_floor(&g, p[0] as i64, p[1] as i64, rule)?;
            if deep {
                strong.push(p);
            }
            Some((p, d, m))
        })
        .collect();
    // The pixels below T that the hysteresis added: where they alone join
    // two fibres side by side (a ladder of dim rungs across the gap), they
    // are the cut.
    let level = rule.level as i32;
    let below: Vec<[u32; 2]> = lab
        .blob_pixels(b)
        .filter(|p| g.at(p[0] as i64, p[1] as i64) < level)
        .collect();
    if (strong.len() as f64) < rule.min_len / 2.0 {
        // Without a long floor, the pixels below T can divide the blob only
        // if it falls into two long pieces at T: a cheap test on its runs
        // first.
        if below.is_empty() || long_pieces_at(grey, lab, b, rule) < 2 {
            return None;
        }
        let ends = line_ends(&below);
        return divide(&g, lab, b, &[(below, ends)], rule);
    }
    fill_gaps(lab, b, &mut floor);
    let px: Vec<[u32; 2]> = floor.iter().map(|e| e.0).collect();
    let dir: Vec<usize> = floor.iter().map(|e| e.1).collect();
    let group = groups(&px, &dir);
    let mut members: std::collections::BTreeMap<usize, (Vec<[u32; 2]>, Vec<(usize, f64)>)> =
        Default::default();
    for (e, &r) in floor.iter().zip(&group) {
        let m = members.entry(r).or_default();
        m.0.push(e.0);
        m.1.push((e.1, e.2));
    }
    // Each group as a line: its pixels, ends, directions and deep pixels.
    let is_deep = |p: &[u32; 2]| {
        strong
            .binary_search_by_key(&(p[1], p[0]), |q| (q[1], q[0]))
            .is_ok()
    };
    let segs: Vec<Segment> = members
        .into_values()
        .filter_map(|(px, at)| {
            let ends = line_ends(&px);
            let len = crate::geom::dist(ends[0], ends[1]) + PIXEL_EXTENT;
            let deep = px.iter().filter(|p| is_deep(p)).count();
            (len >= SEGMENT_MIN && deep as f64 >= len / 2.0).then_some(Segment {
                px,
                at,
                ends,
                len,
            })
        })
        .collect();
    let mut lines = link_segments(&g, lab, b, segs);
    // A division needs a floor line as long as the parts must lie side by
    // side, or two long pieces at T for the pixels below T to part.
    let long_line = lines
        .iter()
        .any(|(_, e)| crate::geom::dist(e[0], e[1]) + PIXEL_EXTENT >= rule.min_len);
    if !long_line && (below.is_empty() || long_pieces_at(grey, lab, b, rule) < 2) {
        return None;
    }
    if !below.is_empty() {
        let ends = line_ends(&below);
        lines.push((below, ends));
    }
    if lines.is_empty() {
        return None;
    }
    divide(&g, lab, b, &lines, rule)
}

/// A floor line before linking: a group of floor pixels.
struct Segment {
    /// Its pixels.
    px: Vec<[u32; 2]>,
    /// Per pixel, the direction across which it is a floor and the ridge.
    at: Vec<(usize, f64)>,
    /// Its two end pixels.
    ends: [[f64; 2]; 2],
    /// End to end (px).
    len: f64,
}

/// The shortest floor segment that may be part of a line (px): shorter
/// ones are noise, or a dim twist across one fibre.
const SEGMENT_MIN: f64 = 4.0;

/// How far apart two segments' ends may be to be linked into one line
/// (px): along a valley whose depth wavers with the gap between the pair
/// (0.5–3 px apart, and shallowest where they are closest), noise breaks the
/// floor into pieces 5–20 px long with up to 10 px between them.
const LINK_MAX: f64 = 12.0;

/// A link shorter than this (px) is judged by the directions of the two
/// segments it joins alone.
const LINK_SHORT: f64 = 4.5;

/// The most a link may turn from either segment's direction (degrees).
const LINK_TURN_DEG: f64 = 30.0;

/// The unit direction from `a` to `b`.
fn unit(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let d = crate::geom::dist(a, b).max(1e-9);
    [(b[0] - a[0]) / d, (b[1] - a[1]) / d]
}

/// The blob's pixels on the straight way from `a` to `b`, 4-connected (so
/// that as a cut it parts 8-connected pixels), each with direction `at`.
fn link_pixels(lab: &Labelling, b: usize, a: [f64; 2], e: [f64; 2]) -> Vec<[u32; 2]> {
    let (mut x, mut y) = (a[0] as i64, a[1] as i64);
    let (x1, y1) = (e[0] as i64, e[1] as i64);
    let mut out = Vec::new();
    while (x, y) != (x1, y1) {
        let (dx, dy) = (x1 - x, y1 - y);
        // Step along the axis that stays nearest the straight line.
        let (sx, sy) = (dx.signum(), dy.signum());
        let cross = |px: i64, py: i64| {
            ((px - a[0] as i64) * (y1 - a[1] as i64) - (py - a[1] as i64) * (x1 - a[0] as i64))
                .abs()
        };
        if sx != 0 && (sy == 0 || cross(x + sx, y) <= cross(x, y + sy)) {
            x += sx;
        } else {
            y += sy;
        }
        if (x, y) != (x1, y1) && in_blob(lab, b, x, y) {
            out.push([x as u32, y as u32]);
        }
    }
    out
}

/// Segments joined end to end into lines, where an end lies within
/// [`LINK_MAX`] of another's and the way between turns by at most
/// [`LINK_TURN_DEG`] from both; the lines at least `rule.min_len` long
/// (end to end, links included), lengthened at their free ends.
fn link_segments(
    g: &Grey,
    lab: &Labelling,
    b: usize,
    segs: Vec<Segment>,
) -> Vec<(Vec<[u32; 2]>, [[f64; 2]; 2])> {
    let n = segs.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let cos_max = LINK_TURN_DEG.to_radians().cos();
    // Each end used by at most one link: (segment, end) taken.
    let mut taken = vec![[false; 2]; n];
    let mut links: Vec<(usize, usize, Vec<[u32; 2]>)> = Vec::new();
    let mut cand: Vec<(f64, usize, usize, usize, usize)> = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for ei in 0..2 {
                for ej in 0..2 {
                    let (p, q) = (segs[i].ends[ei], segs[j].ends[ej]);
                    let d = crate::geom::dist(p, q);
                    if d > LINK_MAX {
                        continue;
                    }
                    // Outward directions of both ends, and the way between.
                    let oi = unit(segs[i].ends[1 - ei], p);
                    let oj = unit(segs[j].ends[1 - ej], q);
                    // Over a short way its direction is too coarse to
                    // judge: the segments' directions must agree instead.
                    let ok = if d < LINK_SHORT {
                        oi[0] * -oj[0] + oi[1] * -oj[1] >= cos_max
                    } else {
                        let w = unit(p, q);
                        oi[0] * w[0] + oi[1] * w[1] >= cos_max
                            && -(oj[0] * w[0] + oj[1] * w[1]) >= cos_max
                    };
                    if ok {
                        cand.push((d, i, ei, j, ej));
                    }
                }
            }
        }
    }
    cand.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, i, ei, j, ej) in cand {
        if taken[i][ei] || taken[j][ej] {
            continue;
        }
        let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
        if ri == rj {
            continue;
        }
        taken[i][ei] = true;
        taken[j][ej] = true;
        parent[ri.max(rj)] = ri.min(rj);
        links.push((
            i,
            j,
            link_pixels(lab, b, segs[i].ends[ei], segs[j].ends[ej]),
        ));
    }
    let mut chains: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let r = root(&mut parent, i);
        chains.entry(r).or_default().push(i);
    }
    let mut lines = Vec::new();
    for members in chains.into_values() {
        // The chain's span: its farthest two free ends.
        let free: Vec<(usize, usize)> = members
            .iter()
            .flat_map(|&i| (0..2).map(move |e| (i, e)))
            .filter(|&(i, e)| !taken[i][e])
            .collect();
        let mut best: Option<(f64, (usize, usize), (usize, usize))> = None;
        for (k, &a) in free.iter().enumerate() {
            for &c in &free[k + 1..] {
                let d = crate::geom::dist(segs[a.0].ends[a.1], segs[c.0].ends[c.1]);
                if best.is_none_or(|x| d > x.0) {
                    best = Some((d, a, c));
                }
            }
        }
        let Some((span, a, c)) = best else { continue };
        let span = span + PIXEL_EXTENT;
        let floor_len: f64 = members.iter().map(|&i| segs[i].len).sum();
        if floor_len < LINE_FLOOR_SHARE * span {
            continue;
        }
        let mut px: Vec<[u32; 2]> = Vec::new();
        for &i in &members {
            let mut s = segs[i].px.clone();
            // Lengthened at its free ends.
            let which = [!taken[i][0], !taken[i][1]];
            extend_line(g, lab, b, &mut s, segs[i].ends, which, &segs[i].at);
            px.extend(s);
        }
        for (i, _, l) in &links {
            if members.contains(i) {
                px.extend_from_slice(l);
            }
        }
        px.sort_unstable_by_key(|p| (p[1], p[0]));
        px.dedup();
        lines.push((px, [segs[a.0].ends[a.1], segs[c.0].ends[c.1]]));
    }
    lines
}

/// The least share of a line's span that its segments cover (the rest is
/// links across stretches where noise hid the floor).
const LINE_FLOOR_SHARE: f64 = 0.6;

/// How many pieces at least `rule.min_len` long (their bounding box's
/// diagonal) blob `b` falls into at T.
fn long_pieces_at(grey: &GrayImage, lab: &Labelling, b: usize, rule: &ValleyRule) -> usize {
    let level = rule.level.clamp(0.0, 255.0) as u8;
    let pieces = super::hysteresis::labelled_at(lab, grey, b, level);
    pieces
        .blobs
        .iter()
        .filter(|p| {
            let [x0, y0, x1, y1] = p.bbox;
            ((x1 - x0) as f64).hypot((y1 - y0) as f64) + PIXEL_EXTENT >= rule.min_len
        })
        .count()
}

/// The blob's window: its bounding box, one label per pixel.
struct Window {
    /// Image x of the first column.
    x0: u32,
    /// Image y of the first row.
    y0: u32,
    /// Width (px).
    w: usize,
    /// Height (px).
    h: usize,
    /// Per pixel: [`OUT`], [`CUT`], [`FREE`] or a part's label.
    label: Vec<u32>,
}

/// Not the blob's.
const OUT: u32 = u32::MAX;
/// On a cut.
const CUT: u32 = u32::MAX - 1;
/// The blob's, not yet labelled.
const FREE: u32 = u32::MAX - 2;

impl Window {
    /// The window index of image pixel (x, y), if inside.
    fn index(&self, x: i64, y: i64) -> Option<usize> {
        let (lx, ly) = (x - self.x0 as i64, y - self.y0 as i64);
        (lx >= 0 && ly >= 0 && (lx as usize) < self.w && (ly as usize) < self.h)
            .then(|| ly as usize * self.w + lx as usize)
    }

    /// The 8 neighbours' window indices of index `i` (`None` outside).
    fn neighbours(&self, i: usize) -> [Option<usize>; 8] {
        let (x, y) = ((i % self.w) as i64, (i / self.w) as i64);
        let (w, h) = (self.w as i64, self.h as i64);
        let mut out = [None; 8];
        let mut k = 0;
        for dy in -1..=1i64 {
            for dx in -1..=1i64 {
                if (dx, dy) == (0, 0) {
                    continue;
                }
                let (nx, ny) = (x + dx, y + dy);
                if nx >= 0 && ny >= 0 && nx < w && ny < h {
                    out[k] = Some((ny * w + nx) as usize);
                }
                k += 1;
            }
        }
        out
    }
}

/// How near (px, along rows and columns) a pixel of one part must be to the
/// other for the two to touch there: a gap of up to 3 px with the cut in it.
const CONTACT_REACH: i64 = 3;

/// `mask` (a `w × h` buffer) grown by `r` pixels along rows and columns
/// (a square of side 2r + 1), in two passes of running counts: linear in
/// the buffer, whatever `r`.
fn grow_square(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let mut rows = vec![false; w * h];
    for y in 0..h {
        let line = &mask[y * w..(y + 1) * w];
        let mut count = line[..r.min(w)].iter().filter(|&&m| m).count();
        for x in 0..w {
            if x + r < w && line[x + r] {
                count += 1;
            }
            if x > r && line[x - r - 1] {
                count -= 1;
            }
            rows[y * w + x] = count > 0;
        }
    }
    let mut out = vec![false; w * h];
    for x in 0..w {
        let mut count = (0..r.min(h)).filter(|&y| rows[y * w + x]).count();
        for y in 0..h {
            if y + r < h && rows[(y + r) * w + x] {
                count += 1;
            }
            if y > r && rows[(y - r - 1) * w + x] {
                count -= 1;
            }
            out[y * w + x] = count > 0;
        }
    }
    out
}

/// How far the pixels `px` of one piece that lie in `near` (another piece
/// grown by [`CONTACT_REACH`]) run along it in one stretch: the largest
/// bounding-box diagonal of a connected group of them (px), 0 if none. One
/// stretch, not all of them: in a cluster of crossing fibres two pieces may
/// touch at spots far apart, which is no pair lying side by side.
fn contact_extent(win: &Window, px: &[usize], near: &[bool]) -> f64 {
    let mut todo: Vec<bool> = vec![false; win.w * win.h];
    let mut any = false;
    for &i in px {
        if near[i] {
            todo[i] = true;
            any = true;
        }
    }
    if !any {
        return 0.0;
    }
    let mut best: f64 = 0.0;
    let mut stack = Vec::new();
    for &start in px {
        if !todo[start] {
            continue;
        }
        todo[start] = false;
        stack.push(start);
        let mut bb = [usize::MAX, usize::MAX, 0, 0];
        while let Some(i) = stack.pop() {
            let (x, y) = (i % win.w, i / win.w);
            bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
            for n in win.neighbours(i).into_iter().flatten() {
                if todo[n] {
                    todo[n] = false;
                    stack.push(n);
                }
            }
        }
        best = best.max(((bb[2] - bb[0]) as f64).hypot((bb[3] - bb[1]) as f64) + PIXEL_EXTENT);
    }
    best
}

/// Divides blob `b` along the floor `lines`: the parts, if two or more are
/// at least `rule.min_len` long.
fn divide(
    g: &Grey,
    lab: &Labelling,
    b: usize,
    lines: &[(Vec<[u32; 2]>, [[f64; 2]; 2])],
    rule: &ValleyRule,
) -> Option<Split> {
    let [x0, y0, x1, y1] = lab.blobs[b].bbox;
    let (w, h) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
    let mut win = Window {
        x0,
        y0,
        w,
        h,
        label: vec![OUT; w * h],
    };
    for r in lab.blob_runs(b) {
        let row = (r.y - y0) as usize * w;
        for x in r.x0..=r.x1 {
            win.label[row + (x - x0) as usize] = FREE;
        }
    }
    let grey_at = |i: usize| g.at((i % w) as i64 + x0 as i64, (i / w) as i64 + y0 as i64);
    for (px, _) in lines {
        for p in px {
            let i = win.index(p[0] as i64, p[1] as i64).expect("in the blob");
            win.label[i] = CUT;
        }
        // Where the line steps diagonally, cut the darker of the two pixels
        // beside the step too, so that no 8-connected path crosses it.
        for p in px {
            let (x, y) = (p[0] as i64, p[1] as i64);
            for (dx, dy) in [(1i64, 1i64), (-1, 1)] {
                let is_cut = |x: i64, y: i64| win.index(x, y).is_some_and(|i| win.label[i] == CUT);
                if !is_cut(x + dx, y + dy) || is_cut(x + dx, y) || is_cut(x, y + dy) {
                    continue;
                }
                let corners = [win.index(x + dx, y), win.index(x, y + dy)];
                let darker = corners
                    .into_iter()
                    .flatten()
                    .filter(|&i| win.label[i] == FREE)
                    .min_by_key(|&i| grey_at(i));
                if let Some(i) = darker {
                    win.label[i] = CUT;
                }
            }
        }
    }
    // The pieces left between the cuts.
    let mut pieces: Vec<([i64; 4], Vec<usize>)> = Vec::new();
    for start in 0..w * h {
        if win.label[start] != FREE {
            continue;
        }
        let id = pieces.len() as u32;
        let mut stack = vec![start];
        win.label[start] = id;
        let mut px = Vec::new();
        let mut bb = [i64::MAX, i64::MAX, i64::MIN, i64::MIN];
        while let Some(i) = stack.pop() {
            px.push(i);
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
            for n in win.neighbours(i).into_iter().flatten() {
                if win.label[n] == FREE {
                    win.label[n] = id;
                    stack.push(n);
                }
            }
        }
        pieces.push((bb, px));
    }
    let long: Vec<usize> = (0..pieces.len())
        .filter(|&k| {
            let bb = pieces[k].0;
            ((bb[2] - bb[0]) as f64).hypot((bb[3] - bb[1]) as f64) + PIXEL_EXTENT >= rule.min_len
        })
        .collect();
    if long.len() < 2 {
        return None;
    }
    // Two long parts must lie side by side along at least `min_len`: the
    // pixels of one within [`CONTACT_REACH`] of the other span that far. A
    // floor across one fibre (a dim twist) parts it end to end, where the
    // two touch only across its width.
    // Which long pieces lie side by side, and which only touch end to end.
    let nl = long.len();
    let mut contact = vec![0.0f64; nl * nl];
    for kc in 1..nl {
        let mut mask = vec![false; w * h];
        for &i in &pieces[long[kc]].1 {
            mask[i] = true;
        }
        let near = grow_square(&mask, w, h, CONTACT_REACH as usize);
        for ka in 0..kc {
            let e = contact_extent(&win, &pieces[long[ka]].1, &near);
            contact[ka * nl + kc] = e;
            contact[kc * nl + ka] = e;
        }
    }
    let length = contact.iter().copied().fold(0.0, f64::max);
    if length < rule.min_len {
        return None;
    }
    // Pieces that touch only end to end are one fibre cut at T (a faint one
    // falls into pieces there): joined again into one part, unless that
    // would put two pieces lying side by side into one.
    let mut group: Vec<usize> = (0..nl).collect();
    let mut pairs: Vec<(usize, usize)> = (0..nl)
        .flat_map(|a| (a + 1..nl).map(move |c| (a, c)))
        .filter(|&(a, c)| {
            let e = contact[a * nl + c];
            e > 0.0 && e < rule.min_len
        })
        .collect();
    pairs.sort_by(|x, y| contact[y.0 * nl + y.1].total_cmp(&contact[x.0 * nl + x.1]));
    for (a, c) in pairs {
        let (ga, gc) = (group[a], group[c]);
        if ga == gc {
            continue;
        }
        let clash = (0..nl).any(|i| {
            (0..nl).any(|j| group[i] == ga && group[j] == gc && contact[i * nl + j] >= rule.min_len)
        });
        if !clash {
            for g in group.iter_mut() {
                if *g == gc {
                    *g = ga;
                }
            }
        }
    }
    // Groups numbered 0.. in order of their first piece.
    let mut ids: Vec<usize> = Vec::new();
    let group: Vec<u32> = group
        .iter()
        .map(|g| match ids.iter().position(|x| x == g) {
            Some(i) => i as u32,
            None => {
                ids.push(*g);
                (ids.len() - 1) as u32
            }
        })
        .collect();
    let n_parts = ids.len();
    if n_parts < 2 {
        return None;
    }
    // The evidence: the lines beside two long parts.
    let part_of = |l: u32| long.iter().position(|&k| k as u32 == l).map(|k| group[k]);
    let mut valleys = Vec::new();
    for (px, ends) in lines {
        let mut beside: Vec<u32> = Vec::new();
        for p in px {
            let i = win.index(p[0] as i64, p[1] as i64).expect("in the blob");
            for n in win.neighbours(i).into_iter().flatten() {
                if let Some(k) = part_of(win.label[n]) {
                    if !beside.contains(&k) {
                        beside.push(k);
                    }
                }
            }
        }
        if beside.len() >= 2 {
            valleys.push(*ends);
        }
    }
    if valleys.is_empty() {
        return None;
    }
    // The cuts and the small pieces go to the long part that reaches them
    // over the brightest way (a flood that takes the brightest pixel on its
    // front first, ties in the order reached): a faint fibre's own pieces,
    // cut at T where it dips, join each other along the fibre before the
    // bright neighbour reaches them across the deeper valley.
    let mut part = vec![OUT; w * h];
    let mut front = std::collections::BinaryHeap::new();
    let mut order: u64 = 0;
    for (k, &p) in long.iter().enumerate() {
        for &i in &pieces[p].1 {
            part[i] = group[k];
        }
    }
    for i in 0..w * h {
        if part[i] == OUT {
            continue;
        }
        for n in win.neighbours(i).into_iter().flatten() {
            if part[n] == OUT && win.label[n] != OUT {
                front.push((grey_at(n), std::cmp::Reverse(order), n, part[i]));
                order += 1;
            }
        }
    }
    while let Some((_, _, i, k)) = front.pop() {
        if part[i] != OUT {
            continue;
        }
        part[i] = k;
        for n in win.neighbours(i).into_iter().flatten() {
            if part[n] == OUT && win.label[n] != OUT {
                front.push((grey_at(n), std::cmp::Reverse(order), n, k));
                order += 1;
            }
        }
    }
    // Where two parts touch, the darker pixel of each touching pair goes.
    let mut drop = vec![false; w * h];
    for i in 0..w * h {
        if part[i] == OUT {
            continue;
        }
        for n in win.neighbours(i).into_iter().flatten().filter(|&n| n > i) {
            if part[n] != OUT && part[n] != part[i] {
                let lower = if grey_at(n) <= grey_at(i) { n } else { i };
                drop[lower] = true;
            }
        }
    }
    let mut parts: Vec<Vec<Run>> = vec![Vec::new(); n_parts];
    for y in 0..h {
        let mut x = 0;
        while x < w {
            let i = y * w + x;
            if part[i] == OUT || drop[i] {
                x += 1;
                continue;
            }
            let k = part[i];
            let start = x;
            while x < w && part[y * w + x] == k && !drop[y * w + x] {
                x += 1;
            }
            parts[k as usize].push(Run {
                y: y as u32 + y0,
                x0: start as u32 + x0,
                x1: (x - 1) as u32 + x0,
            });
        }
    }
    Some(Split {
        parts,
        valleys,
        length,
    })
}

/// The labelling with every blob in `region` whose bounding box's diagonal
/// is at least `min_diagonal` (px) divided along its valleys, the region
/// (the ring's blob renumbered) and, per blob of the new labelling, where it
/// came from a division. With nothing divided, the labelling is returned as
/// it was.
pub fn split_blobs(
    grey: &GrayImage,
    lab: Labelling,
    region: Region,
    rule: &ValleyRule,
    min_diagonal: f64,
) -> (Labelling, Region, Vec<Option<SplitOrigin>>) {
    let mut splits: Vec<(usize, Split)> = Vec::new();
    if rule.depth > 0.0 {
        for b in 0..lab.blobs.len() {
            let [x0, y0, x1, y1] = lab.blobs[b].bbox;
            let diag = ((x1 - x0) as f64).hypot((y1 - y0) as f64) + PIXEL_EXTENT;
            if diag < min_diagonal || !region.contains_blob(&lab, b) {
                continue;
            }
            if let Some(s) = split_blob(grey, &lab, b, rule) {
                splits.push((b, s));
            }
        }
    }
    if splits.is_empty() {
        let n = lab.blobs.len();
        return (lab, region, vec![None; n]);
    }
    // The runs of the blobs left whole, and the parts' runs.
    let mut whole = vec![true; lab.blobs.len()];
    let mut origin_at: Vec<([u32; 2], usize)> = Vec::new();
    let mut origins = Vec::new();
    let mut runs: Vec<Run> = Vec::with_capacity(lab.runs.len() + 16);
    for (k, (b, s)) in splits.iter().enumerate() {
        whole[*b] = false;
        origins.push(SplitOrigin {
            valleys: s.valleys.clone(),
            length: s.length,
        });
        for part in &s.parts {
            if let Some(r) = part.first() {
                origin_at.push(([r.x0, r.y], k));
            }
            runs.extend_from_slice(part);
        }
    }
    for (r, &blob) in lab.runs.iter().zip(&lab.run_blob) {
        if whole[blob as usize] {
            runs.push(*r);
        }
    }
    runs.sort_unstable_by_key(|r| (r.y, r.x0));
    let mut row_start = Vec::with_capacity(lab.height as usize + 1);
    let mut k = 0;
    for y in 0..lab.height {
        while k < runs.len() && runs[k].y < y {
            k += 1;
        }
        row_start.push(k as u32);
    }
    row_start.push(runs.len() as u32);
    let ring_first = match &region {
        Region::Ring { blob, .. } => Some(lab.blobs[*blob].first),
        Region::Frame { .. } => None,
    };
    let new = label_runs(lab.width, lab.height, runs, row_start, Connectivity::Eight);
    let mut region = region;
    if let (Region::Ring { blob, .. }, Some(first)) = (&mut region, ring_first) {
        *blob = new
            .blobs
            .iter()
            .position(|nb| nb.first == first)
            .expect("the ring's blob is left whole");
    }
    let from: Vec<Option<SplitOrigin>> = new
        .blobs
        .iter()
        .map(|nb| {
            origin_at
                .iter()
                .find(|(first, _)| *first == nb.first)
                .map(|&(_, k)| origins[k].clone())
        })
        .collect();
    (new, region, from)
}

#[cfg(test)]
#[path = "valley_tests.rs"]
mod tests;
