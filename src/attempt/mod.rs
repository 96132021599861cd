//! Grasp attempts and their outcome: did the grippers lift the fibre?
//!
//! The bench announces an attempt on a tracked fibre; the fibre's pose as
//! last seen is kept ([`Attempt`]), with the tracks near it. When the
//! grippers have left, the frame after the settle frames is compared with
//! that pose ([`classify`]): the scene's own motion since the begin (drift,
//! turns of the table) is taken out — fitted to the other fibres seen then
//! and now, or as the tracker composed it frame by frame — then
//! - `lifted`: the target is gone — neither its track nor a fibre of its
//!   size that lost its track is found within `search_um` of its place;
//! - `not_lifted`: it is there, within `tolerance_um` and `tolerance_deg`;
//! - `moved`: it is there but displaced or turned beyond them;
//!
//! and the neighbours that moved beyond the tolerances are `disturbed`.
//!
//! Like the tracker, this is a pure library (poses and results in, an
//! outcome out); the only I/O is the attempts' log ([`log`]).

pub mod classify;
pub mod log;
pub mod params;
pub mod sequence;

pub use classify::{classify, nearby_tracks, Classified};
pub use log::{AttemptLog, LogError};
pub use params::AttemptParams;

use serde::{Deserialize, Serialize};

use crate::contract::{FibreObject, Grasp, Status};
use crate::track::Shape;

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
}

impl Outcome {
    /// Every outcome, in the order `status` counts them.
    pub const ALL: [Outcome; 4] = [
        Outcome::Lifted,
        Outcome::NotLifted,
        Outcome::Moved,
        Outcome::TimedOut,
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
        }
    }
}

/// Where a fibre lies in one frame: what the bench needs to grasp it, and
/// what an outcome is judged against.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Pose {
    /// The frame it was seen in (the source's `seq`).
    pub seq: u64,
    /// Its status in that frame.
    pub status: Status,
    /// Its pruned skeleton (px), as in the result.
    pub skeleton_px: Vec<[u32; 2]>,
    /// The mean of its skeleton pixels (px): displacements are measured here.
    pub centre_px: [f64; 2],
    /// Direction of its skeleton's principal axis (degrees from +x towards
    /// +y, in (−90, 90]): turns are measured on it.
    pub axis_deg: f64,
    /// Its length (µm), for single fibres.
    pub length_um: Option<f64>,
    /// Its grasp points (with stage coordinates when calibrated), when graspable.
    pub grasp: Option<Grasp>,
}

impl Pose {
    /// The pose of `object` as seen in frame `seq`.
    pub fn of(object: &FibreObject, seq: u64) -> Pose {
        let shape = Shape::of(object);
        Pose {
            seq,
            status: object.status,
            skeleton_px: object.skeleton_px.clone(),
            centre_px: shape.centroid,
            axis_deg: crate::contract::fold_axis_deg(shape.axis_rad.to_degrees()),
            length_um: object.length_um,
            grasp: object.grasp.clone(),
        }
    }
}

/// A track near the target when the attempt began.
#[derive(Debug, Clone, PartialEq)]
pub struct NearbyTrack {
    /// Its `track_id`.
    pub track_id: u64,
    /// Its shape then, in the begin frame's pixels.
    pub shape: Shape,
}

/// An open attempt: what was known when the bench announced it.
#[derive(Debug, Clone, PartialEq)]
pub struct Attempt {
    /// The attempt's id (1 for the first of the service's run).
    pub id: u64,
    /// The target's `track_id`.
    pub track_id: u64,
    /// The target as last seen before the attempt.
    pub pose: Pose,
    /// The same as the tracker compares it.
    pub shape: Shape,
    /// The tracks near the target then.
    pub neighbours: Vec<NearbyTrack>,
    /// The other tracks seen then, and their centres (px): the scene's motion
    /// since the begin is fitted to them.
    pub references: Vec<(u64, [f64; 2])>,
    /// Tracks with this id or higher were started after the begin: where
    /// a pushed target that lost its track is looked for.
    pub first_new_track: u64,
    /// Why the target may not be graspable (its status was not `graspable`).
    pub warning: Option<String>,
}

impl Attempt {
    /// An attempt on `target` (an object of frame `seq`, with its track id),
    /// among the `tracked` objects of that frame; `first_new_track` is the
    /// id the tracker gives next.
    pub fn begin(
        id: u64,
        target: &FibreObject,
        seq: u64,
        tracked: &[FibreObject],
        first_new_track: u64,
        params: &AttemptParams,
        um_per_px: f64,
    ) -> Attempt {
        let track_id = target.track_id.unwrap_or_default();
        let shape = Shape::of(target);
        let warning = (target.status != Status::Graspable).then(|| {
            format!(
                "track {track_id} is `{}`, not graspable, in frame {seq}",
                target.status.as_str()
            )
        });
        let neighbours = nearby_tracks(&shape, track_id, tracked, params.neighbour_um / um_per_px);
        let references = tracked
            .iter()
            .filter_map(|o| {
                let id = o.track_id?;
                let near = id == track_id || neighbours.iter().any(|n| n.track_id == id);
                (!near).then(|| (id, Shape::of(o).centroid))
            })
            .collect();
        Attempt {
            id,
            track_id,
            pose: Pose::of(target, seq),
            neighbours,
            references,
            shape,
            first_new_track,
            warning,
        }
    }

    /// The ids the tracker should hold while the attempt is open: the target's
    /// and its neighbours'.
    pub fn held_ids(&self) -> Vec<u64> {
        std::iter::once(self.track_id)
            .chain(self.neighbours.iter().map(|n| n.track_id))
            .collect()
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
    /// The frames compared: the target's pose at the begin and the frame
    /// judged (none for `timed_out`).
    pub seqs: [Option<u64>; 2],
    /// The target as it lay before.
    pub before: Pose,
    /// The target as found after (`not_lifted`, `moved`).
    pub found: Option<Found>,
    /// Neighbours moved beyond the tolerance, or not found again.
    pub disturbed: Vec<Disturbed>,
    /// The warning of the begin, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
    /// When the attempt began and ended (ms since the Unix epoch).
    pub unix_ms: [f64; 2],
}
