//! The steps the worker runs on every result after the analysis and the
//! calibration, before it is published.

use crate::contract::AnalysisResult;

/// A step after the analysis and calibration (e.g. the tracker), run by the
/// worker on every result before it is published.
pub trait ResultStage: Send {
    /// Amends the result of frame `seq`.
    fn apply(&mut self, seq: u64, result: &mut AnalysisResult);
}
