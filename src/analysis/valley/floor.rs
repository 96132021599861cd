//! The valley floor: the pixels of a blob that lie lower than a ridge on
//! either side, grouped into lines.

use super::grey::Grey;
use super::rule::ValleyRule;
use crate::analysis::label::Labelling;

/// The steps across a valley, with the nearest and farthest step at which
/// a ridge is looked for: 2–3 px along rows and columns, 1.4–2.8 px along
/// diagonals. Not nearer: the top of a single fibre is curved enough over
/// two pixels that it shows no valley, but not over one.
pub(super) const DIRECTIONS: [(i64, i64, i64, i64); 4] =
    [(1, 0, 2, 3), (0, 1, 2, 3), (1, 1, 1, 2), (1, -1, 1, 2)];

/// How many pixels along the valley the grey level is averaged over: a
/// fifth of the read noise's variance, and the valley of two straight
/// fibres stays as deep.
pub(super) const ALONG: i64 = 5;

/// How far from a pixel [`on_floor`] reads along either axis: 3 px across
/// the valley and [`ALONG`]` / 2` along it, 4 at most together (on a
/// diagonal), and one more to spare.
const REACH: i64 = 5;

/// Whether pixel (x, y) lies on a valley floor across one of the four
/// directions ([`DIRECTIONS`]): the index of the direction across which it
/// is deepest (relative to the lower ridge's height) and the lower ridge's
/// grey level.
///
/// Every pixel of every blob is tested, so this is the division's hot
/// loop: a pixel at least [`REACH`] from the image's border (nearly all of
/// them) is read by its offset in the raw pixels, without the border test
/// of [`Grey::at`] on each read (with the smoothing side by side below, the
/// division on a clean frame went from 43 to 20 M instructions; see
/// docs/evaluation.md, "The valley division").
pub(super) fn on_floor(g: &Grey, x: i64, y: i64, rule: &FloorRule) -> Option<(usize, f64, bool)> {
    if x >= REACH && y >= REACH && x < g.w - REACH && y < g.h - REACH {
        let (raw, w, i) = (g.raw, g.w, y * g.w + x);
        floor_with(|ox, oy| raw[(i + oy * w + ox) as usize] as i32, rule)
    } else {
        floor_with(|ox, oy| g.at(x + ox, y + oy), rule)
    }
}

/// The [`ValleyRule`] as [`on_floor`] reads it.
pub(super) struct FloorRule {
    /// The rule.
    pub(super) rule: ValleyRule,
    /// The least grey level at or above T: found once, not per pixel.
    pub(super) level_up: i32,
}

impl FloorRule {
    pub(super) fn new(rule: &ValleyRule) -> Self {
        FloorRule {
            rule: *rule,
            level_up: rule.level.ceil() as i32,
        }
    }
}

/// [`on_floor`] with the grey level at offset (ox, oy) from the pixel read
/// by `px`.
#[inline(always)]
fn floor_with(px: impl Fn(i64, i64) -> i32, fr: &FloorRule) -> Option<(usize, f64, bool)> {
    let rule = &fr.rule;
    let v = px(0, 0);
    // A ridge is at least T and brighter than the pixel: for grey levels,
    // at least `q`.
    let q = fr.level_up.max(v + 1);
    let mut best: Option<(usize, f64, f64)> = None;
    across::<0>(&px, q, rule, &mut best);
    across::<1>(&px, q, rule, &mut best);
    across::<2>(&px, q, rule, &mut best);
    across::<3>(&px, q, rule, &mut best);
    best.map(|(d, depth, m)| (d, m, depth >= rule.depth))
}

/// The valley test across direction `D` of [`DIRECTIONS`] (a constant, so
/// that every offset is one): `best` (direction, depth, lower ridge) set to
/// this direction's if the pixel lies on a floor across it, deeper than
/// `best`'s. `q` is the least grey level of a ridge on the raw pixels.
#[inline(always)]
fn across<const D: usize>(
    px: &impl Fn(i64, i64) -> i32,
    q: i32,
    rule: &ValleyRule,
    best: &mut Option<(usize, f64, f64)>,
) {
    let (dx, dy, near, far) = DIRECTIONS[D];
    let (t, bg) = (rule.level, rule.background);
    // First on the raw pixels: a ridge on both sides. Most pixels fail here
    // after a few reads (at an edge of the blob one side is background).
    let ridge = |s: i64| (near..far + 1).any(|k| px(s * k * dx, s * k * dy) >= q);
    if !ridge(-1) || !ridge(1) {
        return;
    }
    // Then averaged along the valley (perpendicular to the step), one side
    // at a time: the lower ridge is at least T.
    let (ux, uy) = (-dy, dx);
    let r = ALONG / 2;
    let along =
        |ox: i64, oy: i64| -> i32 { (-r..r + 1).map(|j| px(ox + j * ux, oy + j * uy)).sum() };
    let n = ALONG as f64;
    let smooth = |s: i64| {
        (near..far + 1)
            .map(|k| along(s * k * dx, s * k * dy))
            .fold(i32::MIN, i32::max)
    };
    let a = smooth(-1);
    if (a as f64 / n) < t {
        return;
    }
    let c = smooth(1);
    if (c as f64 / n) < t {
        return;
    }
    let m = a.min(c) as f64 / n;
    let v = along(0, 0) as f64 / n;
    let depth = (m - v) / (m - bg).max(1.0);
    if depth >= WEAK * rule.depth && best.is_none_or(|b| depth > b.1) {
        *best = Some((D, depth, m));
    }
}

/// A floor pixel only half as deep as `depth` is part of a line, but a line
/// divides only where at least half its length is as deep as `depth`: noise
/// leaves a shallow valley's floor with gaps, and one gap is a path between
/// the two fibres.
pub(super) const WEAK: f64 = 0.5;

/// Whether floor directions `a` and `b` ([`DIRECTIONS`]) are at most 45°
/// apart: floor pixels across perpendicular directions belong to crossing
/// lines, not to one valley.
pub(super) fn agree(a: usize, b: usize) -> bool {
    // 0 and 1 are the axes, 2 and 3 the diagonals.
    !matches!((a.min(b), a.max(b)), (0, 1) | (2, 3))
}

/// Whether image pixel (x, y) is blob `b`'s.
pub(super) fn in_blob(lab: &Labelling, b: usize, x: i64, y: i64) -> bool {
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
pub(super) fn fill_gaps(lab: &Labelling, b: usize, floor: &mut Vec<([u32; 2], usize, f64)>) {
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
pub(super) fn extend_line(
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
pub(super) const EXTEND: i64 = 6;

/// Connected groups (8-connected, where their directions [`agree`]) of
/// floor pixels given in raster order with their directions: the group of
/// each pixel.
pub(super) fn groups(px: &[[u32; 2]], dir: &[usize]) -> Vec<usize> {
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
pub(super) fn line_ends(px: &[[u32; 2]]) -> [[f64; 2]; 2] {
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
