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
//! Layout: `floor` finds the floor's pixels and groups them, `link`
//! joins the groups along one valley, `divide` cuts the blob and keeps
//! the division only if its parts lie side by side, `flood` gives the
//! pixels between the pieces to the piece that reaches them over the
//! brightest way, `ridge` seeds a second try on the ridges beside the
//! floor lines, `reach` holds the pixels near a region.
//!
//! A pixel of the blob is on a valley floor when, across it in one of four
//! directions (along a row, a column or a diagonal), the brightest pixel
//! 2–3 px away on each side — the ridges — is at least T, and the pixel
//! lies at least `depth` of the way down from the lower ridge to the
//! background, grey levels averaged over 5 px along the valley. The floor's
//! pixels form segments; noise breaks a shallow valley's floor into pieces
//! 5–20 px long with up to 10 px between them, so segments whose ends lie
//! within 12 px and point at each other are linked into one line, and a
//! line's free ends are lengthened by up to 6 px through pixels no brighter
//! than its ridges. The pixels the hysteresis added below T are cuts as
//! well: a faint pair is often joined only by a ladder of dim rungs across
//! its gap, with no floor line at all.
//!
//! The cuts leave pieces; the long ones (at least `min_len`) take the rest
//! of the blob by a flood along the brightest way, so a faint fibre's own
//! pieces join each other along the fibre before the bright neighbour
//! reaches them across the deeper valley. Where two regions touch, they
//! lie side by side (on two lines, running along each other), end to end
//! (on one line: one fibre cut across) or offset (on two lines, apart along
//! them: the ends of two fibres of one band, cut at staggered places).
//! Regions end to end are one part again; the blob is divided only where
//! two parts lie side by side along one unbroken stretch of at least
//! `min_len` and at least 0.4 of the shorter one's extent (a band of two
//! fused fibres cut by dim stretches at staggered places falls into halves
//! that each hold both fibres, side by side only along the stagger). Every
//! part must be at least L_min long: a shorter one is a piece of a fibre the
//! division broke up, most often a faint fibre beside a bright one, whose
//! pixels below T the bright one's flood took across the gap. Where the
//! cuts do make such a short part, the floor lines most often had gaps or
//! ended before the pair parted, leaving both fibres in one piece around
//! them; the blob (if at most 2 L_max across, as a pair can be) is then
//! divided once more by the same flood, tests and rules, from seeds on the
//! brightest pixels 1–3 px to either side of each floor line instead of
//! from the pieces. The pixels where two parts meet go to neither (the darker of each touching
//! pair), so the parts are blobs of their own; a divided part's clearance
//! is tested before its shape and width (see `inspect`), so it is
//! `too_close` to the fibre it was divided from.
//!
//! Fibres that cross or lie over each other are not divided, whatever their
//! valleys: where they overlap they are brighter than either alone, so no
//! floor runs through the overlap and the blob stays in one piece, to be
//! found `overlapping` by the branch points or the width test. In a cluster
//! two parts may touch at spots far apart; only one unbroken stretch counts.
//!
//! On by default (`valley_depth = 0.1`; 0 turns it off): on the hard
//! synthetic sets it finds more fibres and fuses fewer pairs (fused 10.4 →
//! 3.9 %, overlap specificity 0.77 → 0.91; the ridges' second try 4.3 →
//! 3.9 % and 0.90 → 0.91 of that), and on the clean sets it changes
//! nothing. It costs about 12 M instructions on a clean frame (the rest of
//! the analysis is 85 M), nearly half of it finding the floor (README,
//! "Synthetic scenes and evaluation").

use image::GrayImage;

use super::geometry::PIXEL_EXTENT;
use super::label::{label_runs, Connectivity, Labelling, Run};
use super::ring::Region;

mod divide;
mod flood;
mod floor;
mod grey;
mod link;
mod reach;
mod ridge;
mod rule;

use divide::divide;
use floor::{fill_gaps, groups, line_ends, on_floor, FloorRule};
use grey::Grey;
use link::{link_segments, Segment, SEGMENT_MIN};
pub use rule::{Split, ValleyRule};

/// Where a blob of the new labelling came from a division.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitOrigin {
    /// The ends of each floor line that divided the blob it was part of.
    pub valleys: Vec<[[f64; 2]; 2]>,
    /// The longest of those lines (px).
    pub length: f64,
}

/// Blob `b` of `lab` divided along its valleys, or `None` if no floor line
/// of `rule.min_len` leaves two parts side by side that far, each at least
/// `rule.min_part` long.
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
    // Also, in the same pass, the pixels below T that the hysteresis added:
    // where they alone join two fibres side by side (a ladder of dim rungs
    // across the gap), they are the cut.
    let level = rule.level as i32;
    let fr = FloorRule::new(rule);
    let mut strong: Vec<[u32; 2]> = Vec::new();
    let mut below: Vec<[u32; 2]> = Vec::new();
    let mut floor: Vec<([u32; 2], usize, f64)> = lab
        .blob_pixels(b)
        .filter_map(|p| {
            let (x, y) = (p[0] as i64, p[1] as i64);
            if g.at(x, y) < level {
                below.push(p);
            }
            let (d, m, deep) = on_floor(&g, x, y, &fr)?;
            if deep {
                strong.push(p);
            }
            Some((p, d, m))
        })
        .collect();
    if (strong.len() as f64) < rule.min_len / 2.0 {
        // Without a long floor, the pixels below T can divide the blob only
        // if it falls into two long pieces at T: a cheap test on its runs
        // first.
        if below.is_empty() || long_pieces_at(grey, lab, b, rule) < 2 {
            return None;
        }
        let ends = line_ends(&below);
        return divide(&g, lab, b, &[(below, ends)], 0, rule);
    }
    fill_gaps(lab, b, &mut floor);
    let px: Vec<[u32; 2]> = floor.iter().map(|e| e.0).collect();
    let dir: Vec<usize> = floor.iter().map(|e| e.1).collect();
    let group = groups(&px, &dir);
    // Per group: its pixels, and each one's direction and ridge.
    type Group = (Vec<[u32; 2]>, Vec<(usize, f64)>);
    let mut members: std::collections::BTreeMap<usize, Group> = Default::default();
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
    let floor_lines = lines.len();
    if !below.is_empty() {
        let ends = line_ends(&below);
        lines.push((below, ends));
    }
    if lines.is_empty() {
        return None;
    }
    divide(&g, lab, b, &lines, floor_lines, rule)
}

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

/// The labelling with every blob in `region` whose bounding box's diagonal
/// is at least `rule.min_part` (px) divided along its valleys, the region
/// (the ring's blob renumbered) and, per blob of the new labelling, where it
/// came from a division. With nothing divided, the labelling is returned as
/// it was. The blobs are tried on `pool`'s threads if given, with the same
/// result.
pub fn split_blobs(
    grey: &GrayImage,
    lab: Labelling,
    region: Region,
    rule: &ValleyRule,
    pool: Option<&rayon::ThreadPool>,
) -> (Labelling, Region, Vec<Option<SplitOrigin>>) {
    let candidates: Vec<usize> = if rule.depth > 0.0 {
        (0..lab.blobs.len())
            .filter(|&b| {
                let [x0, y0, x1, y1] = lab.blobs[b].bbox;
                let diag = ((x1 - x0) as f64).hypot((y1 - y0) as f64) + PIXEL_EXTENT;
                diag >= rule.min_part && region.contains_blob(&lab, b)
            })
            .collect()
    } else {
        Vec::new()
    };
    let try_blob = |&b: &usize| split_blob(grey, &lab, b, rule).map(|s| (b, s));
    let splits: Vec<(usize, Split)> = match pool {
        Some(pool) if candidates.len() > 1 => {
            use rayon::prelude::*;
            pool.install(|| candidates.par_iter().filter_map(try_blob).collect())
        }
        _ => candidates.iter().filter_map(try_blob).collect(),
    };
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
mod tests;
