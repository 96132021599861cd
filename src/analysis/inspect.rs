//! The inspection of one blob that survived trash removal, as the list of
//! per-blob passes [`inspect`] runs in order (numbered by the stages of the
//! analysis, as in its module's header):
//!
//! - 5–7, [`skeletonise`]: closing, in a window of the blob padded for the
//!   disc and the thinning; thinning to a one-pixel skeleton; pruning of
//!   spurs shorter than λ;
//! - 8, [`shape_test`]: too long, a branch point or a closed loop (overlap);
//! - 9, [`order_and_smooth`]: the centreline, the skeleton ordered from one
//!   end and smoothed;
//! - 10, [`coarse_width`]: the coarse width, from the distance transform;
//! - 11, [`refine`]: the sub-pixel centreline (intensity centroid) extended
//!   to the tips, bridging dim stretches to cut-off tips (beyond the paper,
//!   `tips.rs`);
//! - 12, [`half_max_width`]: the half-maximum width and the double-width
//!   (overlap) test;
//! - 13, [`measure`]: length, curl and width, and then the fibre's
//!   morphology ([`super::morphology`]: curl index, kinks, the width's
//!   spread), timed as a stage of its own;
//! - 14, [`clearance`]: the d_min test;
//! - 15, [`grasp_search`]: the paper's steps 2–4; then, beyond the paper,
//!   [`note_tip_bridged`]: whether the bridged tips spared the fibre
//!   `too_close`.
//!
//! A pass that can decide the blob's status gives the reason; the blob
//! leaves the list with it ([`Verdict`]) as soon as one does, and
//! [`Findings::decide`] makes the object from what the passes before found.
//! A part of a blob divided along a valley holds back the reasons of its
//! shape and width until its clearance is known ([`HeldBack`]).

use super::context::BlobContext;
use super::geometry::{self, PIXEL_EXTENT};
use super::grasp::{self, GraspSearch};
use super::polyline::Polyline;
use super::prune::SkeletonShape;
use super::sample::bilinear;
use super::stopwatch::{Stage, Stopwatch};
use super::width_basis::WidthCheck;
use super::{
    centreline, clearance, clearance_edge, closing, morphology, prune, skeleton, why, width,
};
use crate::contract::{FibreObject, Grasp, Morphology, Reason, Status};
use crate::geom::dist;
use crate::stats::median;

mod tips;

use tips::{extend_tips, Tips};

/// What a pass that decides a blob's status decided: the reason (whose rule
/// gives the status), and what the whole image's passes need of the blob.
struct Verdict {
    /// The reason for the status.
    reason: Reason,
    /// The grasp, when graspable.
    grasp: Option<Grasp>,
    /// The fibre's tips bridged across dim stretches, so far.
    tips: Tips,
    /// For `too_close`: the nearest other blob.
    neighbour: Option<usize>,
}

impl Verdict {
    /// The verdict of `reason` alone, before any tips are known.
    fn of(reason: Reason) -> Verdict {
        Verdict {
            reason,
            grasp: None,
            tips: Tips::default(),
            neighbour: None,
        }
    }

    /// The verdict of `reason`, with the bridged `tips`.
    fn with_tips(reason: Reason, tips: Tips) -> Verdict {
        Verdict {
            tips,
            ..Verdict::of(reason)
        }
    }
}

/// The reasons of a divided part's shape and width, held back until its
/// clearance is known: it lies beside the part it was divided from, whose
/// nearness is what decides it, and the cut's ragged edge and the
/// neighbour's light beyond it can mislead the shape and the width. For
/// any other blob nothing is held back.
struct HeldBack {
    /// Whether the blob's reasons wait for its clearance.
    divided: bool,
    /// The first reason held back.
    reason: Option<Reason>,
}

impl HeldBack {
    /// The reason that decides the blob now: `reason` for a blob that is
    /// not divided; `None` for a divided part, which keeps the first reason
    /// held back.
    fn or_decide(&mut self, reason: Option<Reason>) -> Option<Reason> {
        if self.divided {
            self.reason = self.reason.take().or(reason);
            None
        } else {
            reason
        }
    }
}

/// The pruned skeleton of a blob (stages 5–7), in its closing window.
struct Skeleton {
    /// The closed blob, in its padded window: the skeleton's coordinates.
    closed: Window,
    /// The skeleton's buffer, in the window.
    skel: Vec<u8>,
    /// The skeleton's pixels' indices in the window.
    pts: Vec<usize>,
    /// Its ends, branch points and loop, for the overlap test.
    shape: SkeletonShape,
}

/// The centreline of a blob's skeleton (stage 9).
struct Centreline {
    /// The skeleton's points ordered from one end to the other.
    chain: Vec<[f64; 2]>,
    /// Those points smoothed.
    smoothed: Polyline,
}

/// A blob's pixels in a padded window of its bounding box.
struct Window {
    /// Image x of the buffer's pixel (0, 0), to map buffer indices back
    /// to the image.
    ox: i64,
    /// Image y of the buffer's pixel (0, 0).
    oy: i64,
    /// Width of the buffer (px), its row stride.
    w: usize,
    /// Height of the buffer (px), for the distance transform's bounds.
    h: usize,
    /// The pixels, row by row: non-zero for foreground.
    buf: Vec<u8>,
}

impl Window {
    /// The image coordinates of buffer index `i`.
    fn to_image(&self, i: usize) -> [f64; 2] {
        [
            (i % self.w) as f64 + self.ox as f64,
            (i / self.w) as f64 + self.oy as f64,
        ]
    }

    /// The image pixel of buffer index `i`.
    fn pixel(&self, i: usize) -> [u32; 2] {
        let p = self.to_image(i);
        [p[0] as u32, p[1] as u32]
    }

    /// The image pixels of buffer indices `pts`, in buffer (scan) order.
    fn pixels_in_scan_order(&self, pts: &[usize]) -> Vec<[u32; 2]> {
        let mut v: Vec<usize> = pts.to_vec();
        v.sort_unstable();
        v.iter().map(|&i| self.pixel(i)).collect()
    }
}

/// Stage 10's coarse width of a fibre, and what the later stages need of it.
struct CoarseWidth {
    /// The distance-transform width at every centreline point: the local
    /// width of the outline for F_max.
    profile: Vec<f64>,
    /// The median width away from the ends (px): the centroid's reach, the
    /// tips' search and the cap of the outline.
    width_px: f64,
    /// Centreline points left out at either end, where the profile tapers;
    /// the half-maximum widths leave as many out.
    skip: usize,
    /// Arc length between centreline points (px), for the double-width
    /// test's stretch lengths.
    spacing: f64,
}

/// What the inspection has found of a blob so far. It becomes an object
/// only with the reason that decides its status ([`Findings::decide`]),
/// whose rule gives the status: so no pass can give a status without its
/// reason, or a reason of another status.
struct Findings {
    /// The blob's bounding box, for the object.
    bbox: [u32; 4],
    /// The blob's area, for the object.
    area: u32,
    /// The pruned skeleton's pixels (ordered for single fibres).
    skeleton_px: Vec<[u32; 2]>,
    /// L(n) in µm, once measured.
    length_um: Option<f64>,
    /// The extended centreline (px) L(n) is measured along, tip to tip,
    /// once measured: what the annotation page suggests.
    centreline_px: Option<Vec<[f64; 2]>>,
    /// The curl, once measured.
    curl: Option<f64>,
    /// The clearance in µm, once measured.
    clearance_um: Option<f64>,
    /// The half-maximum width in µm, once measured.
    width_um: Option<f64>,
    /// The analysts' morphology (curl index, kinks, widths), once measured.
    morphology: Option<Morphology>,
    /// Stage 12's width profile, for the width rules judged against the
    /// frame's reference once every blob is inspected (`frame_widths.rs`).
    width: Option<WidthCheck>,
}

impl Findings {
    /// The object with the status of the verdict's rule and its reason;
    /// the measurements only for single fibres, the grasp only if
    /// graspable; with what the whole image's passes need of it.
    fn decide(self, verdict: Verdict) -> Inspected {
        let Verdict {
            reason,
            grasp,
            tips,
            neighbour,
        } = verdict;
        let mut obj = FibreObject::decided(0, reason, self.bbox, self.area, self.skeleton_px);
        let single = obj.status.is_single_fibre();
        if single {
            obj.length_um = self.length_um;
            obj.curl = self.curl;
            obj.clearance_um = self.clearance_um;
            obj.width_um = self.width_um;
            obj.morphology = self.morphology;
        }
        if obj.status == Status::Graspable {
            obj.grasp = grasp;
        }
        Inspected {
            object: obj,
            centreline_px: self.centreline_px.filter(|_| single),
            tips: tips.blobs,
            gaps: tips.gaps,
            neighbour,
            width: self.width,
        }
    }
}

/// One blob's inspection: its object and what the whole image's pass needs
/// to finish it.
pub(super) struct Inspected {
    /// The object (its `id` set later).
    pub(super) object: FibreObject,
    /// For a single fibre, the extended centreline (px) its `length_um` is
    /// measured along, tip to tip; kept beside the object, out of the
    /// result's document ([`super::analyze_with_centrelines`]).
    pub(super) centreline_px: Option<Vec<[f64; 2]>>,
    /// The blobs that are its tips, cut off by a dim stretch (part of it).
    pub(super) tips: Vec<usize>,
    /// The ends of each bridged dim stretch, for the notes.
    pub(super) gaps: Vec<[[f64; 2]; 2]>,
    /// For `too_close`: the nearest other blob, named once ids are known.
    pub(super) neighbour: Option<usize>,
    /// The width profile, for the width rules (`frame_widths.rs`); `None`
    /// for a blob decided before stage 12 (by its shape or length).
    pub(super) width: Option<WidthCheck>,
}

/// Stages 5–15 (see the module's header) for one blob that survived
/// trash removal: its object, and the blobs that are its tips cut off by
/// a dim stretch (part of this fibre). `too_long` is the Feret diameter
/// (px) when it is above L_max.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
pub(super) fn inspect(
    ctx: &BlobContext,
    b: usize,
    hull: &[[f64; 2]],
    too_long: Option<f64>,
    sw: &mut Stopwatch,
) -> Inspected {
    let blob = &ctx.lab.blobs[b];
    let mut found = Findings {
        bbox: blob.bbox,
        area: blob.area,
        skeleton_px: Vec::new(),
        length_um: None,
        centreline_px: None,
        curl: None,
        clearance_um: None,
        width_um: None,
        morphology: None,
        width: None,
    };
    let verdict = passes(ctx, b, hull, too_long, &mut found, sw);
    found.decide(verdict)
}

/// The per-blob passes in order, each adding to `found`, until one
/// decides the blob's status.
fn passes(
    ctx: &BlobContext,
    b: usize,
    hull: &[[f64; 2]],
    too_long: Option<f64>,
    found: &mut Findings,
    sw: &mut Stopwatch,
) -> Verdict {
    let pp = ctx.pp;
    let mut held = HeldBack {
        divided: ctx.divided.get(b).copied().unwrap_or(false) && too_long.is_none(),
        reason: None,
    };
    // 5–7. Closing, thinning, pruning.
    let sk = skeletonise(ctx, b, sw);

    // 8. The overlap test on the skeleton's shape (or too long).
    if let Some(reason) = held.or_decide(shape_test(ctx, &sk, too_long, hull)) {
        found.skeleton_px = sk.closed.pixels_in_scan_order(&sk.pts);
        return Verdict::of(reason);
    }

    // 9. The ordered, smoothed centreline.
    let Some((skeleton_px, centre)) = order_and_smooth(&sk) else {
        // Nothing left of the skeleton: too short to search.
        return Verdict::of(why::length_under_minimum(ctx.params, 0.0));
    };
    found.skeleton_px = skeleton_px;
    sw.lap(Stage::Centreline);

    // 10. The distance-transform width profile: a coarse width for the
    // centroid's reach, the tips and the outline.
    let coarse = coarse_width(&sk.closed, &centre.smoothed);
    sw.lap(Stage::Width);

    // 11. Sub-pixel: the intensity centroid across the fibre, smoothed
    // again, and extended to the tips.
    let (refined, smoothed, line, tips) = refine(ctx, b, &centre, coarse.width_px);
    sw.lap(Stage::Centreline);

    // 12. The half-maximum width across the refined centreline, kept for
    // the width rules, which judge it against the frame's reference once
    // every blob is measured (`frame_widths.rs`): two fibres side by side
    // are then not a single fibre after all, whatever is decided below.
    let (width_hm, widths, check) = half_max_width(ctx, &smoothed, &coarse);
    // The tips' half maximum lies inside a round tip's apex by what the
    // fibre's own width and blur give (`tip_shift.rs`): moved out by it.
    let sigma = check.blur_px.unwrap_or(pp.blur);
    let bar = super::blur::bar_width(width_hm, sigma, 0.0);
    let shift = super::tip_shift::round_tip_shift(bar, sigma);
    let line = centreline::extend(&line, [shift, shift]);
    sw.lap(Stage::Width);

    // 13. Length, curl and width, and the morphology.
    let f_max = measure(ctx, found, &smoothed, &coarse, &line, hull, width_hm);
    found.width = Some(check);
    sw.lap(Stage::Clearance);
    found.morphology = Some(morphology::morphology(&morphology::FibreMeasures {
        centreline_px: &refined,
        contour_px: line.length(),
        f_max_px: f_max,
        widths_px: &widths,
        um_per_px: ctx.um(1.0),
    }));
    sw.lap(Stage::Morphology);

    // 14. Clearance, from the skeleton and the tips.
    let near = clearance(ctx, b, &centre.chain, &line, &tips.blobs);
    found.clearance_um = Some(ctx.um(near.distance));
    sw.lap(Stage::Clearance);
    if super::doubt::too_near(near.distance, pp.d_min, super::doubt::EDGE_PX) {
        if let (Some(from), Some(to)) = (near.from, near.to) {
            let reason = why::clearance_under_d_min(ctx.params, near.distance, from, to, None);
            if held.divided {
                // A divided part's nearness decides it before its width.
                if let Some(c) = found.width.as_mut() {
                    c.decides = false;
                }
            }
            return Verdict {
                neighbour: near.blob,
                ..Verdict::with_tips(reason, tips)
            };
        }
    }
    if let Some(reason) = held.reason {
        // A reason of the shape, held back: it comes before the width's.
        if let Some(c) = found.width.as_mut() {
            c.decides = false;
        }
        return Verdict::with_tips(reason, tips);
    }

    // 15. The grasp search (the paper's steps 2–4).
    let (mut reason, grasp) = grasp_search(ctx, &line);
    sw.lap(Stage::Grasp);
    note_tip_bridged(ctx, &mut reason, b, &centre.chain, &tips);
    Verdict {
        grasp,
        ..Verdict::with_tips(reason, tips)
    }
}

/// Stages 5–7: blob `b` closed ([`close`]), thinned
/// ([`thin`]) and pruned ([`prune_skeleton`]).
fn skeletonise(ctx: &BlobContext, b: usize, sw: &mut Stopwatch) -> Skeleton {
    let (closed, closed_runs) = close(ctx, b);
    sw.lap(Stage::Closing);
    let (mut skel, mut pts) = thin(&closed, &closed_runs);
    sw.lap(Stage::Skeleton);
    let shape = prune_skeleton(&mut skel, &closed, &mut pts, ctx.pp);
    sw.lap(Stage::Prune);
    Skeleton {
        closed,
        skel,
        pts,
        shape,
    }
}

/// Stage 8: the reason the blob is not one fibre by its shape: its
/// Feret diameter `too_long` (px) above L_max, a branch point of its
/// skeleton, or a closed loop; `None` when it may be one.
fn shape_test(
    ctx: &BlobContext,
    sk: &Skeleton,
    too_long: Option<f64>,
    hull: &[[f64; 2]],
) -> Option<Reason> {
    if let Some(feret) = too_long {
        Some(why::feret_over_l_max(ctx.params, feret, feret_ends(hull)))
    } else if !sk.shape.branches.is_empty() {
        let at: Vec<[f64; 2]> = sk
            .shape
            .branches
            .iter()
            .map(|&i| sk.closed.to_image(i))
            .collect();
        Some(why::branch_point(ctx.params, &at))
    } else if sk.shape.closed_loop {
        Some(why::closed_loop(ctx.params, sk.pts.len()))
    } else {
        None
    }
}

/// Stage 15: the grasp search on the extended centreline `line`: the
/// reason (graspable, too short, or no grasp points with the
/// shortfall) and the grasp when found.
fn grasp_search(ctx: &BlobContext, line: &Polyline) -> (Reason, Option<Grasp>) {
    match grasp::search(line, &ctx.rules) {
        GraspSearch::TooShort => (why::length_under_minimum(ctx.params, line.length()), None),
        GraspSearch::NoGraspPoints => {
            let s = grasp::shortfall(line, &ctx.rules);
            (why::no_grasp_points(ctx.params, &s), None)
        }
        GraspSearch::Found(g) => {
            let m = grasp::pair_margins(line, &ctx.rules, &g);
            let grasp = Grasp {
                points_px: g.points,
                span_um: ctx.um(g.span),
                axis_deg: g.axis_deg,
                points_stage_um: None,
                table_rotation_deg: None,
            };
            (why::graspable(ctx.params, &m, g.points), Some(grasp))
        }
    }
}

/// Beyond the paper: the note that the bridging of dim stretches to the
/// fibre's `tips` spared blob `b` (its skeleton `chain`) `too_close`,
/// when a tip would be its nearest neighbour within d_min.
fn note_tip_bridged(
    ctx: &BlobContext,
    reason: &mut Reason,
    b: usize,
    chain: &[[f64; 2]],
    tips: &Tips,
) {
    if tips.blobs.is_empty() {
        return;
    }
    let pp = ctx.pp;
    let alone = clearance::nearest_other(ctx.lab, &[b], chain, pp.clearance_search);
    if alone.distance < pp.d_min && alone.blob.is_some_and(|q| tips.blobs.contains(&q)) {
        reason
            .notes
            .push(why::tip_bridged(ctx.params, alone.distance, &tips.gaps));
    }
}

/// Stage 5: blob `b` closed with the disc, in a window of its bounding
/// box padded for the disc and the thinning; the closed pixels as the
/// window's buffer and as runs.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn close(ctx: &BlobContext, b: usize) -> (Window, closing::RowRuns) {
    let blob = &ctx.lab.blobs[b];
    let pp = ctx.pp;
    let pad = pp.closing_radius as i64 + 2;
    let [x0, y0, x1, y1] = blob.bbox;
    let (ox, oy) = (x0 as i64 - pad, y0 as i64 - pad);
    let w = (x1 - x0) as usize + 1 + 2 * pad as usize;
    let h = (y1 - y0) as usize + 1 + 2 * pad as usize;
    // On the blob's runs, so the cost follows the blob, not its window.
    let runs = closing::RowRuns::from_row_runs(
        w,
        h,
        ctx.lab.blob_runs(b).map(|r| {
            let (a, z) = ((r.x0 as i64 - ox) as u32, (r.x1 as i64 - ox) as u32);
            ((r.y as i64 - oy) as usize, [a, z])
        }),
    );
    let closed_runs = closing::close_runs(&runs, pp.closing_radius);
    let closed = Window {
        ox,
        oy,
        w,
        h,
        buf: closed_runs.to_buffer(),
    };
    (closed, closed_runs)
}

/// Stage 11: the centreline moved to the intensity centroid across the
/// fibre (those points, for the kinks, which smoothing would round) and
/// smoothed again, and that centreline extended to the tips (`tips.rs`),
/// with the blobs of bridged tips.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn refine(
    ctx: &BlobContext,
    b: usize,
    centre: &Centreline,
    width_px: f64,
) -> (Vec<[f64; 2]>, Polyline, Polyline, Tips) {
    let (smoothed, chain) = (&centre.smoothed, &centre.chain[..]);
    let sample = |p: [f64; 2]| bilinear(ctx.grey, p);
    let refined = centreline::refine_by_centroid(smoothed.points(), sample, width_px / 2.0 + 2.0);
    let smoothed = Polyline::new(centreline::smooth(&refined, centreline::SMOOTHING_SIGMA));
    let (line, tips) = extend_tips(ctx, b, &smoothed, chain, width_px);
    (refined, smoothed, line, tips)
}

/// Stage 12: the median half-maximum width across the refined
/// centreline (its tapering ends left out), the widths it is the median
/// of (for the morphology), and the profile the width rules judge once the
/// frame's reference is known, with the blur of the profiles across the
/// fibre.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn half_max_width(
    ctx: &BlobContext,
    smoothed: &Polyline,
    coarse: &CoarseWidth,
) -> (f64, Vec<f64>, WidthCheck) {
    let pp = ctx.pp;
    let width_px = coarse.width_px;
    let sample = |p: [f64; 2]| bilinear(ctx.grey, p);
    let (peak_reach, reach) = (width_px / 2.0 + 1.5, 2.0 * width_px + 4.0);
    let (edges, peaks) = width::half_max_edges(
        smoothed.points(),
        sample,
        ctx.background,
        ctx.level,
        peak_reach,
        reach,
    );
    let hm: Vec<f64> = edges.iter().map(|[l, r]| r - l).collect();
    let trim = coarse.skip.min(hm.len() / 4);
    let edge_step = super::edge_step::edge_step(
        smoothed.points(),
        &edges,
        &peaks,
        [trim, hm.len() - trim],
        &super::edge_step::EdgeStepRule {
            sigmas: pp.edge_step_sigmas,
            spacing: coarse.spacing,
            background: ctx.background,
        },
    );
    let core = &hm[trim..hm.len() - trim];
    let width_hm = median(core).unwrap_or(width_px);
    let widths = core.to_vec();
    // Where the hysteresis holds the fibre through a stretch below T,
    // that stretch is a twist, not where one of two fibres ends (the
    // other would be bright): its width takes the median's, so that the
    // double-width test neither sees a step nor a narrow stretch there.
    let mut core = core.to_vec();
    if pp.hysteresis_low < 1.0 {
        for (w, &peak) in core.iter_mut().zip(&peaks[trim..peaks.len() - trim]) {
            if peak < ctx.level {
                *w = width_hm;
            }
        }
    }
    let blur_px = fibre_blur(ctx, smoothed, trim, peak_reach, reach);
    let check = WidthCheck {
        core,
        peaks: peaks[trim..peaks.len() - trim].to_vec(),
        ends: [
            hm[..trim]
                .iter()
                .copied()
                .zip(peaks[..trim].iter().copied())
                .collect(),
            hm[hm.len() - trim..]
                .iter()
                .copied()
                .zip(peaks[peaks.len() - trim..].iter().copied())
                .collect(),
        ],
        spacing: coarse.spacing,
        trim,
        line: smoothed.clone(),
        width_px: width_hm,
        blur_px,
        edge_step,
        decides: true,
    };
    (width_hm, widths, check)
}

/// Profiles across the fibre read for its blur: one every this many
/// centreline points of its core.
const BLUR_EVERY: usize = 4;
/// ... and at least this many of them with clean edges for a blur of the
/// fibre's own.
const BLUR_MIN_PROFILES: usize = 8;

/// The fibre's blur σ (px): the median over profiles across its core
/// (every [`BLUR_EVERY`] points, those with clean edges and a peak at T or
/// above), `None` with fewer than [`BLUR_MIN_PROFILES`].
fn fibre_blur(
    ctx: &BlobContext,
    smoothed: &Polyline,
    trim: usize,
    peak_reach: f64,
    reach: f64,
) -> Option<f64> {
    let pts = smoothed.points();
    let n = pts.len();
    if n < 2 * trim + 1 {
        return None;
    }
    let sample = |p: [f64; 2]| bilinear(ctx.grey, p);
    let contrast = (ctx.level - ctx.background).max(1.0);
    let mut sigmas = Vec::new();
    for i in (trim..n - trim).step_by(BLUR_EVERY) {
        let (a, b) = (
            pts[i.saturating_sub(width::NORMAL_SPAN)],
            pts[(i + width::NORMAL_SPAN).min(n - 1)],
        );
        let l = dist(a, b);
        if l <= 0.0 {
            continue;
        }
        let nrm = [-(b[1] - a[1]) / l, (b[0] - a[0]) / l];
        if let Some((fwhm, rise)) = super::blur::edge_profile(
            pts[i],
            nrm,
            sample,
            ctx.background,
            contrast,
            peak_reach,
            reach,
        ) {
            sigmas.extend(super::blur::sigma_of_profile(fwhm, rise));
        }
    }
    (sigmas.len() >= BLUR_MIN_PROFILES)
        .then(|| median(&sigmas))
        .flatten()
}

/// Stage 13: the fibre's length L(n) (of the extended centreline
/// `line`), curl and half-maximum width `width_hm` into `obj`; F_max
/// (px), for the morphology.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn measure(
    ctx: &BlobContext,
    obj: &mut Findings,
    smoothed: &Polyline,
    coarse: &CoarseWidth,
    line: &Polyline,
    hull: &[[f64; 2]],
    width_hm: f64,
) -> f64 {
    let length = line.length();
    let f_max = outline_f_max(smoothed, &coarse.profile, coarse.width_px, line)
        .unwrap_or_else(|| geometry::min_area_rect(hull).long + PIXEL_EXTENT);
    obj.length_um = Some(ctx.um(length));
    obj.centreline_px = Some(line.points().to_vec());
    // Curl is non-negative by definition (F_max ≤ L(n)); the outline's
    // rectangle can come out a hair longer than the centreline of a
    // straight fibre.
    obj.curl = Some(if f_max > 0.0 {
        (length / f_max - 1.0).max(0.0)
    } else {
        0.0
    });
    obj.width_um = Some(ctx.um(width_hm));
    f_max
}

/// Stage 14: the clearance (px) of blob `b` and its bridged `tips`,
/// measured from the skeleton `chain` and the ends of `line`, with the
/// nearest other blob.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn clearance(
    ctx: &BlobContext,
    b: usize,
    chain: &[[f64; 2]],
    line: &Polyline,
    tips: &[usize],
) -> clearance::Nearest {
    let length = line.length();
    let mut probe = chain.to_vec();
    probe.push(line.point_at(0.0));
    probe.push(line.point_at(length));
    // The fibre's own tips beyond a dim stretch are no neighbours.
    if !tips.is_empty() {
        probe.extend_from_slice(line.points());
    }
    let mut own = vec![b];
    own.extend_from_slice(tips);
    let pixel = clearance::nearest_other(ctx.lab, &own, &probe, ctx.pp.clearance_search);
    // To sub-pixel: from the centreline to the other object's edge.
    let img = clearance_edge::EdgeImage {
        grey: ctx.grey,
        background: ctx.background,
    };
    let pts = clearance_edge::sample_line(line);
    clearance_edge::refine(ctx.lab, &img, &own, &pts, pixel, ctx.pp.clearance_search)
}

/// The two hull vertices farthest apart: the ends of the Feret diameter, the
/// evidence of `too_long` (only for those, so by all pairs).
fn feret_ends(hull: &[[f64; 2]]) -> [[f64; 2]; 2] {
    let mut best = (0.0, [[0.0; 2]; 2]);
    for (i, &a) in hull.iter().enumerate() {
        for &b in &hull[i + 1..] {
            let d = dist(a, b);
            if d > best.0 {
                best = (d, [a, b]);
            }
        }
    }
    if best.0 == 0.0 {
        if let Some(&a) = hull.first() {
            return [a, a];
        }
    }
    best.1
}

/// Stage 6: the closed blob thinned to a one-pixel skeleton: the skeleton's
/// buffer (in the window) and its pixels' indices.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn thin(closed: &Window, closed_runs: &closing::RowRuns) -> (Vec<u8>, Vec<usize>) {
    let mut skel = closed.buf.clone();
    let mut pts: Vec<usize> = closed_runs.indices();
    skeleton::thin_points(&mut skel, closed.w, &mut pts);
    (skel, pts)
}

/// Stage 7: spurs shorter than λ pruned from the skeleton (in place), or
/// beyond the paper shorter than `spur_width_ratio` times the fibre's
/// width where they join it (the distance-transform width of the closed
/// blob `closed` there), and what is left classified (ends, branch points,
/// loop) for stage 8's overlap test.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn prune_skeleton(
    skel: &mut [u8],
    closed: &Window,
    pts: &mut Vec<usize>,
    pp: &crate::analysis::params::PixelParams,
) -> prune::SkeletonShape {
    let w = closed.w;
    let width_at = |i: usize| {
        let c = [(i % w) as f64, (i / w) as f64];
        (2.0 * width::distance_to_background(&closed.buf, w, closed.h, c) - 1.0).max(0.0)
    };
    prune::prune_relative(skel, w, pts, pp.lambda, pp.spur_width_ratio, &width_at);
    prune::shape(skel, w, pts)
}

/// Stage 9: the skeleton ordered from an end (the first, or any pixel of
/// a skeleton without ends) to the other end, as image pixels and as
/// points, and those points smoothed; `None` when nothing is left of the
/// skeleton.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn order_and_smooth(sk: &Skeleton) -> Option<(Vec<[u32; 2]>, Centreline)> {
    let start = sk
        .shape
        .ends
        .iter()
        .copied()
        .min()
        .or(sk.pts.first().copied())?;
    let closed = &sk.closed;
    let order = centreline::order_path(&sk.skel, closed.w, start);
    let skeleton_px = order.iter().map(|&i| closed.pixel(i)).collect();
    let chain: Vec<[f64; 2]> = order.iter().map(|&i| closed.to_image(i)).collect();
    let smoothed = Polyline::new(centreline::smooth(&chain, centreline::SMOOTHING_SIGMA));
    Some((skeleton_px, Centreline { chain, smoothed }))
}

/// Stage 10: the distance-transform width profile along the smoothed
/// centreline, and the coarse width: its median away from the tapering ends.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn coarse_width(closed: &Window, smoothed: &Polyline) -> CoarseWidth {
    let local: Vec<[f64; 2]> = smoothed
        .points()
        .iter()
        .map(|p| [p[0] - closed.ox as f64, p[1] - closed.oy as f64])
        .collect();
    let profile = width::width_profile(&closed.buf, closed.w, closed.h, &local);
    let med = median(&profile).unwrap_or(1.0);
    let spacing = if local.len() > 1 {
        smoothed.length() / (local.len() - 1) as f64
    } else {
        1.0
    };
    // The profile tapers near the skeleton's ends: leave one width out.
    let skip = ((med / spacing).ceil() as usize).min(profile.len() / 4);
    let width_px = median(&profile[skip..profile.len() - skip]).unwrap_or(med);
    CoarseWidth {
        profile,
        width_px,
        skip,
        spacing,
    }
}

/// F_max, the long side of the blob's minimum-area rectangle, measured on
/// the fibre's sub-pixel outline rather than on pixel centres: the smoothed
/// centreline offset on both sides by the local half-width (capped at the
/// median, so that a pixel-quantised spike does not widen it), closed by the
/// two tips. On pixel centres the rectangle is up to a pixel off depending
/// on where the tips fall in their pixels, which is 0.005 of curl on a 2 mm
/// fibre; the outline has no such quantisation.
fn outline_f_max(
    smoothed: &Polyline,
    profile: &[f64],
    width_px: f64,
    line: &Polyline,
) -> Option<f64> {
    let pts = smoothed.points();
    if pts.len() < 2 || profile.len() != pts.len() {
        return None;
    }
    let n = pts.len();
    let mut outline = Vec::with_capacity(2 * n + 2);
    for i in 0..n {
        let (a, b) = (pts[i.saturating_sub(1)], pts[(i + 1).min(n - 1)]);
        let l = dist(a, b);
        if l <= 0.0 {
            continue;
        }
        let hw = profile[i].min(width_px) / 2.0;
        let (nx, ny) = (-(b[1] - a[1]) / l * hw, (b[0] - a[0]) / l * hw);
        outline.push([pts[i][0] + nx, pts[i][1] + ny]);
        outline.push([pts[i][0] - nx, pts[i][1] - ny]);
    }
    outline.push(line.point_at(0.0));
    outline.push(line.point_at(line.length()));
    let hull = geometry::convex_hull(outline);
    Some(geometry::min_area_rect(&hull).long)
}

#[cfg(test)]
mod tests;
