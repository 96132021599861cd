//! What an attempt ended as, and the record of a finished one: as answered
//! to `attempt_end`, listed by `attempts` and written to the log.

use serde::{Deserialize, Serialize};

use super::pose::Pose;

/// What an attempt ended as.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The fibre is gone from where it lay: the grippers have it.
    Lifted,
    /// The fibre lies where it lay.
    NotLifted,
    /// The fibre is there, but displaced or turned beyond the tolerance.
    Moved,
    /// The attempt stayed open longer than `max_open_s`; nothing was judged.
    TimedOut,
    /// The service stopped while the attempt was open (its begin is in the
    /// log, its end is not); closed when the service started again, nothing
    /// judged.
    Interrupted,
}

impl Outcome {
    /// Every outcome, in the order `status` counts them.
    pub const ALL: [Outcome; 5] = [
        Outcome::Lifted,
        Outcome::NotLifted,
        Outcome::Moved,
        Outcome::TimedOut,
        Outcome::Interrupted,
    ];

    /// The wire name, e.g. `not_lifted`.
    ///
    /// ```
    /// use fibregrasp::attempt::Outcome;
    /// assert_eq!(Outcome::NotLifted.as_str(), "not_lifted");
    /// ```
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Lifted => "lifted",
            Outcome::NotLifted => "not_lifted",
            Outcome::Moved => "moved",
            Outcome::TimedOut => "timed_out",
            Outcome::Interrupted => "interrupted",
        }
    }
}

/// The target as found after the attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Found {
    /// Its track now: the target's, or a new one when the tracker lost it.
    pub track_id: Option<u64>,
    /// Its pose now.
    pub pose: Pose,
    /// How far its centre moved (µm), the scene's motion taken out.
    pub displacement_um: f64,
    /// How far it turned (degrees, 0..=90), the scene's motion taken out.
    pub turn_deg: f64,
    /// Whether it is graspable now (its new grasp points are in `pose`).
    pub graspable: bool,
}

/// A neighbour the attempt moved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Disturbed {
    /// Its `track_id`.
    pub track_id: u64,
    /// How far its centre moved (µm); `None` when it was not found again.
    pub displacement_um: Option<f64>,
    /// How far it turned (degrees); `None` when it was not found again.
    pub turn_deg: Option<f64>,
    /// Whether its track was seen in the frame compared (a neighbour pushed
    /// far, or lifted along, is not).
    pub found: bool,
}

/// A finished attempt, as answered to `attempt_end`, listed by `attempts`
/// and written to the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Finished {
    /// The attempt's id.
    pub attempt: u64,
    /// The target's `track_id`.
    pub track_id: u64,
    /// What happened.
    pub outcome: Outcome,
    /// The frames compared: the target's pose at the begin and the last
    /// settle frame (none for `timed_out` and `interrupted`).
    pub seqs: [Option<u64>; 2],
    /// The first and last settle frame: the pose after is judged on the
    /// median of them all (none for `timed_out` and `interrupted`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_seqs: Option<[u64; 2]>,
    /// The target as it lay before.
    pub before: Pose,
    /// The target as found after (`not_lifted`, `moved`).
    pub found: Option<Found>,
    /// Neighbours moved beyond the tolerance, or not found again.
    pub disturbed: Vec<Disturbed>,
    /// The warning of the begin, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
    /// When the attempt began and ended (ms since the Unix epoch; for
    /// `interrupted`, when the service found it open on starting again).
    pub unix_ms: [f64; 2],
}
