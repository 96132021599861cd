//! Stages 4–15 for every blob in the region of interest — trash removal,
//! then the inspection of each blob that survives it — on the calling
//! thread, or on the threads of an [`Analyzer`].
//!
//! A blob's trash test and inspection read the labelled image, the grey
//! image and the parameters, and nothing any other blob's gives: so they
//! can run in any order, on any thread, and give the same outcome. The
//! outcomes are collected in blob order, and what depends on more than one
//! blob (the second look at cut pieces, the numbering, the neighbours'
//! names) is done after, on the calling thread, as before: the result is
//! the same whatever the number of threads, to the bit (a test compares
//! them on full frames), but for the timings.
//!
//! Stage timings with more than one thread are the sum over the blobs, so
//! over the threads: what each stage cost in time on a core, not how long
//! the frame waited for it (`total` is that).

use image::GrayImage;
use rayon::prelude::*;

use super::geometry::{self, PIXEL_EXTENT};
use super::inspect::{BlobContext, Inspected};
use super::ring::Region;
use super::Stopwatch;
use crate::contract::AnalysisResult;
use crate::params::AnalysisParams;

/// The analysis with the blobs of each frame inspected on several threads
/// (a pool it owns, made once): for a caller that may use more than one
/// core per frame, such as the service's analysis worker. The results are
/// those of [`super::analyze`].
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
    /// (0 and 1: on the calling thread, as [`super::analyze`] does). Fails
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
    /// [`super::analyze`], sooner.
    pub fn analyze(&self, image: &GrayImage, params: &AnalysisParams) -> AnalysisResult {
        super::analyze_on(image, params, self.pool.as_ref())
    }
}

/// What stage 4 and, after it, the inspection made of one blob.
pub(super) enum BlobOutcome {
    /// Trash: shorter than L_min, and too short to be a piece of a fibre
    /// cut by a dim stretch.
    Trash,
    /// Shorter than L_min but maybe a piece of a cut fibre: looked at again
    /// once every blob is done. Its Feret diameter (px) and hull.
    CutCandidate(f64, Vec<[f64; 2]>),
    /// Inspected (stages 5–15); boxed, as most outcomes are trash.
    Inspected(Box<Inspected>),
}

/// Every blob in `region` that is not trash at a glance, with its outcome,
/// in blob order; on `pool`'s threads if there is one. Pieces with a Feret
/// diameter of `rescue_min` or more are kept as cut candidates. The time of
/// each blob's stages is added to `sw`.
pub(super) fn sort_blobs(
    ctx: &BlobContext,
    region: &Region,
    rescue_min: f64,
    pool: Option<&rayon::ThreadPool>,
    sw: &mut Stopwatch,
) -> Vec<(usize, BlobOutcome)> {
    let (lab, pp) = (ctx.lab, ctx.pp);
    // The bounding box's diagonal bounds the Feret diameter, which spares
    // the hull of most specks.
    let shortest = pp.l_min.min(rescue_min);
    let todo: Vec<usize> = (0..lab.blobs.len())
        .filter(|&b| {
            let [x0, y0, x1, y1] = lab.blobs[b].bbox;
            region.contains_blob(lab, b)
                && ((x1 - x0) as f64).hypot((y1 - y0) as f64) + PIXEL_EXTENT >= shortest
        })
        .collect();
    sw.lap("trash");
    let one = |&b: &usize| {
        let mut own = Stopwatch::new();
        let outcome = sort_blob(ctx, b, rescue_min, &mut own);
        (b, outcome, own)
    };
    let done: Vec<(usize, BlobOutcome, Stopwatch)> = match pool {
        Some(pool) => pool.install(|| todo.par_iter().map(one).collect()),
        None => todo.iter().map(one).collect(),
    };
    done.into_iter()
        .map(|(b, outcome, own)| {
            sw.add(own);
            (b, outcome)
        })
        .collect()
}

/// Stage 4 for blob `b`, and stages 5–15 if it survives.
fn sort_blob(ctx: &BlobContext, b: usize, rescue_min: f64, sw: &mut Stopwatch) -> BlobOutcome {
    let pp = ctx.pp;
    let (hull, feret) = trash(ctx, b);
    sw.lap("trash");
    if feret < pp.l_min {
        return if feret >= rescue_min {
            BlobOutcome::CutCandidate(feret, hull)
        } else {
            BlobOutcome::Trash
        };
    }
    let too_long = (feret > pp.l_max).then_some(feret);
    BlobOutcome::Inspected(Box::new(ctx.inspect(b, &hull, too_long, sw)))
}

/// Stage 4's measure of blob `b`: its hull and Feret diameter (px).
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn trash(ctx: &BlobContext, b: usize) -> (Vec<[f64; 2]>, f64) {
    let hull = geometry::blob_hull(ctx.lab, b);
    let feret = geometry::diameter(&hull) + PIXEL_EXTENT;
    (hull, feret)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{render, SceneSpec};

    /// The result document without its timings, which alone may differ.
    fn document(r: &AnalysisResult) -> serde_json::Value {
        let mut v = serde_json::to_value(r).unwrap();
        v.as_object_mut().unwrap().remove("timing_ms");
        v
    }

    #[test]
    fn two_and_three_threads_give_the_single_threaded_result_on_full_frames() {
        let (two, three) = (Analyzer::new(2).unwrap(), Analyzer::new(3).unwrap());
        assert_eq!((two.threads(), three.threads()), (2, 3));
        assert_eq!(Analyzer::new(1).unwrap().threads(), 1);
        // Full frames, crowded (crossings, clusters, cut pieces, fibres at
        // the ring), bright and dark.
        let crowded = SceneSpec {
            fibres_min: 45,
            fibres_max: 55,
            ..SceneSpec::default()
        };
        let dark = SceneSpec {
            polarity: crate::params::Polarity::Dark,
            params: crate::params::AnalysisParams {
                polarity: crate::params::Polarity::Dark,
                ..Default::default()
            },
            ..crowded.clone()
        };
        // A hard frame: blobs of near-touching pairs divided along valleys.
        let hard = SceneSpec::hard();
        let (mut objects, mut divided) = (0, 0);
        for (spec, seed) in [
            (&crowded, 1),
            (&crowded, 2),
            (&crowded, 3),
            (&dark, 4),
            (&hard, 2000),
        ] {
            let scene = render(spec, seed);
            let params = &scene.truth.params;
            let one = super::super::analyze(&scene.image, params);
            objects += one.objects.len();
            divided += one
                .objects
                .iter()
                .filter(|o| {
                    o.reason.as_ref().is_some_and(|r| {
                        r.notes
                            .iter()
                            .any(|n| n.rule == crate::contract::NoteRule::ValleySplit)
                    })
                })
                .count();
            for analyzer in [&two, &three] {
                // Twice: the pool's threads take the blobs in another order.
                for _ in 0..2 {
                    let many = analyzer.analyze(&scene.image, params);
                    assert_eq!(document(&many), document(&one), "seed {seed}");
                    // The stage times are summed over the threads' blobs.
                    let stages: Vec<&String> = many.timing_ms.stages.keys().collect();
                    assert_eq!(stages, one.timing_ms.stages.keys().collect::<Vec<_>>());
                }
            }
        }
        assert!(
            objects > 100,
            "{objects} objects: the frames are not crowded"
        );
        assert!(divided >= 2, "{divided} objects divided along a valley");
    }
}
