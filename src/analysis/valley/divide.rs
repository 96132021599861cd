//! A blob divided along its cuts into parts that lie side by side.

use super::flood::{flood_brightest, NO_PART, NO_PIXEL};
use super::grey::Grey;
use super::reach::Reach;
use super::ridge;
use super::rule::{Line, Split, ValleyRule};
use crate::analysis::geometry::PIXEL_EXTENT;
use crate::analysis::label::{label_runs, Connectivity, Labelling, Run};
use crate::geom::fit_line;

/// No pixel: a neighbour outside the blob.
const NONE: u32 = NO_PIXEL;

/// The blob's pixels numbered 0.. in raster order, with what the division
/// reads of each: every pass below runs over these numbers, in arrays as
/// long as the blob, not over its bounding box. A cluster of crossing
/// fibres has a box many times its pixels (24,613 px in 767 × 636 on the
/// benchmark's frame): with buffers the size of the box its division took
/// about 2.4 ms, with arrays of its pixels about 1.1 ms.
struct Pixels {
    /// Image y of the box's first row.
    y0: u32,
    /// The window column and row of each pixel: coordinates in the box, as
    /// the division's geometry is counted.
    xy: Vec<[u32; 2]>,
    /// The grey level of each pixel, which the flood and the cut compare.
    grey: Vec<u8>,
    /// The numbers of each pixel's 8 neighbours ([`NONE`] outside the
    /// blob), row by row from the top left: the order the passes visit
    /// them in, which decides ties. Empty until the division has two long
    /// pieces to flood from ([`Pixels::neighbour_table`]): most blobs are
    /// not cut into two.
    nb: Vec<[u32; 8]>,
    /// The blob's runs with the number of each one's first pixel.
    runs: Vec<(Run, u32)>,
    /// Per window row, the range of `runs` in it.
    rows: Vec<std::ops::Range<usize>>,
}

impl Pixels {
    /// Blob `b` of `lab` numbered, its grey levels read from `g`; no
    /// neighbour table yet.
    fn of(g: &Grey, lab: &Labelling, b: usize) -> Pixels {
        let [x0, y0, _, y1] = lab.blobs[b].bbox;
        let n = lab.blobs[b].area as usize;
        let mut runs = Vec::with_capacity(lab.blobs[b].runs.len());
        let mut rows = vec![0..0; (y1 - y0 + 1) as usize];
        let mut xy = Vec::with_capacity(n);
        let mut grey = Vec::with_capacity(n);
        for r in lab.blob_runs(b) {
            let row = &mut rows[(r.y - y0) as usize];
            if row.start == row.end {
                *row = runs.len()..runs.len();
            }
            row.end += 1;
            runs.push((r, xy.len() as u32));
            let line = (r.y as i64 * g.w) as usize;
            for x in r.x0..=r.x1 {
                xy.push([x - x0, r.y - y0]);
                grey.push(g.raw[line + x as usize]);
            }
        }
        Pixels {
            y0,
            xy,
            grey,
            nb: Vec::new(),
            runs,
            rows,
        }
    }

    /// Each pixel's neighbours: for each row and each of its three lines
    /// (the row above, itself, the row below) and each column offset, the
    /// runs that meet there filled in ranges, by walking both rows' runs.
    fn neighbour_table(&self) -> Vec<[u32; 8]> {
        let mut nb = vec![[NONE; 8]; self.xy.len()];
        let h = self.rows.len();
        for (y, range) in self.rows.iter().enumerate() {
            let row = &self.runs[range.clone()];
            let line = |yy: Option<usize>| match yy {
                Some(yy) if yy < h => &self.runs[self.rows[yy].clone()],
                _ => &self.runs[0..0],
            };
            let (up, down) = (line(y.checked_sub(1)), line(Some(y + 1)));
            for (slot, line, dx) in [
                (0, up, -1),
                (1, up, 0),
                (2, up, 1),
                (3, row, -1),
                (4, row, 1),
                (5, down, -1),
                (6, down, 0),
                (7, down, 1),
            ] {
                fill(&mut nb, row, line, dx, slot);
            }
        }
        nb
    }

    /// How many pixels.
    #[allow(clippy::len_without_is_empty)]
    fn len(&self) -> usize {
        self.xy.len()
    }

    /// The window column and row of pixel `i`.
    #[inline]
    fn xy(&self, i: usize) -> (usize, usize) {
        let [x, y] = self.xy[i];
        (x as usize, y as usize)
    }

    /// The number of image pixel (x, y), if the blob's.
    fn at(&self, x: i64, y: i64) -> Option<usize> {
        let ly = y - self.y0 as i64;
        let range = self.rows.get(usize::try_from(ly).ok()?)?;
        self.runs[range.clone()]
            .iter()
            .find(|(r, _)| r.x0 as i64 <= x && x <= r.x1 as i64)
            .map(|(r, first)| (first + (x - r.x0 as i64) as u32) as usize)
    }

    /// The neighbours of pixel `i` in the blob, row by row from the top left.
    #[inline]
    fn neighbours(&self, i: usize) -> impl Iterator<Item = usize> {
        self.nb[i]
            .into_iter()
            .filter(|&n| n != NONE)
            .map(|n| n as usize)
    }
}

/// Sets `slot` of the neighbours of each pixel of the runs `row` to the
/// pixel `dx` columns over in the runs `line` (each run with the number of
/// its first pixel), where there is one. Both are in column order, so one
/// walk along `line` serves the whole row.
fn fill(nb: &mut [[u32; 8]], row: &[(Run, u32)], line: &[(Run, u32)], dx: i64, slot: usize) {
    let mut j = 0;
    for &(r, first) in row {
        let (x0, x1) = (r.x0 as i64, r.x1 as i64);
        while j < line.len() && (line[j].0.x1 as i64 - dx) < x0 {
            j += 1;
        }
        for &(o, o_first) in line[j..].iter().take_while(|(o, _)| o.x0 as i64 - dx <= x1) {
            let lo = x0.max(o.x0 as i64 - dx);
            let hi = x1.min(o.x1 as i64 - dx);
            if lo > hi {
                continue;
            }
            let at = (first as i64 - x0 + lo) as usize;
            let to = (o_first as i64 - o.x0 as i64 + dx + lo) as u32;
            for (e, to) in nb[at..=at + (hi - lo) as usize].iter_mut().zip(to..) {
                e[slot] = to;
            }
        }
    }
}

/// In no part yet.
const OUT: u32 = NO_PART;

/// The stretches of `0..len` along which `key` is one value, not `None`:
/// each as (first, one past the last, the value). A run of the blob split
/// where its pixels change piece or part.
fn stretches(
    len: usize,
    key: impl Fn(usize) -> Option<u32>,
) -> impl Iterator<Item = (usize, usize, u32)> {
    let mut x = 0;
    std::iter::from_fn(move || {
        while x < len {
            let Some(k) = key(x) else {
                x += 1;
                continue;
            };
            let start = x;
            while x < len && key(x) == Some(k) {
                x += 1;
            }
            return Some((start, x, k));
        }
        None
    })
}

/// The diagonal of a bounding box `[x0, y0, x1, y1]` of window pixels
/// (px, the pixels' own extent included): how long a region is.
fn diagonal(bb: [usize; 4]) -> f64 {
    ((bb[2] - bb[0]) as f64).hypot((bb[3] - bb[1]) as f64) + PIXEL_EXTENT
}

/// How near (px, along rows and columns) a pixel of one part must be to the
/// other for the two to touch there: a gap of up to 3 px with the cut in it.
pub(super) const CONTACT_REACH: i64 = 3;

/// How two regions touch, each figure the longest connected stretch of
/// pixels of one region within [`CONTACT_REACH`] of the other (as its
/// bounding-box diagonal, px; 0 if none) of its kind: where they lie side by
/// side, and where one continues the other end to end (see [`Touch`]).
/// Stretches, not all contact: in a cluster of crossing fibres two pieces
/// may touch at spots far apart, which is no pair lying side by side.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct Contact {
    /// The longest stretch along which the two lie side by side.
    pub(super) beside: f64,
    /// The longest stretch where one continues the other.
    pub(super) end_to_end: f64,
}

/// How two regions touch: `px` (one region) against `near` (whether a
/// pixel is within [`CONTACT_REACH`] of the other region, `other`). `todo`
/// has a flag per pixel of the blob, all false, and is left so.
fn contact(
    blob: &Pixels,
    px: &[usize],
    near: impl Fn(usize) -> bool,
    other: &[usize],
    todo: &mut [bool],
) -> Contact {
    let mut any = false;
    for &i in px {
        if near(i) {
            todo[i] = true;
            any = true;
        }
    }
    let mut out = Contact::default();
    if !any {
        return out;
    }
    let mut stack = Vec::new();
    let mut stretch = Vec::new();
    for &start in px {
        if !todo[start] {
            continue;
        }
        todo[start] = false;
        stack.push(start);
        stretch.clear();
        let mut bb = [usize::MAX, usize::MAX, 0, 0];
        while let Some(i) = stack.pop() {
            stretch.push(i);
            let (x, y) = blob.xy(i);
            bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
            for n in blob.neighbours(i) {
                if todo[n] {
                    todo[n] = false;
                    stack.push(n);
                }
            }
        }
        let e = diagonal(bb);
        match touch(blob, px, other, &stretch, e) {
            Touch::Beside => out.beside = out.beside.max(e),
            Touch::EndToEnd => out.end_to_end = out.end_to_end.max(e),
            Touch::Offset => {}
        }
    }
    out
}

/// The share of the shorter of two regions (of its extent) along which
/// they must lie side by side to count as two fibres.
const BESIDE_SHARE: f64 = 0.4;

/// How two regions meet along a stretch where they touch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Touch {
    /// On two lines, side by side along the stretch: two fibres.
    Beside,
    /// On one line: one fibre, cut across.
    EndToEnd,
    /// On two lines, but apart along them: the end of one fibre against
    /// the end of another beside it, as where a dim stretch crosses two
    /// fibres of one band at staggered places.
    Offset,
}

/// How far apart (px) one region's middle may lie from the other's line
/// for the two to be on one line: less than the 2 px between the middles of
/// the thinnest fibres (16 µm, 1.5 px at 11 µm/px) half a pixel apart.
const ONE_LINE: f64 = 2.0;

/// How regions `a` and `c` meet along `stretch` (pixels of `a`, `extent`
/// px long). Each region's line is its principal axis through its middle,
/// both taken over its pixels near the stretch (within half the stretch's
/// extent and a few pixels more of the stretch's middle).
fn touch(blob: &Pixels, a: &[usize], c: &[usize], stretch: &[usize], extent: f64) -> Touch {
    let xy = |i: usize| {
        let (x, y) = blob.xy(i);
        (x as f64, y as f64)
    };
    let n = stretch.len() as f64;
    let (mut mx, mut my) = (0.0, 0.0);
    for &i in stretch {
        let (x, y) = xy(i);
        mx += x;
        my += y;
    }
    let (mx, my) = (mx / n, my / n);
    let r = (extent / 2.0).max(2.0 * CONTACT_REACH as f64) + CONTACT_REACH as f64 + 2.0;
    // Only the rows within r of the middle: the regions come in raster
    // order, and a cluster's are many times the stretch.
    let (y_lo, y_hi) = ((my - r).floor().max(0.0) as usize, (my + r).ceil() as usize);
    let rows = |v: &'_ [usize]| -> std::ops::Range<usize> {
        debug_assert!(v.windows(2).all(|p| p[0] < p[1]));
        let row = |i: usize| blob.xy(i).1;
        v.partition_point(|&i| row(i) < y_lo)..v.partition_point(|&i| row(i) <= y_hi)
    };
    let (a, c) = (&a[rows(a)], &c[rows(c)]);
    let near = |i: usize| {
        let (x, y) = xy(i);
        let (dx, dy) = (x - mx, y - my);
        (dx * dx + dy * dy <= r * r).then_some([dx, dy])
    };
    // A region's middle and unit direction near the stretch.
    let line = |region: &[usize]| fit_line(region.iter().filter_map(|&i| near(i)));
    let (Some((ma, ua, na)), Some((mc, uc, nc))) = (line(a), line(c)) else {
        return Touch::Offset;
    };
    let off =
        |m: [f64; 2], u: [f64; 2], p: [f64; 2]| ((p[1] - m[1]) * u[0] - (p[0] - m[0]) * u[1]).abs();
    // Along the line of the region with more pixels there: a short piece's
    // own direction is unsure.
    let apart = if na >= nc {
        off(ma, ua, mc)
    } else {
        off(mc, uc, ma)
    };
    if apart < ONE_LINE {
        return Touch::EndToEnd;
    }
    // Side by side, the two run along each other for at least half the
    // stretch (along the first one's line).
    let span = |region: &[usize]| {
        region
            .iter()
            .filter_map(|&i| near(i))
            .map(|[dx, dy]| dx * ua[0] + dy * ua[1])
            .fold([f64::MAX, f64::MIN], |s, t| [s[0].min(t), s[1].max(t)])
    };
    let (sa, sc) = (span(a), span(c));
    if sa[1].min(sc[1]) - sa[0].max(sc[0]) >= extent / 2.0 {
        Touch::Beside
    } else {
        Touch::Offset
    }
}

/// Divides blob `b` along the `lines` (the first `floor_lines` of them
/// floor lines, the rest pixels below T): the parts, if two or more are
/// at least `rule.min_len` long.
///
/// First by the pieces the cuts leave. Where those make a part shorter
/// than L_min and there are floor lines, again from seeds on the ridges on
/// either side of each floor line ([`ridge::seeds`]): a floor with gaps,
/// or one that ends before the pair parts, leaves the two fibres joined in
/// one piece around its ends, and the pieces it did cut off are too short
/// to be parts.
pub(super) fn divide(
    g: &Grey,
    lab: &Labelling,
    b: usize,
    lines: &[Line],
    floor_lines: usize,
    rule: &ValleyRule,
) -> Option<Split> {
    let mut blob = Pixels::of(g, lab, b);
    let n = blob.len();
    // Per pixel: on a cut.
    let mut cut = vec![false; n];
    for (px, _) in lines {
        for p in px {
            let i = blob.at(p[0] as i64, p[1] as i64).expect("in the blob");
            cut[i] = true;
        }
        // Where the line steps diagonally, cut the darker of the two pixels
        // beside the step too, so that no 8-connected path crosses it.
        for p in px {
            let (x, y) = (p[0] as i64, p[1] as i64);
            for (dx, dy) in [(1i64, 1i64), (-1, 1)] {
                let is_cut = |x: i64, y: i64| blob.at(x, y).is_some_and(|i| cut[i]);
                if !is_cut(x + dx, y + dy) || is_cut(x + dx, y) || is_cut(x, y + dy) {
                    continue;
                }
                let corners = [blob.at(x + dx, y), blob.at(x, y + dy)];
                let darker = corners
                    .into_iter()
                    .flatten()
                    .filter(|&i| !cut[i])
                    .min_by_key(|&i| blob.grey[i]);
                if let Some(i) = darker {
                    cut[i] = true;
                }
            }
        }
    }
    // The pieces left between the cuts: the blob's runs without the cut
    // pixels, labelled (numbered, as the blob's pixels are, in raster
    // order), with the number of each run's first pixel.
    let [bx0, by0, bx1, by1] = lab.blobs[b].bbox;
    let (w, h) = ((bx1 - bx0 + 1) as usize, (by1 - by0 + 1) as usize);
    let mut runs: Vec<Run> = Vec::with_capacity(blob.runs.len() + lines.len());
    let mut run_first: Vec<usize> = Vec::with_capacity(runs.capacity());
    let mut row_start: Vec<u32> = Vec::with_capacity(h + 1);
    for y in 0..h {
        row_start.push(runs.len() as u32);
        for &(r, first) in &blob.runs[blob.rows[y].clone()] {
            let first = first as usize;
            let free = |x: usize| (!cut[first + x]).then_some(0);
            for (start, end, _) in stretches(r.len() as usize, free) {
                runs.push(Run {
                    y: y as u32,
                    x0: r.x0 - bx0 + start as u32,
                    x1: r.x0 - bx0 + (end - 1) as u32,
                });
                run_first.push(first + start);
            }
        }
    }
    row_start.push(runs.len() as u32);
    let pieces = label_runs(w as u32, h as u32, runs, row_start, Connectivity::Eight);
    let long: Vec<usize> = (0..pieces.blobs.len())
        .filter(|&k| diagonal(pieces.blobs[k].bbox.map(|v| v as usize)) >= rule.min_len)
        .collect();
    if long.len() < 2 {
        return None;
    }
    // The cuts and the small pieces go to the long piece that reaches them
    // over the brightest way (a flood that takes the brightest pixel on its
    // front first, ties in the order reached): a faint fibre's own pieces,
    // cut at T where it dips, join each other along the fibre before the
    // bright neighbour reaches them across the deeper valley.
    let mut part = vec![OUT; n];
    for (k, &p) in long.iter().enumerate() {
        for &ri in &pieces.blobs[p].runs {
            let first = run_first[ri as usize];
            part[first..first + pieces.runs[ri as usize].len() as usize].fill(k as u32);
        }
    }
    blob.nb = blob.neighbour_table();
    flood_brightest(&blob.grey, &blob.nb, &mut part);
    match parted(&blob, part, long.len(), lines, rule, [w, h]) {
        Ok(split) => return Some(split),
        Err(Unparted::Short)
            if floor_lines > 0 && diagonal([0, 0, w - 1, h - 1]) <= rule.pair_max => {}
        Err(_) => return None,
    }
    // A part too short: the cuts left a piece of each fibre of the pair
    // joined around the lines' ends. Again from the ridges.
    let at = |x: i64, y: i64| blob.at(x, y).filter(|&i| !cut[i]);
    let floors = &lines[..floor_lines];
    let (mut part, nl) = ridge::seeds(blob.len(), at, &blob.grey, floors, rule.min_len);
    if nl < 2 {
        return None;
    }
    flood_brightest(&blob.grey, &blob.nb, &mut part);
    parted(&blob, part, nl, lines, rule, [w, h]).ok()
}

/// Why regions make no division.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unparted {
    /// A part would be shorter than L_min.
    Short,
    /// They do not lie side by side, or no line parts them.
    Other,
}

/// The division of `blob` into the regions `part` gives its pixels (`nl`
/// of them, numbered 0..; [`OUT`] for none), if they make two or more
/// parts that lie side by side; `size` is the blob's box (columns, rows).
fn parted(
    blob: &Pixels,
    mut part: Vec<u32>,
    nl: usize,
    lines: &[Line],
    rule: &ValleyRule,
    size: [usize; 2],
) -> Result<Split, Unparted> {
    let n = blob.len();
    let [w, h] = size;
    let mut regions: Vec<Vec<usize>> = vec![Vec::new(); nl];
    for (i, &k) in part.iter().enumerate() {
        if k != OUT {
            regions[k as usize].push(i);
        }
    }
    // Two regions must lie side by side along at least `min_len`: the
    // pixels of one within [`CONTACT_REACH`] of the other run that far in
    // one stretch. Regions that touch end to end (a dim twist across one
    // fibre, or a faint fibre in pieces at T) are one fibre. Per pair: how
    // far they lie side by side, and how far end to end.
    let region_box: Vec<[usize; 4]> = regions
        .iter()
        .map(|r| {
            r.iter().fold([usize::MAX, usize::MAX, 0, 0], |bb, &i| {
                let (x, y) = blob.xy(i);
                [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)]
            })
        })
        .collect();
    let extent: Vec<f64> = region_box.iter().map(|&bb| diagonal(bb)).collect();
    let mut contact = vec![0.0f64; nl * nl];
    let mut end_to_end = vec![0.0f64; nl * nl];
    // Each region grown by the reach over its runs: a cluster's box is many
    // times any one region's pixels.
    let mut todo = vec![false; n];
    let reach = CONTACT_REACH as usize;
    let around = |bb: [usize; 4]| {
        [
            bb[0].saturating_sub(reach),
            bb[1].saturating_sub(reach),
            (bb[2] + reach).min(w - 1),
            (bb[3] + reach).min(h - 1),
        ]
    };
    let at = |i: usize| {
        let (x, y) = blob.xy(i);
        (x as i64, y as i64)
    };
    for kc in 1..nl {
        let [bx0, by0, bx1, by1] = around(region_box[kc]);
        let grown = Reach::of(regions[kc].iter().map(|&i| at(i)), CONTACT_REACH);
        let near = |i: usize| {
            let (x, y) = at(i);
            grown.contains(x, y)
        };
        for ka in 0..kc {
            let a = region_box[ka];
            if a[0] > bx1 || a[2] < bx0 || a[1] > by1 || a[3] < by0 {
                continue;
            }
            let t = self::contact(blob, &regions[ka], near, &regions[kc], &mut todo);
            // Side by side along a share of the shorter one: a junction of
            // two halves of a band (each holding both fibres) is side by
            // side along the stagger of the two fibres' cuts only.
            let beside = if t.beside >= BESIDE_SHARE * extent[ka].min(extent[kc]) {
                t.beside
            } else {
                0.0
            };
            contact[ka * nl + kc] = beside;
            contact[kc * nl + ka] = beside;
            end_to_end[ka * nl + kc] = t.end_to_end;
            end_to_end[kc * nl + ka] = t.end_to_end;
        }
    }
    let length = contact.iter().copied().fold(0.0, f64::max);
    if length < rule.min_len {
        return Err(Unparted::Other);
    }
    // Joined again, the regions that touch end to end, longest contact
    // first, unless that would put two lying side by side into one part.
    let mut group: Vec<usize> = (0..nl).collect();
    let mut pairs: Vec<(usize, usize)> = (0..nl)
        .flat_map(|a| (a + 1..nl).map(move |c| (a, c)))
        .filter(|&(a, c)| end_to_end[a * nl + c] > 0.0 && contact[a * nl + c] < rule.min_len)
        .collect();
    pairs.sort_by(|x, y| end_to_end[y.0 * nl + y.1].total_cmp(&end_to_end[x.0 * nl + x.1]));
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
        return Err(Unparted::Other);
    }
    // Every part as long as a fibre can be: a part shorter than L_min is a
    // piece of a fibre the division broke up (a faint fibre beside a bright
    // one, whose dim pixels the bright one's flood took across the gap), and
    // the fibre would be lost.
    let mut part_box = vec![[usize::MAX, usize::MAX, 0, 0]; n_parts];
    for (k, r) in region_box.iter().enumerate() {
        let bb = &mut part_box[group[k] as usize];
        *bb = [
            bb[0].min(r[0]),
            bb[1].min(r[1]),
            bb[2].max(r[2]),
            bb[3].max(r[3]),
        ];
    }
    if part_box.iter().any(|&bb| diagonal(bb) < rule.min_part) {
        return Err(Unparted::Short);
    }
    for k in part.iter_mut().filter(|k| **k != OUT) {
        *k = group[*k as usize];
    }
    // The evidence: the lines beside two parts.
    let mut valleys = Vec::new();
    for (px, ends) in lines {
        let mut beside: Vec<u32> = Vec::new();
        for p in px {
            let i = blob.at(p[0] as i64, p[1] as i64).expect("in the blob");
            for n in blob.neighbours(i) {
                let k = part[n];
                if k != OUT && part[i] != k && !beside.contains(&k) {
                    beside.push(k);
                }
            }
            if part[i] != OUT && !beside.contains(&part[i]) {
                beside.push(part[i]);
            }
        }
        if beside.len() >= 2 {
            valleys.push(*ends);
        }
    }
    if valleys.is_empty() {
        return Err(Unparted::Other);
    }
    // Where two parts touch, the darker pixel of each touching pair goes.
    let mut drop = vec![false; n];
    for i in 0..n {
        if part[i] == OUT {
            continue;
        }
        for n in blob.neighbours(i).filter(|&n| n > i) {
            if part[n] != OUT && part[n] != part[i] {
                let lower = if blob.grey[n] <= blob.grey[i] { n } else { i };
                drop[lower] = true;
            }
        }
    }
    let mut parts: Vec<Vec<Run>> = vec![Vec::new(); n_parts];
    for &(r, first) in &blob.runs {
        let first = first as usize;
        let kept = |x: usize| {
            let i = first + x;
            (part[i] != OUT && !drop[i]).then_some(part[i])
        };
        for (start, end, k) in stretches(r.len() as usize, kept) {
            parts[k as usize].push(Run {
                y: r.y,
                x0: r.x0 + start as u32,
                x1: r.x0 + (end - 1) as u32,
            });
        }
    }
    Ok(Split {
        parts,
        valleys,
        length,
    })
}
