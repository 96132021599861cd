//! The paper's fibre detection and inspection, as a pure library: an image in,
//! an [`AnalysisResult`] out. Nothing here knows of cameras or sockets, nor of
//! threads but an [`Analyzer`]'s own pool for the blobs.
//!
//! One module per stage, each a pure function over image buffers:
//! [`threshold`] → [`label`] → [`ring`] → [`valley`] (blobs of two fibres
//! that only nearly touch divided) → trash removal by [`geometry`]'s
//! Feret diameter (with a second look at pieces of fibres cut by a dim
//! stretch) → [`closing`] → [`skeleton`] → [`prune`] (and the overlap
//! test) → [`centreline`] → [`width`] → [`clearance`] → [`grasp`].
//! After labelling, every stage works on one blob's bounding box (grown by a
//! small pad), never on the whole image again. `row_mask.rs` reads rows 64
//! pixels at a time for the labelling.
//!
//! [`analyze`] runs stages 1–4 on the whole image; each blob that survives
//! trash removal goes through stages 5–15 in `inspect.rs` (`parallel.rs` runs
//! those blob by blob, on one thread or several: the same result). The stage that
//! decides an object's status gives the reason for it, with the evidence
//! (`why.rs` words it); the status is the reason's rule's.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::time::Instant;

use image::GrayImage;

use crate::contract::{
    AnalysisResult, FibreObject, Neighbour, NeighbourKind, NoteRule, Ring, Rule, Timing, SCHEMA,
};
use crate::params::{AnalysisParams, PixelParams};

pub mod background;
pub mod centreline;
pub mod clearance;
pub mod closing;
pub mod geometry;
pub mod grasp;
pub mod hysteresis;
mod inspect;
pub mod label;
mod parallel;
pub mod polyline;
pub mod prune;
pub mod ring;
mod row_mask;
pub mod sample;
pub mod skeleton;
pub mod threshold;
pub mod valley;
mod why;
pub mod width;

use geometry::PIXEL_EXTENT;
use grasp::GraspRules;
use inspect::{BlobContext, Inspected};
use label::{Connectivity, Labelling};
pub use parallel::Analyzer;
use parallel::BlobOutcome;

/// Stage timings, accumulated over blobs.
struct Stopwatch {
    /// Milliseconds charged to each stage so far: the result's `timing_ms`.
    stages: BTreeMap<String, f64>,
    /// When the last lap ended, where the next one starts.
    last: Instant,
}

impl Stopwatch {
    fn new() -> Self {
        Stopwatch {
            stages: BTreeMap::new(),
            last: Instant::now(),
        }
    }

    /// Charges the time since the last lap to `stage`.
    fn lap(&mut self, stage: &str) {
        let now = Instant::now();
        let ms = (now - self.last).as_secs_f64() * 1e3;
        match self.stages.get_mut(stage) {
            Some(t) => *t += ms,
            None => {
                self.stages.insert(stage.to_string(), ms);
            }
        }
        self.last = now;
    }

    /// Adds the stages timed by `other` (one blob's, perhaps on another
    /// thread), and starts the next lap now.
    fn add(&mut self, other: Stopwatch) {
        for (stage, ms) in other.stages {
            *self.stages.entry(stage).or_insert(0.0) += ms;
        }
        self.last = Instant::now();
    }
}

/// Analyses one grey image with validated parameters, on the calling thread
/// ([`Analyzer`] gives the same result on several).
pub fn analyze(image: &GrayImage, params: &AnalysisParams) -> AnalysisResult {
    analyze_on(image, params, None)
}

/// [`analyze`], with the blobs inspected on `pool`'s threads if given.
fn analyze_on(
    image: &GrayImage,
    params: &AnalysisParams,
    pool: Option<&rayon::ThreadPool>,
) -> AnalysisResult {
    let start = Instant::now();
    let pp = params.to_pixels();
    let mut sw = Stopwatch::new();

    // 1. Binarisation, on the flattened background (beyond the paper).
    let grey: Cow<GrayImage> = if pp.invert {
        Cow::Owned(threshold::invert(image))
    } else {
        Cow::Borrowed(image)
    };
    let flat = (pp.background_tile > 0)
        .then(|| {
            let hint = pp.threshold.unwrap_or_else(|| {
                threshold::triangle_threshold(&sampled_histogram_on(&grey, pool))
            });
            background::BackgroundMap::estimate(&grey, pp.background_tile, hint)
        })
        .flatten();
    let grey: Cow<GrayImage> = match &flat {
        Some(map) => Cow::Owned(map.flatten(&grey)),
        None => grey,
    };
    let hist = sampled_histogram_on(&grey, pool);
    let t = pp
        .threshold
        .unwrap_or_else(|| threshold::triangle_threshold(&hist));
    let background = threshold::background_level(&hist) as f64;
    let low = hysteresis_level(background, t, pp.hysteresis_low);
    sw.lap("threshold");

    // 2. Labelling, reading the grey image at T directly (the binary image
    // of `threshold::binarize` is never written), grown down to the
    // hysteresis level.
    let lab = hysteresis::label_hysteresis_on(&grey, t, low, Connectivity::Eight, pool);
    sw.lap("label");

    // 3. Ring and region of interest.
    let region = ring::find_region(&lab, pp.ring, pp.ring_min_diameter, pp.border_margin)
        .refined_on(
            &grey,
            ring::edge::EdgeSearch::new(&pp, background, t as f64),
            pool,
        );
    sw.lap("ring");

    // Beyond the paper: blobs of two fibres that only nearly touch, divided
    // along the grey-level valley between them (blobs shorter than L_min
    // are left as they are).
    let rule = valley::ValleyRule {
        level: t as f64,
        background,
        depth: pp.valley_depth,
        min_len: pp.valley_min,
        min_part: pp.l_min,
        pair_max: 2.0 * pp.l_max,
    };
    let (lab, region, split_from) = valley::split_blobs(&grey, lab, region, &rule, pool);
    let divided: Vec<bool> = split_from.iter().map(Option::is_some).collect();
    sw.lap("valley");

    let ctx = BlobContext {
        lab: &lab,
        grey: &grey,
        pp: &pp,
        background,
        level: t as f64,
        rules: GraspRules::from_params(&pp),
        um_per_px: params.um_per_px,
        params,
        divided: &divided,
    };
    // Blob index and inspection, in blob order at the end.
    let mut found: Vec<(usize, Inspected)> = Vec::new();
    // Blobs that are some object's bridged tip: part of that fibre.
    let mut absorbed = vec![false; lab.blobs.len()];
    // Blobs below L_min that may be a fibre cut by a dim stretch (see below).
    let mut cut_candidates: Vec<(usize, f64, Vec<[f64; 2]>)> = Vec::new();
    let rescue_min = if pp.tip_bridge > 0.0 {
        (pp.l_min - pp.tip_bridge) / 2.0
    } else {
        f64::INFINITY
    };
    // 4–15, blob by blob (on the pool's threads if given), in blob order.
    for (b, outcome) in parallel::sort_blobs(&ctx, &region, rescue_min, pool, &mut sw) {
        match outcome {
            BlobOutcome::Trash => {}
            BlobOutcome::CutCandidate(feret, hull) => cut_candidates.push((b, feret, hull)),
            BlobOutcome::Inspected(ins) => found.push((b, *ins)),
        }
    }
    drop_absorbed(&mut found, &mut absorbed, &ctx);

    // Beyond the paper: a fibre cut by a dim stretch into pieces that are
    // each shorter than L_min is still a fibre when its bridged pieces
    // together reach L_min. Larger pieces first, so that a fibre is found
    // from its main piece, and every piece belongs to one object at most.
    cut_candidates.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    for (b, _, hull) in cut_candidates {
        if absorbed[b] || !could_bridge_to_l_min(&lab, b, &pp) {
            continue;
        }
        let mut ins = ctx.inspect(b, &hull, None, &mut sw);
        if ins.tips.is_empty() || ins.tips.iter().any(|&q| absorbed[q]) {
            continue;
        }
        let mut pts = hull;
        for &q in &ins.tips {
            pts.extend(geometry::blob_hull(&lab, q));
        }
        let feret = geometry::diameter(&geometry::convex_hull(pts)) + PIXEL_EXTENT;
        sw.lap("trash");
        if feret < pp.l_min || feret > pp.l_max {
            continue;
        }
        absorbed[b] = true;
        for &q in &ins.tips {
            absorbed[q] = true;
        }
        // Without the joining every piece would be trash: say so (which
        // says more than that the tips were bridged).
        let note = why::cut_pieces_joined(params, 1 + ins.tips.len(), feret, &ins.gaps);
        if let Some(r) = ins.object.reason.as_mut() {
            r.notes.retain(|n| n.rule != NoteRule::TipBridged);
            r.notes.push(note);
        }
        found.push((b, ins));
    }
    // Say where the hysteresis made the object: pieces at T (of at least
    // a few pixels, noise aside) held together by the lower level.
    if low < t {
        for (b, ins) in &mut found {
            let pieces = hysteresis::pieces_at(&lab, &grey, *b, t, 4);
            if let (true, Some(r)) = (pieces.len() >= 2, ins.object.reason.as_mut()) {
                r.notes
                    .push(why::held_below_threshold(params, t, low, &pieces));
            }
        }
        sw.lap("label");
    }
    found.sort_by_key(|(b, _)| *b);
    for (b, ins) in &mut found {
        if let (Some(from), Some(r)) = (&split_from[*b], ins.object.reason.as_mut()) {
            r.notes
                .push(why::valley_split(params, from.length, &from.valleys));
        }
    }
    let objects = number_objects(found, &region, lab.blobs.len(), params);

    let ring = region.circle().map(|c| Ring {
        center_px: c.center,
        inner_radius_px: c.radius,
    });
    AnalysisResult {
        schema: SCHEMA.to_string(),
        width: image.width(),
        height: image.height(),
        um_per_px: params.um_per_px,
        params: params.to_document(t),
        ring,
        objects,
        timing_ms: Timing {
            total: start.elapsed().as_secs_f64() * 1e3,
            stages: sw.stages,
        },
    }
}

/// The inspected blobs' objects numbered in blob order (the paper's step 1),
/// the neighbour of every `too_close` one named: the object its blob (or
/// bridged tip) belongs to, the ring, or trash.
fn number_objects(
    found: Vec<(usize, Inspected)>,
    region: &ring::Region,
    blobs: usize,
    params: &AnalysisParams,
) -> Vec<FibreObject> {
    let mut owner: Vec<Option<u32>> = vec![None; blobs];
    for (i, (b, ins)) in found.iter().enumerate() {
        owner[*b] = Some(i as u32);
        for &q in &ins.tips {
            owner[q] = Some(i as u32);
        }
    }
    let ring_blob = match region {
        ring::Region::Ring { blob, .. } => Some(*blob),
        ring::Region::Frame { .. } => None,
    };
    found
        .into_iter()
        .enumerate()
        .map(|(i, (_, ins))| {
            let mut obj = ins.object;
            obj.id = i as u32;
            if let (Some(q), Some(r)) = (ins.neighbour, obj.reason.as_mut()) {
                if r.rule == Rule::ClearanceUnderDMin {
                    let n = match owner[q] {
                        Some(id) => Neighbour::Object(id),
                        None if ring_blob == Some(q) => Neighbour::Other(NeighbourKind::Ring),
                        None => Neighbour::Other(NeighbourKind::Trash),
                    };
                    why::name_neighbour(params, r, n);
                }
            }
            obj
        })
        .collect()
}

/// The objects of the blobs that are another object's bridged tips taken
/// out, and every tip marked `absorbed`. A piece that the hysteresis made
/// as long as L_min, but shorter at T, is inspected as an object of its own
/// and may also be the tip of a longer piece: it is then part of that fibre.
/// Pieces longer at T are settled first, of equal ones the later in blob
/// order (a tip is never longer at T than the piece it is bridged from, nor
/// as long and later), so a piece whose absorber is itself a tip stays.
fn drop_absorbed(found: &mut Vec<(usize, Inspected)>, absorbed: &mut [bool], ctx: &BlobContext) {
    let is_found = {
        let mut v = vec![false; absorbed.len()];
        for (b, _) in found.iter() {
            v[*b] = true;
        }
        v
    };
    if !found
        .iter()
        .any(|(_, ins)| ins.tips.iter().any(|&q| is_found[q]))
    {
        for (_, ins) in found.iter() {
            for &q in &ins.tips {
                absorbed[q] = true;
            }
        }
        return;
    }
    let mut order: Vec<(f64, usize)> = (0..found.len())
        .map(|i| (ctx.extent_at_level(found[i].0), i))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(found[b.1].0.cmp(&found[a.1].0)));
    let mut keep = vec![false; found.len()];
    for (_, i) in order {
        let (b, ins) = &found[i];
        if absorbed[*b] {
            continue;
        }
        keep[i] = true;
        for &q in &ins.tips {
            absorbed[q] = true;
        }
    }
    let mut k = 0;
    found.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

/// Whether some other blob lies within `tip_bridge` of blob `b`'s bounding
/// box such that the box around both is long enough for L_min: a cheap
/// test that spares the inspection of pieces with nothing to bridge to.
fn could_bridge_to_l_min(lab: &Labelling, b: usize, pp: &PixelParams) -> bool {
    let [x0, y0, x1, y1] = lab.blobs[b].bbox.map(|v| v as f64);
    lab.blobs.iter().enumerate().any(|(q, other)| {
        if q == b {
            return false;
        }
        let [u0, v0, u1, v1] = other.bbox.map(|v| v as f64);
        let gap_x = (u0 - x1).max(x0 - u1).max(0.0);
        let gap_y = (v0 - y1).max(y0 - v1).max(0.0);
        if gap_x.hypot(gap_y) > pp.tip_bridge + 1.0 {
            return false;
        }
        let (w, h) = (x1.max(u1) - x0.min(u0), y1.max(v1) - y0.min(v0));
        w.hypot(h) + PIXEL_EXTENT >= pp.l_min
    })
}

/// The hysteresis level: `fraction` of the way from the background to T,
/// rounded up, never above T.
fn hysteresis_level(background: f64, t: u8, fraction: f64) -> u8 {
    let low = background + fraction * (t as f64 - background);
    (low.ceil().clamp(1.0, t as f64)) as u8
}

/// The histogram of every fourth row: enough for the triangle threshold and
/// the background level at a quarter of the cost. With a pool, the rows are
/// counted in bands on its threads and the counts summed: the same
/// histogram.
fn sampled_histogram_on(img: &GrayImage, pool: Option<&rayon::ThreadPool>) -> [u32; 256] {
    let w = img.width() as usize;
    let rows = img.height() as usize;
    let Some(pool) = pool.filter(|_| w > 0 && rows > 0) else {
        return rows_histogram(img, 0..rows);
    };
    use rayon::prelude::*;
    // Bands of a multiple of four rows, so that each counts the rows the
    // whole image's every fourth row does.
    let bands = (2 * pool.current_num_threads()).max(1);
    let per = rows.div_ceil(bands).div_ceil(4) * 4;
    let parts: Vec<[u32; 256]> = pool.install(|| {
        (0..rows.div_ceil(per))
            .into_par_iter()
            .map(|k| rows_histogram(img, k * per..((k + 1) * per).min(rows)))
            .collect()
    });
    let mut h = [0u32; 256];
    for part in parts {
        for (bin, n) in h.iter_mut().zip(part) {
            *bin += n;
        }
    }
    h
}

/// The histogram of every fourth row of `rows` (whose start is a multiple
/// of four).
fn rows_histogram(img: &GrayImage, rows: std::ops::Range<usize>) -> [u32; 256] {
    let mut h = [0u32; 256];
    let w = img.width() as usize;
    if w == 0 || rows.is_empty() {
        return h;
    }
    debug_assert!(rows.start.is_multiple_of(4));
    // Four histograms, filled in turn and summed: most pixels are of a few
    // background levels, and one histogram's increments of the same bin
    // would wait on each other (store to load), which made this stage take
    // as long as the labelling of the whole image.
    let mut part = [[0u32; 256]; 4];
    let band = &img.as_raw()[rows.start * w..rows.end * w];
    for row in band.chunks_exact(w).step_by(4) {
        let mut quads = row.chunks_exact(4);
        for q in &mut quads {
            part[0][q[0] as usize] += 1;
            part[1][q[1] as usize] += 1;
            part[2][q[2] as usize] += 1;
            part[3][q[3] as usize] += 1;
        }
        for &v in quads.remainder() {
            part[0][v as usize] += 1;
        }
    }
    for (k, bin) in h.iter_mut().enumerate() {
        *bin = part[0][k] + part[1][k] + part[2][k] + part[3][k];
    }
    h
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod why_tests;
