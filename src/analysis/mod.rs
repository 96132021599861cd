//! The paper's fibre detection and inspection, as a pure library: an image in,
//! an [`AnalysisResult`] out. Nothing here knows of cameras or sockets, nor of
//! threads but an [`Analyzer`]'s own pool for the blobs. What it is asked
//! to do is [`params`]: the paper's parameters in µm and degrees, as the
//! configuration's `[analysis]` table writes them.
//!
//! One module per stage, each a pure function over image buffers:
//! [`threshold`] → [`label`] → [`ring`] → [`valley`] (blobs of two fibres
//! that only nearly touch divided) → trash removal by [`geometry`]'s
//! Feret diameter (with a second look at pieces of fibres cut by a dim
//! stretch) → [`closing`] → [`skeleton`] → [`prune`] (and the overlap
//! test) → [`centreline`] → [`width`] → [`clearance`] → [`grasp`]; a
//! single fibre's [`morphology`] (curl, kinks, widths) is measured with its
//! length; the width rules are judged after every blob, against the
//! frame's own single fibre ([`reference_width`], [`blur`], `frame_widths.rs`,
//! and [`stretch_widths`] for a frame of clusters), a twist or a fibre's own
//! wandering width told from a pair's end ([`width_shape`]), a thin pair's
//! end by its brightness stepping with its width ([`pair_end`]), a
//! partner's end along any fibre by one edge stepping while the other goes
//! straight on ([`edge_step`]).
//! A clearance within its measurement's uncertainty of d_min does not pass
//! ([`doubt`]); the tips' half maximum is moved out to a round tip's apex
//! ([`tip_shift`]).
//! After labelling, every stage works on one blob's bounding box (grown by a
//! small pad), never on the whole image again. `row_mask.rs` reads rows 64
//! pixels at a time for the labelling.
//!
//! [`analyze`] runs the analysis as a list of passes in order, each a
//! function with a typed result:
//!
//! - on the whole image (`image_passes.rs`): stage 1, binarisation, on the
//!   flattened background; stage 2, labelling, grown down to the hysteresis
//!   level; stage 3, the ring and the region of interest; then, beyond the
//!   paper, the division of blobs along their valleys;
//! - blob by blob (`parallel.rs`, on one thread or several: the same
//!   result): stage 4, trash removal by the Feret diameter, and stages 5–15
//!   of every blob that survives it (`inspect.rs`, which lists them);
//! - after the blobs, what depends on more than one of them: the settling
//!   of bridged tips, the second look at pieces of cut fibres, the
//!   hysteresis and valley notes (all beyond the paper), and the numbering
//!   of the objects.
//!
//! The pass that decides an object's status gives the reason for it, with
//! the evidence (`why.rs` words it); the status is the reason's rule's.
//! Stage timings are charged to a `stopwatch::Stage` each, the result's
//! `timing_ms.stages`.

use std::time::Instant;

use image::GrayImage;

use crate::contract::{AnalysisResult, Ring, Timing, SCHEMA};
use params::AnalysisParams;

pub mod background;
pub mod blur;
pub mod centreline;
pub mod clearance;
pub mod clearance_edge;
pub mod closing;
mod context;
pub mod doubt;
pub mod edge_step;
pub mod foreground;
mod frame_widths;
pub mod geometry;
pub mod grasp;
pub mod hysteresis;
mod image_passes;
mod inspect;
pub mod label;
pub mod morphology;
pub mod noise_threshold;
pub mod pair_end;
mod parallel;
pub mod params;
pub mod polyline;
pub mod prune;
pub mod reference_width;
pub mod ring;
mod row_mask;
pub mod sample;
pub mod skeleton;
mod stopwatch;
pub mod stretch_widths;
pub mod threshold;
pub mod tip_shift;
pub mod valley;
mod why;
pub mod width;
mod width_basis;
pub mod width_shape;

use context::BlobContext;
use grasp::GraspRules;
use image_passes as pass;
use stopwatch::{Stage, Stopwatch};

/// Analyses one grey image with validated parameters, on the calling thread
/// ([`Analyzer`] gives the same result on several).
pub fn analyze(image: &GrayImage, params: &AnalysisParams) -> AnalysisResult {
    analyze_on(image, params, None, false).result
}

/// Every object's centreline (px) by object id, beside an analysis' result:
/// for a single fibre (an object with a `length_um`) the extended
/// centreline tip to tip that `length_um` is the length of; `None` for the
/// others.
pub type Centrelines = Vec<Option<Vec<[f64; 2]>>>;

/// [`analyze`], with every single fibre's centreline beside the result, for
/// a caller that shows the fibres as the analysis measured them (the
/// annotation page's suggestions). The centrelines stay out of the result's
/// document, whose size the bench and the live page rely on.
///
/// ```
/// use fibregrasp::analysis::{analyze, analyze_with_centrelines};
/// let image = image::GrayImage::new(64, 48);
/// let params = Default::default();
/// let (result, lines) = analyze_with_centrelines(&image, &params);
/// assert_eq!(result.objects, analyze(&image, &params).objects);
/// assert_eq!(lines.len(), result.objects.len());
/// ```
pub fn analyze_with_centrelines(
    image: &GrayImage,
    params: &AnalysisParams,
) -> (AnalysisResult, Centrelines) {
    let a = analyze_on(image, params, None, false);
    (a.result, a.centrelines)
}

/// [`analyze`], and beside its result the frame's foreground, each pixel
/// with its object or none ([`foreground`]): for a plan that must keep
/// clear of trash and of fibres touching the ring, which the result does
/// not list, and of the objects' edges as they are.
pub fn analyze_with_foreground(image: &GrayImage, params: &AnalysisParams) -> Analysed {
    analyze_on(image, params, None, true)
}

/// A frame's result and what the analysis saw beside it, which the result's
/// document leaves out.
#[derive(Debug, Clone)]
pub struct Analysed {
    /// The result, as [`analyze`] gives it.
    pub result: AnalysisResult,
    /// The frame's foreground, each run with its object of `result`: what
    /// a plan of pairs keeps clear of.
    pub foreground: foreground::Foreground,
    /// Every single fibre's centreline by object id: what the annotation
    /// page suggests.
    pub centrelines: Centrelines,
}

/// The analysis with the blobs of each frame inspected on several threads
/// (a pool it owns, made once): for a caller that may use more than one
/// core per frame, such as the service's analysis worker. The results are
/// those of [`analyze`].
///
/// ```
/// use fibregrasp::analysis::{analyze, Analyzer};
/// let analyzer = Analyzer::new(2).unwrap();
/// let image = image::GrayImage::new(64, 48);
/// let params = Default::default();
/// assert_eq!(analyzer.analyze(&image, &params).objects, analyze(&image, &params).objects);
/// ```
pub struct Analyzer {
    /// The threads the blobs are inspected on; `None`: the calling thread.
    pool: Option<rayon::ThreadPool>,
}

impl Analyzer {
    /// An analyzer whose frames' blobs are inspected on `threads` threads
    /// (0 and 1: on the calling thread, as [`analyze`] does). Fails
    /// only when the threads cannot be started.
    pub fn new(threads: usize) -> std::io::Result<Analyzer> {
        let pool = if threads > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|i| format!("blobs-{i}"))
                .build()
                .map_err(std::io::Error::other)?;
            Some(pool)
        } else {
            None
        };
        Ok(Analyzer { pool })
    }

    /// How many threads inspect a frame's blobs.
    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// Analyses one grey image with validated parameters: the result of
    /// [`analyze`], sooner.
    pub fn analyze(&self, image: &GrayImage, params: &AnalysisParams) -> AnalysisResult {
        analyze_on(image, params, self.pool.as_ref(), false).result
    }

    /// [`analyze_with_foreground`], sooner.
    pub fn analyze_with_foreground(&self, image: &GrayImage, params: &AnalysisParams) -> Analysed {
        analyze_on(image, params, self.pool.as_ref(), true)
    }
}

/// [`analyze_with_foreground`], with the blobs inspected on `pool`'s
/// threads if given: the whole image's passes in order (`image_passes.rs`),
/// the blobs' among them (`inspect.rs`). The foreground is collected only
/// when `with_foreground` (empty otherwise): a copy of every run of the
/// frame that [`analyze`] would throw away.
fn analyze_on(
    image: &GrayImage,
    params: &AnalysisParams,
    pool: Option<&rayon::ThreadPool>,
    with_foreground: bool,
) -> Analysed {
    let start = Instant::now();
    let pp = params.to_pixels();
    let mut sw = Stopwatch::new();

    // 1–3 on the whole image, and the valley division (beyond the paper).
    let bin = pass::binarise(image, &pp, pool);
    sw.lap(Stage::Threshold);
    let lab = pass::label(&bin, pool);
    sw.lap(Stage::Label);
    let region = pass::find_region(&lab, &bin, &pp, pool);
    sw.lap(Stage::Ring);
    let div = pass::divide_valleys(&bin, lab, region, &pp, pool);
    sw.lap(Stage::Valley);

    // 4–15 blob by blob, and what depends on more than one blob after.
    let ctx = BlobContext {
        lab: &div.lab,
        grey: &bin.grey,
        pp: &pp,
        background: bin.background,
        level: bin.t as f64,
        rules: GraspRules::from_params(&pp),
        um_per_px: params.um_per_px,
        params,
        divided: &div.divided,
    };
    let pass::Sorted {
        mut found,
        cut_candidates,
    } = pass::sort_blobs(&ctx, &div.region, pool, &mut sw);
    let basis = width_basis::Basis::new(frame_widths::estimate(&found, &ctx), &ctx);
    let mut absorbed = pass::settle_bridged_tips(&mut found, &ctx);
    let rescued = pass::rescue_cut_pieces(&ctx, cut_candidates, &mut absorbed, &found, &mut sw);
    // An object that a rescued fibre took as its tip is part of it.
    found.retain(|(b, _)| !absorbed[*b]);
    found.extend(rescued);
    frame_widths::judge(&mut found, &ctx, &basis);
    sw.lap(Stage::Width);
    pass::note_hysteresis(&mut found, &ctx, &bin, &mut sw);
    found.sort_by_key(|(b, _)| *b);
    pass::note_valley_splits(&mut found, &div.split_from, params);
    let foreground = if with_foreground {
        foreground::of_frame(&div.lab, &found, &div.region)
    } else {
        foreground::Foreground::default()
    };
    // Numbered in this order: the centrelines by object id. A width rule
    // may have made a measured fibre another object since.
    let centrelines = found
        .iter_mut()
        .map(|(_, ins)| {
            let line = ins.centreline_px.take();
            line.filter(|_| ins.object.length_um.is_some())
        })
        .collect();
    let objects = pass::number_objects(found, &div.region, div.lab.blobs.len(), params);

    let ring = div.region.circle().map(|c| Ring {
        center_px: c.center,
        inner_radius_px: c.radius,
    });
    let result = AnalysisResult {
        schema: SCHEMA.to_string(),
        width: image.width(),
        height: image.height(),
        um_per_px: params.um_per_px,
        params: params.to_document(bin.t),
        ring,
        objects,
        timing_ms: Timing {
            total: start.elapsed().as_secs_f64() * 1e3,
            stages: sw.into_stages(),
        },
        width_reference: Some(basis.reference.to_contract(params.um_per_px)),
    };
    Analysed {
        result,
        foreground,
        centrelines,
    }
}

#[cfg(test)]
mod tests;
