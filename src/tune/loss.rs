//! What `tune` minimises: disagreement with the truth, weighed by what it
//! costs the bench.
//!
//! A fibre wrongly called graspable costs a grasp attempt, so it weighs
//! most ([`FALSE_GRASPABLE`]); a graspable fibre missed costs only a chance
//! ([`MISSED_GRASPABLE`]); then come errors of overlap detection and of
//! detection (fibres not found, cut or fused), and last the grasp points'
//! distance from the truth's, one unit per [`GRASP_UM_PER_UNIT`] µm of mean
//! distance, so that it only decides between parameters that agree on
//! every fibre.

use serde::Serialize;

use crate::eval::metrics::MeanSd;
use crate::eval::Tally;

/// Weight of an object called graspable that should not be (or of a
/// graspable object on no fibre, or on two).
pub const FALSE_GRASPABLE: f64 = 10.0;
/// Weight of a graspable fibre not called graspable.
pub const MISSED_GRASPABLE: f64 = 3.0;
/// Weight of an overlap called where there is none, or missed.
pub const OVERLAP_ERROR: f64 = 1.0;
/// Weight of a fibre not detected, cut or fused.
pub const DETECTION_ERROR: f64 = 1.0;
/// Mean grasp point distance (µm) that costs as much as one overlap error.
pub const GRASP_UM_PER_UNIT: f64 = 20.0;

/// The loss of a tally and its parts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Loss {
    /// The weighted sum; lower is better.
    pub value: f64,
    /// Objects called graspable that should not be.
    pub false_graspable: usize,
    /// Graspable fibres missed.
    pub missed_graspable: usize,
    /// Overlap detection errors.
    pub overlap_errors: usize,
    /// Fibres not detected, cut or fused.
    pub detection_errors: usize,
    /// Mean grasp point distance to the truth's (µm), 0 when none.
    pub grasp_mean_um: f64,
}

/// The loss of `t`.
///
/// ```
/// use fibregrasp::eval::Tally;
/// use fibregrasp::tune::loss::{loss, FALSE_GRASPABLE, MISSED_GRASPABLE};
/// let mut wrong_target = Tally::default();
/// wrong_target.graspability.fp = 1;
/// let mut missed = Tally::default();
/// missed.graspability.fn_ = 1;
/// assert_eq!(loss(&wrong_target).value, FALSE_GRASPABLE);
/// assert_eq!(loss(&missed).value, MISSED_GRASPABLE);
/// ```
pub fn loss(t: &Tally) -> Loss {
    let false_graspable =
        t.graspability.fp as usize + t.spurious_graspable + t.multi_fibre_graspable;
    let missed_graspable = t.graspability.fn_ as usize;
    let overlap_errors = (t.overlap.fp + t.overlap.fn_) as usize;
    let detection_errors = t.not_detected + t.cut + t.fused;
    let g = MeanSd::of(&t.grasp_dist_um);
    let grasp_mean_um = if g.n > 0 { g.mean } else { 0.0 };
    Loss {
        value: FALSE_GRASPABLE * false_graspable as f64
            + MISSED_GRASPABLE * missed_graspable as f64
            + OVERLAP_ERROR * overlap_errors as f64
            + DETECTION_ERROR * detection_errors as f64
            + grasp_mean_um / GRASP_UM_PER_UNIT,
        false_graspable,
        missed_graspable,
        overlap_errors,
        detection_errors,
        grasp_mean_um,
    }
}
