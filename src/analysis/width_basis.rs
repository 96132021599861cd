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
    /// The samples left out before and after the core, (width px, peak
    /// grey level) in the profile's order: between a twist at a fibre's
    /// end and its tip the fibre's own width shows again
    /// (`pair_end.rs`).
    pub(super) ends: [Vec<(f64, f64)>; 2],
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
    /// Where one edge steps out and stays while the other goes straight on
    /// (`edge_step.rs`), its point counted along the whole centreline:
    /// measured with the profile, judged with it.
    pub(super) edge_step: Option<super::edge_step::EdgeStep>,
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
    /// The narrowest (px) an object's width may go for the twist and
    /// slow-change exemptions to hold: [`RESOLVED_SIGMAS`] times the blur's σ.
    pub(super) resolved_px: f64,
    /// The longest twist (px) a dip may be ([`TWIST_MAX_UM`]).
    pub(super) twist_px: f64,
    /// The shortest side of a dip (px): half the reference width, at least
    /// [`FLANK_MIN_PX`].
    pub(super) flank_px: f64,
    /// The longest a pair's end takes (px): [`EDGE_WIDTHS`] of the
    /// reference width and twice the blur's σ.
    pub(super) edge_px: f64,
    /// The widest a single fibre's own width goes (px):
    /// [`ONE_FIBRE_MAX`] times the reference width.
    pub(super) one_fibre_px: f64,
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
            resolved_px: RESOLVED_SIGMAS * r.blur_px,
            twist_px: TWIST_MAX_UM / ctx.um(1.0),
            flank_px: (0.5 * r.width_px).max(FLANK_MIN_PX),
            edge_px: EDGE_WIDTHS * r.width_px + 2.0 * r.blur_px,
            one_fibre_px: ONE_FIBRE_MAX * r.width_px,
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

/// How many σ of the blur an object's narrowest stretch must be for the
/// twist and slow-change exemptions (`width_shape.rs`) to hold. A fibre
/// only a few σ wide measures the blur's width as much as its own: it does
/// not wander by the 1.4 times of a step, and a partner lying along it at a
/// small angle widens it as slowly as a wide fibre's own wandering width
/// (the pair of 25 and 22 µm fibres of the small open set, 2.7 σ at its
/// narrowest, rising slowly to 1.8 times that). Below this the rules judge
/// as they do without the exemptions: when in doubt, a pair. Measured:
/// objects the exemptions saved on the wide set are 3.8–8.9 σ at their
/// narrowest (graspable ones 4.6 or more), those on the paper-fibre sets
/// 2.4–3.0 σ.
pub(super) const RESOLVED_SIGMAS: f64 = 4.0;

/// The longest twist (µm): a narrow stretch with the width as wide on both
/// sides within this is a ribbon twisted edge-on, not where one of two
/// fibres ends (`width_shape.rs`). The generated twists are 66–275 µm.
pub(super) const TWIST_MAX_UM: f64 = 400.0;
/// The shortest side of a dip (px).
pub(super) const FLANK_MIN_PX: f64 = 3.0;
/// How many reference widths (beside twice the blur's σ) the width takes
/// at most to change where one fibre of a pair ends: the partner's rounded
/// tip changes it within about half its width.
pub(super) const EDGE_WIDTHS: f64 = 0.75;
/// How many times the reference width a single fibre's own width goes at
/// most, in a dip's sides and a slow change: halfway to a pair's.
pub(super) const ONE_FIBRE_MAX: f64 = 1.5;
