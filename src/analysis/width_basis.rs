//! What the frame's width rules judge and what they judge it against: a
//! blob's width profile as stage 12 measured it ([`WidthCheck`]), and the
//! limits that follow from the frame's reference width and blur
//! ([`Basis`]). Apart from `frame_widths.rs`, which judges, so that the
//! inspection (which measures) and the reasons (which cite the basis) need
//! not import the pass that uses both.

use super::blur;
use super::context::BlobContext;
use super::polyline::Polyline;
use super::reference_width::{FrameReference, SingleFibre};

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
    pub(super) fn single_fibre(&self) -> SingleFibre {
        SingleFibre {
            width_px: self.width_px,
            length_px: self.spacing * self.core.len() as f64,
            blur_px: self.blur_px,
        }
    }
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
    pub(super) fn judged(&self, fwhm: f64) -> f64 {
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
