//! The width rules judged against the frame's own single fibre (beyond the
//! paper): a pass over the whole image's objects, after every blob's
//! inspection, since what one fibre looks like here is known only once
//! every object with no branch point has been measured
//! (`reference_width.rs`).
//!
//! Each blob's inspection measures the half-maximum width profile along
//! its centreline and the blur of the profiles across it (stage 12) and
//! keeps them as a `WidthCheck` (`width_basis.rs`); this pass estimates the frame's
//! reference from them, then holds every profile against it:
//!
//! - the widths are taken as the bars' own, the blur taken out
//!   (`blur.rs`, when `width_deblur` is on), so that the ratio tests
//!   (`double_width_ratio`, `double_width_step_ratio`) see a thin pair as
//!   twice a thin fibre whatever the blur;
//! - no single fibre is wider than `fibre_width_max_ratio` times the
//!   reference, nor than the hard cap `fibre_width_max_um`.
//!
//! An object that fails becomes `overlapping` with the width reason, as it
//! would have at stage 12: whatever its inspection decided after that
//! stage gives way, except for a divided part's `too_close` or a reason
//! of its shape held back (`inspect.rs`).

use super::context::BlobContext;
use super::inspect::Inspected;
use super::reference_width::{self, FrameReference, SingleFibre};
use super::width_basis::{Basis, WidthCheck};
use super::{pair_end, stretch_widths, why, width, width_shape};
use crate::contract::{FibreObject, NoteRule, ReferenceSource, Rule};

/// The frame's reference from the objects inspected so far (every object
/// with a width check is one with no branch point and no loop).
pub(super) fn estimate(found: &[(usize, Inspected)], ctx: &BlobContext) -> FrameReference {
    let fibres: Vec<SingleFibre> = found
        .iter()
        .filter_map(|(_, ins)| ins.width.as_ref().map(WidthCheck::single_fibre))
        .collect();
    let pp = ctx.pp;
    let r = reference_width::estimate(&fibres, pp.reference_min_fibres, pp.fibre_width, pp.blur);
    if r.width_measured {
        return r;
    }
    // Too few single fibres: the clear stretches of the clusters, with the
    // single fibres there are (`stretch_widths.rs`).
    let clusters: Vec<&[[u32; 2]]> = found
        .iter()
        .filter(|(_, ins)| ins.width.is_none())
        .filter(|(_, ins)| {
            ins.object.reason.as_ref().is_some_and(|why| {
                matches!(
                    why.rule,
                    Rule::BranchPoint | Rule::ClosedLoop | Rule::FeretOverLMax
                )
            })
        })
        .map(|(_, ins)| ins.object.skeleton_px.as_slice())
        .collect();
    if clusters.is_empty() {
        return r;
    }
    let mut all = stretch_widths::clear_stretches(&clusters, ctx.grey, ctx.background, ctx.level);
    all.extend(fibres.iter().map(|f| SingleFibre {
        blur_px: None,
        ..*f
    }));
    let s = reference_width::estimate(&all, pp.reference_min_fibres, pp.fibre_width, pp.blur);
    if !s.width_measured {
        return r;
    }
    FrameReference {
        width_px: s.width_px,
        width_fibres: s.width_fibres,
        width_measured: true,
        width_source: ReferenceSource::ClusterStretches,
        ..r
    }
}

/// Every object of `found` with a width check that decides it, held
/// against `basis`: one that shows two fibres becomes `overlapping`.
pub(super) fn judge(found: &mut [(usize, Inspected)], ctx: &BlobContext, basis: &Basis) {
    let pp = ctx.pp;
    for (_, ins) in found.iter_mut() {
        let Some(check) = ins.width.take() else {
            continue;
        };
        if !check.decides {
            continue;
        }
        let core: Vec<f64> = check.core.iter().map(|&w| basis.judged(w)).collect();
        // The twist and slow-change exemptions only for a fibre wide
        // enough beyond the blur to show its own wandering width
        // (`width_basis::RESOLVED_SIGMAS`); a thinner one is judged
        // without them, and a pair it may be stays `overlapping`.
        let window = pp.double_width_step.max(pp.double_width_min) / check.spacing.max(1e-9);
        let resolved = width_shape::narrowest(&core, (window.round() as usize).max(1))
            .is_some_and(|w| w >= basis.resolved_px);
        let (twist_px, edge_px) = if resolved {
            (basis.twist_px, basis.edge_px)
        } else {
            (0.0, 0.0)
        };
        let failure = width::width_failure(
            &core,
            &check.peaks,
            check.spacing,
            &width::DoubleWidth {
                ratio: pp.double_width_ratio,
                min_len: pp.double_width_min,
                step_len: pp.double_width_step,
                step_ratio: pp.double_width_step_ratio,
                max_width: basis.max_px,
                twist_len: twist_px,
                flank_len: basis.flank_px,
                edge_len: edge_px,
                one_fibre_max: basis.one_fibre_px,
            },
        );
        // A thin pair's end, where the width steps too little for the
        // step test but the brightness steps with it (`pair_end.rs`).
        let failure = failure.or_else(|| {
            (!resolved)
                .then(|| {
                    let samples = |px: f64| px / check.spacing.max(1e-9);
                    pair_end::pair_end(
                        &core,
                        &check.peaks,
                        [&check.ends[0], &check.ends[1]],
                        &pair_end::PairEnd {
                            window: samples(pp.double_width_step).round().max(2.0) as usize,
                            edge: samples(basis.edge_px),
                            stay: samples(basis.twist_px).round() as usize,
                            background: ctx.background,
                            level: ctx.level,
                        },
                    )
                })
                .flatten()
        });
        // One edge stepping out where the other goes straight on
        // (`edge_step.rs`): a partner's end the widths alone leave unseen.
        let failure = failure.or_else(|| {
            let e = check.edge_step?;
            let core = |i: usize| i.saturating_sub(check.trim).min(check.core.len() - 1);
            Some(width::WidthFailure {
                test: width::WidthTest::EdgeStep,
                stretch: e.wide.map(core),
                width: e.widths_px[1],
                value: e.sigmas,
                limit: pp.edge_step_sigmas,
                reference: e.widths_px[0],
            })
        });
        let Some(f) = failure else {
            continue;
        };
        let (pts, cum) = (check.line.points(), check.line.cumulative());
        let [i, j] = f.stretch.map(|k| (check.trim + k).min(pts.len() - 1));
        let mut reason = why::width(
            ctx.params,
            &f,
            check.edge_step.as_ref(),
            basis,
            cum[i],
            cum[j] - cum[i],
            [pts[i], pts[j]],
        );
        // What the whole image's passes said of the object stays.
        if let Some(old) = ins.object.reason.as_ref() {
            reason.notes.extend(
                old.notes
                    .iter()
                    .filter(|n| n.rule == NoteRule::CutPiecesJoined)
                    .cloned(),
            );
        }
        let skeleton = std::mem::take(&mut ins.object.skeleton_px);
        let o = &ins.object;
        ins.object = FibreObject::decided(o.id, reason, o.bbox_px, o.area_px, skeleton);
        ins.neighbour = None;
    }
}
