//! The width rules judged against the frame's own single fibre (beyond the
//! paper): a pass over the whole image's objects, after every blob's
//! inspection, since what one fibre looks like here is known only once
//! every object with no branch point has been measured
//! (`reference_width.rs`).
//!
//! Each blob's inspection measures the half-maximum width profile along
//! its centreline and the blur of the profiles across it (stage 12) and
//! keeps them as a [`WidthCheck`]; this pass estimates the frame's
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

use super::blur;
use super::context::BlobContext;
use super::inspect::Inspected;
use super::polyline::Polyline;
use super::reference_width::{self, FrameReference, SingleFibre};
use super::{why, width};
use crate::contract::{FibreObject, NoteRule};

/// What stage 12 measured of a blob for the width rules, judged once the
/// frame's reference is known.
pub(super) struct WidthCheck {
    /// The half-maximum widths (px) of the centreline's core (its tapering
    /// ends left out), a twist held below T given the median.
    pub(super) core: Vec<f64>,
    /// The peak grey level at each core point.
    pub(super) peaks: Vec<f64>,
    /// Arc length between centreline points (px).
    pub(super) spacing: f64,
    /// Centreline points left out at the start: core sample k is point
    /// `trim + k`.
    pub(super) trim: usize,
    /// The refined centreline the widths were measured across.
    pub(super) line: Polyline,
    /// The median half-maximum width (px).
    pub(super) width_px: f64,
    /// The blob's own blur σ (px), when enough profiles across it had
    /// clean edges.
    pub(super) blur_px: Option<f64>,
    /// Whether a width failure decides the object's status: false for a
    /// divided part found too close, or one whose shape's reason was held
    /// back.
    pub(super) decides: bool,
}

impl WidthCheck {
    /// What it gives the frame's reference.
    fn single_fibre(&self) -> SingleFibre {
        SingleFibre {
            width_px: self.width_px,
            length_px: self.spacing * self.core.len() as f64,
            blur_px: self.blur_px,
        }
    }
}

/// The frame's reference from the objects inspected so far (every object
/// with a width check is one with no branch point and no loop).
pub(super) fn estimate(found: &[(usize, Inspected)], ctx: &BlobContext) -> FrameReference {
    let fibres: Vec<SingleFibre> = found
        .iter()
        .filter_map(|(_, ins)| ins.width.as_ref().map(WidthCheck::single_fibre))
        .collect();
    let pp = ctx.pp;
    reference_width::estimate(&fibres, pp.reference_min_fibres, pp.fibre_width, pp.blur)
}

/// The width rules' limits for a frame of reference `r`, in the width
/// units the profiles are judged in (the bars' own widths when the blur is
/// taken out).
pub(super) struct Basis {
    /// The reference.
    pub(super) reference: FrameReference,
    /// The reference width in the judged units (px).
    pub(super) reference_px: f64,
    /// The widest single fibre (px, judged units) and whether the hard cap
    /// set it.
    pub(super) max_px: f64,
    /// Whether `max_px` is the hard cap `fibre_width_max_um`.
    pub(super) capped: bool,
    /// Whether the widths are the bars' own, the blur taken out.
    pub(super) deblurred: bool,
}

impl Basis {
    /// The limits for reference `r` under the parameters of `ctx`.
    pub(super) fn new(r: FrameReference, ctx: &BlobContext) -> Basis {
        let pp = ctx.pp;
        let deblurred = pp.width_deblur;
        let reference_px = if deblurred {
            blur::bar_width(r.width_px, r.blur_px, MIN_BAR * r.blur_px)
        } else {
            r.width_px
        };
        let relative = pp.fibre_width_max_ratio * reference_px;
        let (max_px, capped) = if pp.fibre_width_max > 0.0 && pp.fibre_width_max < relative {
            (pp.fibre_width_max, true)
        } else {
            (relative, false)
        };
        Basis {
            reference: r,
            reference_px,
            max_px,
            capped,
            deblurred,
        }
    }

    /// A width (px) in the judged units.
    fn judged(&self, fwhm: f64) -> f64 {
        if self.deblurred {
            blur::bar_width(
                fwhm,
                self.reference.blur_px,
                MIN_BAR * self.reference.blur_px,
            )
        } else {
            fwhm
        }
    }
}

/// The thinnest bar (in σ of the blur) a width is taken for: narrower
/// measures are noise on a fibre thinner than the blur.
const MIN_BAR: f64 = 1.0;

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
            },
        );
        let Some(f) = failure else {
            continue;
        };
        let (pts, cum) = (check.line.points(), check.line.cumulative());
        let [i, j] = f.stretch.map(|k| (check.trim + k).min(pts.len() - 1));
        let mut reason = why::width(
            ctx.params,
            &f,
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
