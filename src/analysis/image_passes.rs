//! The whole image's passes, which `analyze` runs in order, each a
//! function with a typed result: before the blobs, binarisation
//! ([`binarise`]), labelling ([`label`]), the ring ([`find_region`]) and the
//! valley division ([`divide_valleys`]); then every blob's trash test and
//! inspection (`parallel.rs`, `inspect.rs`: [`sort_blobs`]); after them,
//! what depends on more than one blob: the settling of bridged tips
//! ([`settle_bridged_tips`]), the second look at cut pieces
//! ([`rescue_cut_pieces`]), the hysteresis and valley notes
//! ([`note_hysteresis`], [`note_valley_splits`]) and the numbering
//! ([`number_objects`]). The steps beyond the paper are passes of their
//! own, so that the next one is another pass in the list.

use std::borrow::Cow;

use image::GrayImage;

use super::context::BlobContext;
use super::geometry::{self, PIXEL_EXTENT};
use super::inspect::{inspect, Inspected};
use super::label::{Connectivity, Labelling};
use super::parallel::{self, BlobOutcome};
use super::ring::{self, Region};
use super::stopwatch::{Stage, Stopwatch};
use super::valley::{self, SplitOrigin};
use super::{background, hysteresis, noise_threshold, threshold, why};

/// The automatic threshold's least height above the background (grey
/// levels), where the noise is below a level or two.
const NOISE_MIN_CONTRAST: f64 = 4.0;
use crate::analysis::params::{AnalysisParams, PixelParams};
use crate::contract::{FibreObject, Neighbour, NeighbourKind, NoteRule, Rule};

/// Stage 1's result: the image the later stages read, and its levels.
pub(super) struct Binarised<'a> {
    /// The grey image, inverted for dark fibres and on the flattened
    /// background: what every later stage samples.
    pub(super) grey: Cow<'a, GrayImage>,
    /// The threshold T.
    pub(super) t: u8,
    /// The background's grey level.
    pub(super) background: f64,
    /// The hysteresis level the blobs are grown down to (T: none).
    pub(super) low: u8,
}

/// Stage 1, binarisation: the image inverted for dark fibres, flattened
/// (beyond the paper), its threshold T (the triangle threshold of its
/// sampled histogram unless configured), background level and hysteresis
/// level.
pub(super) fn binarise<'a>(
    image: &'a GrayImage,
    pp: &PixelParams,
    pool: Option<&rayon::ThreadPool>,
) -> Binarised<'a> {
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
    let t = pp.threshold.unwrap_or_else(|| {
        if pp.triangle {
            threshold::triangle_threshold(&hist)
        } else {
            noise_threshold::noise_threshold(&grey, pp.threshold_sigmas, NOISE_MIN_CONTRAST).t
        }
    });
    let background = threshold::background_level(&hist) as f64;
    let low = hysteresis_level(background, t, pp.hysteresis_low);
    Binarised {
        grey,
        t,
        background,
        low,
    }
}

/// Stage 2, labelling: the blobs read from the grey image at T directly
/// (the binary image of `threshold::binarize` is never written), grown down
/// to the hysteresis level.
pub(super) fn label(bin: &Binarised, pool: Option<&rayon::ThreadPool>) -> Labelling {
    hysteresis::label_hysteresis_on(&bin.grey, bin.t, bin.low, Connectivity::Eight, pool)
}

/// Stage 3: the ring and the region of interest, its edge refined on the
/// grey image.
pub(super) fn find_region(
    lab: &Labelling,
    bin: &Binarised,
    pp: &PixelParams,
    pool: Option<&rayon::ThreadPool>,
) -> Region {
    ring::find_region(lab, pp.ring, pp.ring_min_diameter, pp.border_margin).refined_on(
        &bin.grey,
        ring::edge::EdgeSearch::new(pp, bin.background, bin.t as f64),
        pool,
    )
}

/// The valley division's result: the labelling and region the blob passes
/// read, and per blob where it came from a division.
pub(super) struct Divided {
    /// The labelling with the divided blobs' parts as blobs of their own.
    pub(super) lab: Labelling,
    /// The region, the ring's blob renumbered.
    pub(super) region: Region,
    /// Per blob, the division it is a part of, if any: the valley note's
    /// evidence.
    pub(super) split_from: Vec<Option<SplitOrigin>>,
    /// Per blob, whether it is a part of a division (the blob passes test
    /// its clearance first).
    pub(super) divided: Vec<bool>,
}

/// Beyond the paper: blobs of two fibres that only nearly touch, divided
/// along the grey-level valley between them (blobs shorter than L_min are
/// left as they are).
pub(super) fn divide_valleys(
    bin: &Binarised,
    lab: Labelling,
    region: Region,
    pp: &PixelParams,
    pool: Option<&rayon::ThreadPool>,
) -> Divided {
    let rule = valley::ValleyRule {
        level: bin.t as f64,
        background: bin.background,
        depth: pp.valley_depth,
        min_len: pp.valley_min,
        min_part: pp.l_min,
        pair_max: 2.0 * pp.l_max,
    };
    let (lab, region, split_from) = valley::split_blobs(&bin.grey, lab, region, &rule, pool);
    let divided = split_from.iter().map(Option::is_some).collect();
    Divided {
        lab,
        region,
        split_from,
        divided,
    }
}

/// A blob shorter than L_min that may be a piece of a fibre cut by a dim
/// stretch, for [`rescue_cut_pieces`].
pub(super) struct CutCandidate {
    /// The blob.
    blob: usize,
    /// Its Feret diameter (px).
    feret: f64,
    /// Its convex hull.
    hull: Vec<[f64; 2]>,
}

/// Stages 4–15 for the blobs: what trash removal and the inspection made of
/// them.
pub(super) struct Sorted {
    /// The inspected blobs, with their blob, in blob order.
    pub(super) found: Vec<(usize, Inspected)>,
    /// The pieces that may be parts of cut fibres.
    pub(super) cut_candidates: Vec<CutCandidate>,
}

/// The smallest Feret diameter (px) of a piece that may be a part of a
/// fibre cut by a dim stretch: two such pieces and the widest bridged gap
/// reach L_min. Infinite (no piece is) when tips are not bridged.
pub(super) fn rescue_min(pp: &PixelParams) -> f64 {
    if pp.tip_bridge > 0.0 {
        (pp.l_min - pp.tip_bridge) / 2.0
    } else {
        f64::INFINITY
    }
}

/// Stages 4–15, blob by blob (on `pool`'s threads if given), in blob
/// order: the trash test, and the inspection of every blob that survives
/// it.
pub(super) fn sort_blobs(
    ctx: &BlobContext,
    region: &Region,
    pool: Option<&rayon::ThreadPool>,
    sw: &mut Stopwatch,
) -> Sorted {
    let mut sorted = Sorted {
        found: Vec::new(),
        cut_candidates: Vec::new(),
    };
    for (b, outcome) in parallel::sort_blobs(ctx, region, rescue_min(ctx.pp), pool, sw) {
        match outcome {
            BlobOutcome::Trash => {}
            BlobOutcome::CutCandidate(feret, hull) => sorted.cut_candidates.push(CutCandidate {
                blob: b,
                feret,
                hull,
            }),
            BlobOutcome::Inspected(ins) => sorted.found.push((b, *ins)),
        }
    }
    sorted
}

/// Beyond the paper: the objects of the blobs that are another object's
/// bridged tips taken out of `found`; per blob, whether it is some object's
/// tip (part of that fibre). A piece that the hysteresis made as long as
/// L_min, but shorter at T, is inspected as an object of its own and may
/// also be the tip of a longer piece: it is then part of that fibre.
/// Pieces longer at T are settled first, of equal ones the later in blob
/// order (a tip is never longer at T than the piece it is bridged from, nor
/// as long and later), so a piece whose absorber is itself a tip stays.
pub(super) fn settle_bridged_tips(
    found: &mut Vec<(usize, Inspected)>,
    ctx: &BlobContext,
) -> Vec<bool> {
    let mut absorbed = vec![false; ctx.lab.blobs.len()];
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
        return absorbed;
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
    absorbed
}

/// Beyond the paper: a fibre cut by a dim stretch into pieces that are
/// each shorter than L_min is still a fibre when its bridged pieces
/// together reach L_min. The objects of such fibres, each found from one
/// of the `candidates` with its bridged pieces marked `absorbed`. Larger
/// pieces first, so that a fibre is found from its main piece, and every
/// piece belongs to one object at most.
///
/// A bridged piece may be an object of `found` itself: shorter than L_min
/// at T, the hysteresis grew it into the dim stretch past L_min (it is
/// never longer at T than the piece it is bridged from). It is then part
/// of this fibre, as [`settle_bridged_tips`] has it, and marked `absorbed`
/// too (the caller drops its object), not left beside its own fibre as a
/// neighbour too close to it. A found piece with tips of its own is left
/// as it is, and so is the candidate.
pub(super) fn rescue_cut_pieces(
    ctx: &BlobContext,
    mut candidates: Vec<CutCandidate>,
    absorbed: &mut [bool],
    found: &[(usize, Inspected)],
    sw: &mut Stopwatch,
) -> Vec<(usize, Inspected)> {
    let (lab, pp) = (ctx.lab, ctx.pp);
    // Per blob: `Some(whether it has tips)` for the objects found.
    let mut found_with_tips: Vec<Option<bool>> = vec![None; lab.blobs.len()];
    for (q, ins) in found {
        found_with_tips[*q] = Some(!ins.tips.is_empty());
    }
    let mut rescued = Vec::new();
    candidates.sort_by(|a, b| b.feret.total_cmp(&a.feret).then(a.blob.cmp(&b.blob)));
    for CutCandidate { blob: b, hull, .. } in candidates {
        if absorbed[b] || !could_bridge_to_l_min(lab, b, pp) {
            continue;
        }
        let mut ins = inspect(ctx, b, &hull, None, sw);
        if ins.tips.is_empty()
            || ins
                .tips
                .iter()
                .any(|&q| absorbed[q] || found_with_tips[q] == Some(true))
        {
            continue;
        }
        let mut pts = hull;
        for &q in &ins.tips {
            pts.extend(geometry::blob_hull(lab, q));
        }
        let feret = geometry::diameter(&geometry::convex_hull(pts)) + PIXEL_EXTENT;
        sw.lap(Stage::Trash);
        if feret < pp.l_min || feret > pp.l_max {
            continue;
        }
        absorbed[b] = true;
        for &q in &ins.tips {
            absorbed[q] = true;
        }
        // Without the joining every piece would be trash: say so (which
        // says more than that the tips were bridged).
        let note = why::cut_pieces_joined(ctx.params, 1 + ins.tips.len(), feret, &ins.gaps);
        if let Some(r) = ins.object.reason.as_mut() {
            r.notes.retain(|n| n.rule != NoteRule::TipBridged);
            r.notes.push(note);
        }
        rescued.push((b, ins));
    }
    rescued
}

/// Beyond the paper: the note of where the hysteresis made an object:
/// pieces at T (of at least a few pixels, noise aside) held together by the
/// lower level. Nothing without a hysteresis level below T.
pub(super) fn note_hysteresis(
    found: &mut [(usize, Inspected)],
    ctx: &BlobContext,
    bin: &Binarised,
    sw: &mut Stopwatch,
) {
    if bin.low >= bin.t {
        return;
    }
    for (b, ins) in found {
        let pieces = hysteresis::pieces_at(ctx.lab, &bin.grey, *b, bin.t, 4);
        if let (true, Some(r)) = (pieces.len() >= 2, ins.object.reason.as_mut()) {
            r.notes.push(why::held_below_threshold(
                ctx.params, bin.t, bin.low, &pieces,
            ));
        }
    }
    sw.lap(Stage::Label);
}

/// Beyond the paper: the note of the division along a valley on every
/// object of a divided part, with the valley's evidence.
pub(super) fn note_valley_splits(
    found: &mut [(usize, Inspected)],
    split_from: &[Option<SplitOrigin>],
    params: &AnalysisParams,
) {
    for (b, ins) in found {
        if let (Some(from), Some(r)) = (&split_from[*b], ins.object.reason.as_mut()) {
            r.notes
                .push(why::valley_split(params, from.length, &from.valleys));
        }
    }
}

/// The inspected blobs' objects numbered in blob order (the paper's step 1),
/// the neighbour of every `too_close` one named: the object its blob (or
/// bridged tip) belongs to, the ring, or trash.
pub(super) fn number_objects(
    found: Vec<(usize, Inspected)>,
    region: &Region,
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
        Region::Ring { blob, .. } => Some(*blob),
        Region::Frame { .. } => None,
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
pub(super) fn sampled_histogram_on(
    img: &GrayImage,
    pool: Option<&rayon::ThreadPool>,
) -> [u32; 256] {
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
