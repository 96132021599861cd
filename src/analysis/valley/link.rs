//! Floor segments linked end to end along one valley, across the stretches
//! where noise hid the floor.

use super::floor::{extend_line, in_blob};
use super::grey::Grey;
use super::rule::Line;
use crate::analysis::geometry::PIXEL_EXTENT;
use crate::analysis::label::Labelling;

/// A floor line before linking: a group of floor pixels.
pub(super) struct Segment {
    /// Its pixels.
    pub(super) px: Vec<[u32; 2]>,
    /// Per pixel, the direction across which it is a floor and the ridge.
    pub(super) at: Vec<(usize, f64)>,
    /// Its two end pixels.
    pub(super) ends: [[f64; 2]; 2],
    /// End to end (px).
    pub(super) len: f64,
}

/// The shortest floor segment that may be part of a line (px): shorter
/// ones are noise, or a dim twist across one fibre.
pub(super) const SEGMENT_MIN: f64 = 4.0;

/// How far apart two segments' ends may be to be linked into one line
/// (px): along a valley whose depth wavers with the gap between the pair
/// (0.5–3 px apart, and shallowest where they are closest), noise breaks the
/// floor into pieces 5–20 px long with up to 10 px between them.
pub(super) const LINK_MAX: f64 = 12.0;

/// A link shorter than this (px) is judged by the directions of the two
/// segments it joins alone.
pub(super) const LINK_SHORT: f64 = 4.5;

/// The most a link may turn from either segment's direction (degrees).
pub(super) const LINK_TURN_DEG: f64 = 30.0;

/// The unit direction from `a` to `b`.
pub(super) fn unit(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let d = crate::geom::dist(a, b).max(1e-9);
    [(b[0] - a[0]) / d, (b[1] - a[1]) / d]
}

/// The blob's pixels on the straight way from `a` to `b`, 4-connected (so
/// that as a cut it parts 8-connected pixels), each with direction `at`.
pub(super) fn link_pixels(lab: &Labelling, b: usize, a: [f64; 2], e: [f64; 2]) -> Vec<[u32; 2]> {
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
pub(super) fn link_segments(g: &Grey, lab: &Labelling, b: usize, segs: Vec<Segment>) -> Vec<Line> {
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
        // The farthest two free ends: (distance, end, end), an end as
        // (segment, which end).
        type End = (usize, usize);
        let mut best: Option<(f64, End, End)> = None;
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
pub(super) const LINE_FLOOR_SHARE: f64 = 0.6;
