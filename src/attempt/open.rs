//! An open attempt: the target's pose when the bench announced it, and the
//! tracks near it then.

use super::params::AttemptParams;
use super::pose::{middle_px, shape_of, Pose};
use crate::contract::{FibreObject, Status};
use crate::track::Shape;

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
        let shape = shape_of(target);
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
                (!near).then(|| (id, middle_px(o)))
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

/// The tracked objects other than `track_id` whose skeleton comes within
/// `reach_px` of `target`'s.
pub fn nearby_tracks(
    target: &Shape,
    track_id: u64,
    tracked: &[FibreObject],
    reach_px: f64,
) -> Vec<NearbyTrack> {
    tracked
        .iter()
        .filter_map(|o| {
            let id = o.track_id?;
            if id == track_id {
                return None;
            }
            let shape = shape_of(o);
            let gap = target
                .samples
                .iter()
                .map(|&p| shape.distance_to(p))
                .fold(f64::INFINITY, f64::min);
            (gap <= reach_px).then_some(NearbyTrack {
                track_id: id,
                shape,
            })
        })
        .collect()
}
