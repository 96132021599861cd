//! Stable fibre identities across frames.
//!
//! Between the moment the bench picks a fibre and the moment the grippers
//! close, several frames pass, the fibres drift in the water and the rotary
//! table may turn the whole scene. Per-frame object ids are useless for that;
//! the [`Tracker`] gives every fibre a `track_id` that stays with it.
//!
//! Each frame, the tracker
//! 1. predicts every track through the scene's motion since the previous
//!    frame: an announced [`StageMove`] if there was one, else none — and
//!    checks that assumption against the fibres themselves, searching for the
//!    motion when most fibres disagree ([`estimate`]), so ids survive a turn
//!    nobody announced;
//! 2. compares each predicted track with the objects near it by the mean
//!    distance between their skeletons ([`Shape::distance`]), or, for the
//!    same blob seen again, between their footprints
//!    ([`shape::Footprint::distance`]): a blob whose box and area did not
//!    change is the same fibre whatever its status says, though a status
//!    that flips can change the skeleton it reports;
//! 3. assigns tracks to objects for the least total cost ([`assign`]), not
//!    first come first served; a lost track is searched for farther, but
//!    wins no object from a track seen in the frame before at the same
//!    distance (else two tracks of one blob would take it in turns);
//! 4. starts a track for every unmatched object, and keeps an unmatched track
//!    as lost for up to `max_lost_frames` frames (a gripper can hide a fibre
//!    for a moment) before retiring it. Ids are never reused. Tracks the
//!    caller holds ([`Tracker::hold`], during a grasp attempt: the target
//!    and its neighbours, however long the grippers hide them) are kept as
//!    lost and never retired while held.
//!
//! Like the analysis, this is a pure library: objects in, ids out; no clocks,
//! threads or sockets.

pub mod assign;
pub mod estimate;
pub mod motion;
pub mod params;
pub mod shape;

#[cfg(test)]
mod tests;

use serde::Serialize;

pub use estimate::{MotionEstimate, MotionSource};
pub use motion::{fit_rigid, Rigid, StageMove};
pub use params::{PixelTracking, TrackingParams};
pub use shape::Shape;

use crate::contract::{AnalysisResult, FibreObject};
use crate::validate::ParamError;
use assign::Candidate;

/// What a lost track pays beyond a track seen in the frame before at the
/// same distance (px): the seen one keeps a fibre both match equally.
const LOST_TIE_PX: f64 = 0.25;

/// The least gain (px below its miss cost) of a pair the assignment may
/// make: a lost track found within its widened gate is still matched.
const MIN_GAIN_PX: f64 = 1.0 / 256.0;

/// Why a frame could not be tracked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// The result's calibration cannot convert the tracking distances.
    #[error("result `um_per_px` must be a positive number, got {0}")]
    Calibration(f64),
    /// The announced stage move is malformed.
    #[error("stage move: {0}")]
    StageMove(ParamError),
}

/// What the tracker knows of one track, as reported to the bench.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct TrackReport {
    /// The track's id (the objects' `track_id`).
    pub track_id: u64,
    /// Frames in which the fibre was seen.
    pub frames_seen: u64,
    /// Consecutive frames, up to the last one seen, with the current status.
    pub stable_frames: u64,
    /// Tracker frame (1 = the first frame tracked) in which it was first seen.
    pub first_seen_frame: u64,
    /// Tracker frame in which it was last seen.
    pub last_seen_frame: u64,
    /// Where its skeleton's centre is now: where it was seen in this frame,
    /// or, when lost, where it should be after the scene's motion since.
    pub predicted_center_px: [f64; 2],
    /// The object as last seen (in that frame's coordinates).
    pub object: FibreObject,
}

/// The answer to "where is fibre N now?".
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum TrackState {
    /// Seen in the latest frame.
    Active(TrackReport),
    /// Not seen for `frames` frames, but not yet given up.
    Lost {
        /// Consecutive frames in which it was not seen.
        frames: u64,
        /// What was known when it was last seen.
        last: TrackReport,
    },
    /// Was a track, and has been given up (unseen for too long). Its id is
    /// never reused.
    Retired,
    /// No such track was ever started.
    Unknown,
}

/// How one frame was tracked, for logs and diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTracking {
    /// Tracker frame number, 1 for the first.
    pub frame: u64,
    /// The scene motion since the previous frame.
    pub motion: MotionEstimate,
    /// Objects that continued a track.
    pub matched: usize,
    /// Objects that started a new track.
    pub started: usize,
    /// Tracks not seen in this frame but kept.
    pub lost: usize,
    /// Tracks retired in this frame.
    pub retired: usize,
}

#[derive(Debug, Clone)]
struct Track {
    id: u64,
    /// The object as last seen, with `track_id` and `stable_frames` set.
    object: FibreObject,
    /// The fibre as predicted into the latest frame.
    shape: Shape,
    frames_seen: u64,
    stable_frames: u64,
    first_seen: u64,
    last_seen: u64,
    /// Consecutive frames not seen (0: seen in the latest frame).
    missed: u64,
}

impl Track {
    fn report(&self) -> TrackReport {
        TrackReport {
            track_id: self.id,
            frames_seen: self.frames_seen,
            stable_frames: self.stable_frames,
            first_seen_frame: self.first_seen,
            last_seen_frame: self.last_seen,
            predicted_center_px: self.shape.centroid,
            object: self.object.clone(),
        }
    }
}

/// Gives the objects of successive frames stable `track_id`s.
#[derive(Debug, Clone)]
pub struct Tracker {
    params: TrackingParams,
    /// Live tracks (active or lost), in increasing id order.
    tracks: Vec<Track>,
    /// The id the next new track gets; ids below it were issued.
    next_id: u64,
    /// Frames tracked so far.
    frame: u64,
    last: Option<FrameTracking>,
    /// Tracks never retired however long they go unseen (sorted): those of
    /// an open grasp attempt.
    held: Vec<u64>,
}

impl Tracker {
    /// A tracker with no tracks; the first track gets id 1.
    pub fn new(params: TrackingParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Tracker {
            params,
            tracks: Vec::new(),
            next_id: 1,
            frame: 0,
            last: None,
            held: Vec::new(),
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &TrackingParams {
        &self.params
    }

    /// Tracks one frame: sets every object's `track_id` and `stable_frames`.
    /// `announced` is a stage move the bench made since the previous frame.
    ///
    /// On error the result is left untouched and the tracker unchanged.
    pub fn update(
        &mut self,
        result: &mut AnalysisResult,
        announced: Option<&StageMove>,
    ) -> Result<FrameTracking, TrackError> {
        self.update_after(result, announced.map(std::slice::from_ref).unwrap_or(&[]))
    }

    /// [`Tracker::update`] after any number of stage moves since the previous
    /// frame, made in this order.
    pub fn update_after(
        &mut self,
        result: &mut AnalysisResult,
        moves: &[StageMove],
    ) -> Result<FrameTracking, TrackError> {
        let um = result.um_per_px;
        if !(um.is_finite() && um > 0.0) {
            return Err(TrackError::Calibration(um));
        }
        for m in moves {
            m.validate().map_err(TrackError::StageMove)?;
        }
        let px = self.params.to_pixels(um);
        self.frame += 1;
        let frame = self.frame;

        let default_center = result.ring.map(|r| r.center_px).unwrap_or([
            (result.width as f64 - 1.0) / 2.0,
            (result.height as f64 - 1.0) / 2.0,
        ]);
        let prior = moves.iter().fold(Rigid::IDENTITY, |acc, m| {
            m.to_rigid(default_center).after(&acc)
        });
        let shapes: Vec<Shape> = result.objects.iter().map(Shape::of).collect();
        let motion = {
            let prev: Vec<&Shape> = self.tracks.iter().map(|t| &t.shape).collect();
            estimate::estimate(&prev, &shapes, prior, &px)
        };
        for t in &mut self.tracks {
            t.shape = t.shape.moved(&motion.motion);
        }

        // Plausible pairs and their costs. A lost track's gate is widened
        // (it may have drifted unseen), but not the gain of matching it:
        // its cost is raised by the widening, and a little more, so that a
        // track seen in the frame before keeps its fibre against a lost one
        // at the same distance (the lost one would win by its wider gate
        // otherwise, and two tracks of one blob take it in turns).
        let allowed: Vec<f64> = self
            .tracks
            .iter()
            .map(|t| px.match_distance + (px.lost_drift * t.missed as f64).min(px.match_distance))
            .collect();
        let mut candidates = Vec::new();
        for (ti, t) in self.tracks.iter().enumerate() {
            let gate = 2.0 * allowed[ti];
            for (oi, s) in shapes.iter().enumerate() {
                // The same blob: the same fibre, whatever its skeleton (and
                // the skeleton's centre) says.
                let by_footprint = t.shape.footprint_distance(s);
                let (a, b) = (t.shape.centroid, s.centroid);
                let far = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) > gate * gate;
                if far && by_footprint.is_none() {
                    continue;
                }
                // A lost track's position is only a guess, so it must also
                // look like the fibre (size, direction) or be its blob:
                // otherwise a fibre pipetted in where a grasped one was
                // would inherit its id.
                if t.missed > 0 && by_footprint.is_none() && !t.shape.looks_like(s) {
                    continue;
                }
                let by_skeleton = t.shape.distance_within(s, allowed[ti]);
                let cost = match (by_skeleton, by_footprint) {
                    (Some(a), Some(b)) => a.min(b),
                    (a, b) => match a.or(b) {
                        Some(c) => c,
                        None => continue,
                    },
                };
                let cost = match t.missed {
                    0 => cost,
                    _ => (cost + (allowed[ti] - px.match_distance) + LOST_TIE_PX)
                        .min(allowed[ti] - MIN_GAIN_PX),
                };
                candidates.push(Candidate {
                    track: ti,
                    object: oi,
                    cost,
                });
            }
        }
        let chosen = assign::assign(&allowed, shapes.len(), &candidates);

        let mut owner: Vec<Option<usize>> = vec![None; shapes.len()];
        for (ti, o) in chosen.iter().enumerate() {
            if let Some(o) = *o {
                owner[o] = Some(ti);
            }
        }
        let mut shapes: Vec<Option<Shape>> = shapes.into_iter().map(Some).collect();
        let mut matched = 0;
        for (oi, obj) in result.objects.iter_mut().enumerate() {
            let shape = shapes[oi].take().expect("each object once");
            let t = match owner[oi] {
                Some(ti) => {
                    matched += 1;
                    let t = &mut self.tracks[ti];
                    t.stable_frames = if t.missed == 0 && t.object.status == obj.status {
                        t.stable_frames + 1
                    } else {
                        1
                    };
                    t.frames_seen += 1;
                    t.last_seen = frame;
                    t.missed = 0;
                    t.shape = shape;
                    t
                }
                None => {
                    let id = self.next_id;
                    self.next_id += 1;
                    self.tracks.push(Track {
                        id,
                        object: obj.clone(),
                        shape,
                        frames_seen: 1,
                        stable_frames: 1,
                        first_seen: frame,
                        last_seen: frame,
                        missed: 0,
                    });
                    self.tracks.last_mut().expect("just pushed")
                }
            };
            obj.track_id = Some(t.id);
            obj.stable_frames = Some(t.stable_frames);
            t.object = obj.clone();
        }
        let started = result.objects.len() - matched;

        let mut lost = 0;
        let mut retired = 0;
        let max_lost = self.params.max_lost_frames as u64;
        let held = &self.held;
        self.tracks.retain_mut(|t| {
            if t.last_seen == frame {
                return true;
            }
            t.missed += 1;
            if t.missed > max_lost && held.binary_search(&t.id).is_err() {
                retired += 1;
                false
            } else {
                lost += 1;
                true
            }
        });
        let summary = FrameTracking {
            frame,
            motion,
            matched,
            started,
            lost,
            retired,
        };
        self.last = Some(summary.clone());
        Ok(summary)
    }

    /// The state of track `id` after the latest frame.
    pub fn track(&self, id: u64) -> TrackState {
        match self.tracks.binary_search_by_key(&id, |t| t.id) {
            Ok(i) => {
                let t = &self.tracks[i];
                if t.missed == 0 {
                    TrackState::Active(t.report())
                } else {
                    TrackState::Lost {
                        frames: t.missed,
                        last: t.report(),
                    }
                }
            }
            Err(_) if id >= 1 && id < self.next_id => TrackState::Retired,
            Err(_) => TrackState::Unknown,
        }
    }

    /// Ids of the live tracks (seen in the latest frame, or lost but kept),
    /// in increasing order.
    pub fn live_ids(&self) -> Vec<u64> {
        self.tracks.iter().map(|t| t.id).collect()
    }

    /// Holds the tracks `ids` (replacing those held before): while held, a
    /// track unseen for longer than `max_lost_frames` is kept as lost, not
    /// retired, so the fibre gets its id back when it is seen again. Ids not
    /// live now are ignored (a retired id stays retired).
    pub fn hold(&mut self, ids: &[u64]) {
        self.held = ids.to_vec();
        self.held.sort_unstable();
        self.held.dedup();
    }

    /// The tracks held now.
    pub fn held(&self) -> &[u64] {
        &self.held
    }

    /// The id the next new track gets: every id below it was issued.
    pub fn next_id(&self) -> u64 {
        self.next_id
    }

    /// The objects of the tracks seen in the latest frame (with their
    /// `track_id`), in increasing id order.
    pub fn seen_objects(&self) -> impl Iterator<Item = &FibreObject> {
        self.tracks
            .iter()
            .filter(|t| t.missed == 0)
            .map(|t| &t.object)
    }

    /// How the latest frame was tracked, if any was.
    pub fn last_frame(&self) -> Option<&FrameTracking> {
        self.last.as_ref()
    }

    /// Retires every track (e.g. when the source restarts on another scene);
    /// ids issued so far are still never reused.
    pub fn retire_all(&mut self) {
        self.tracks.clear();
    }
}
