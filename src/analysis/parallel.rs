//! Stages 4–15 for every blob in the region of interest — trash removal,
//! then the inspection of each blob that survives it — on the calling
//! thread, or on the threads of an `Analyzer`'s pool.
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

use rayon::prelude::*;

use super::context::BlobContext;
use super::geometry::{self, PIXEL_EXTENT};
use super::inspect::{inspect, Inspected};
use super::ring::Region;
use super::stopwatch::{Stage, Stopwatch};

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
    sw.lap(Stage::Trash);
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
    sw.lap(Stage::Trash);
    if feret < pp.l_min {
        return if feret >= rescue_min {
            BlobOutcome::CutCandidate(feret, hull)
        } else {
            BlobOutcome::Trash
        };
    }
    let too_long = (feret > pp.l_max).then_some(feret);
    BlobOutcome::Inspected(Box::new(inspect(ctx, b, &hull, too_long, sw)))
}

/// Stage 4's measure of blob `b`: its hull and Feret diameter (px).
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn trash(ctx: &BlobContext, b: usize) -> (Vec<[f64; 2]>, f64) {
    let hull = geometry::blob_hull(ctx.lab, b);
    let feret = geometry::diameter(&hull) + PIXEL_EXTENT;
    (hull, feret)
}
