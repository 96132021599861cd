//! Fibre pairs for bonds: which fibre A to lift and lay across which fibre
//! B, where they are to cross and how A is put down ([`plan`](mod@plan)), and,
//! after the bench put it down, whether they cross as planned
//! ([`check`](mod@check)).
//!
//! The planner and the check are pure (a frame's result in, pairs or a
//! verdict out), on the geometry of [`geometry`]. [`Pairs`] is the room the
//! service keeps them in: the `[pairs]` parameters, the calibration, the
//! plans of the last `pairs` commands (the check needs A's and B's shapes
//! as they lay before the move: the crossing makes them one object), and
//! the pair attempts' [`log`].
//!
//! How A and B are told apart once they make one `overlapping` object is
//! said in [`check`](mod@check): by fitting each one's pre-move centreline to the
//! frame's skeletons, so the two track ids keep naming their fibres, and
//! A's slide along itself by its tips ([`extent`]).

use std::sync::Mutex;

use crate::analysis::foreground::Foreground;
use crate::calibration::Calibration;
use crate::config::PairsParams;
use crate::contract::AnalysisResult;

pub mod check;
pub mod extent;
pub mod geometry;
pub mod log;
pub mod near_c;
pub mod plan;

pub use check::{check, PairCheck, PairDeviation, PairVerdict};
pub use log::{PairAttempt, PairLog, PairLogError};
pub use plan::{plan, FreeLengths, PairMember, PairPlan, Planned};

#[cfg(test)]
mod check_tests;
#[cfg(test)]
mod tests;

/// Plans kept for `pair_check`, at most: the pairs of the last few
/// `pairs` commands.
pub const PLANS_KEPT: usize = 256;

/// Why a pair cannot be checked.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PairError {
    /// No plan of this pair is kept.
    #[error(
        "no pair with lift {lift} and base {base} was proposed; ask `pairs` first and check a \
         pair it proposed"
    )]
    UnknownPair {
        /// A's track id.
        lift: u64,
        /// B's track id.
        base: u64,
    },
}

/// A plan kept for its check.
#[derive(Debug, Clone)]
struct Kept {
    /// The frame planned on.
    seq: u64,
    /// The plan and its shapes.
    planned: Planned,
}

/// The service's pairs: parameters, calibration, kept plans and the log.
#[derive(Debug, Default)]
pub struct Pairs {
    /// `[pairs]`, validated.
    params: PairsParams,
    /// Pixels → stage µm for the answers.
    calibration: Calibration,
    /// The plans of the recent `pairs` commands, oldest first.
    kept: Mutex<Vec<Kept>>,
    /// Where pair attempts are logged, if anywhere.
    log: Option<Mutex<PairLog>>,
}

impl Pairs {
    /// The room for `params` (validated), answering in stage µm through
    /// `calibration`, logging to `log`.
    pub fn new(params: PairsParams, calibration: Calibration, log: Option<PairLog>) -> Pairs {
        Pairs {
            params,
            calibration,
            kept: Mutex::new(Vec::new()),
            log: log.map(Mutex::new),
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &PairsParams {
        &self.params
    }

    fn kept(&self) -> std::sync::MutexGuard<'_, Vec<Kept>> {
        self.kept.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The pairs proposed for frame `seq`'s `result` (clear of its
    /// `foreground` no object is made of, when known), best first; those
    /// with both track ids are kept for their check.
    pub fn propose(
        &self,
        seq: u64,
        result: &AnalysisResult,
        foreground: Option<&Foreground>,
    ) -> Vec<PairPlan> {
        let planned = plan(result, foreground, &self.params, &self.calibration);
        let out = planned.iter().map(|p| p.pair.clone()).collect();
        let mut kept = self.kept();
        for p in planned {
            let (Some(a), Some(b)) = (p.pair.lift.track_id, p.pair.base.track_id) else {
                continue;
            };
            kept.retain(|k| {
                (k.planned.pair.lift.track_id, k.planned.pair.base.track_id) != (Some(a), Some(b))
            });
            kept.push(Kept { seq, planned: p });
        }
        let n = kept.len();
        if n > PLANS_KEPT {
            kept.drain(..n - PLANS_KEPT);
        }
        out
    }

    /// The pairs proposed for `result`, best first, kept for no check (the
    /// live page's view: it must not replace the plan a bench is acting on).
    pub fn preview(
        &self,
        result: &AnalysisResult,
        foreground: Option<&Foreground>,
    ) -> Vec<PairPlan> {
        plan(result, foreground, &self.params, &self.calibration)
            .into_iter()
            .map(|p| p.pair)
            .collect()
    }

    /// The pair (`lift`, `base`) as last proposed, and the frame it was
    /// planned on.
    pub fn find(&self, lift: u64, base: u64) -> Result<(u64, Planned), PairError> {
        self.kept()
            .iter()
            .rev()
            .find(|k| {
                k.planned.pair.lift.track_id == Some(lift)
                    && k.planned.pair.base.track_id == Some(base)
            })
            .map(|k| (k.seq, k.planned.clone()))
            .ok_or(PairError::UnknownPair { lift, base })
    }

    /// Checks the pair (`lift`, `base`) last proposed on frame `seq`'s
    /// `result` (with its `foreground`, when known: A may lie where no
    /// object is), and logs the attempt. The pair's plan stays kept: it can be
    /// checked again.
    pub fn check(
        &self,
        lift: u64,
        base: u64,
        seq: u64,
        result: &AnalysisResult,
        foreground: Option<&Foreground>,
        unix_ms: f64,
    ) -> Result<(PairPlan, u64, PairCheck), PairError> {
        let (planned_seq, planned) = self.find(lift, base)?;
        let c = check(
            &planned,
            result,
            foreground,
            &self.params,
            &self.calibration,
        );
        if let Some(log) = &self.log {
            let attempt = PairAttempt {
                unix_ms,
                planned_seq,
                checked_seq: seq,
                plan: planned.pair.clone(),
                check: c.clone(),
            };
            let mut log = log.lock().unwrap_or_else(|p| p.into_inner());
            if let Err(e) = log.append(&attempt) {
                tracing::error!(error = %e, "pair attempt not logged");
            }
        }
        Ok((planned.pair, planned_seq, c))
    }
}
