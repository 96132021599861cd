//! The simulated grasp: a grasp attempt the simulated camera plays, asked
//! for by the server (`sim_grasp`) and drawn by the drifting scene (its
//! `playing` module), so that the demo and the tests exercise the
//! attempts' protocol end to end.
//!
//! A neutral cell like the simulated [`stage`](super::stage): the server puts a [`GraspPlay`]
//! in, the camera takes it out when it draws its next frame. While it plays,
//! two dark gripper jaws come in from the nearer side edge of the frame and
//! close over the fibre, hiding it and whatever else lies under them; half
//! way through the fibre is lifted (removed), left, pushed or turned, and its
//! neighbours are nudged; then the jaws are gone.

use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

/// What the grippers do to the fibre.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum GraspAction {
    /// The fibre comes up: it is gone.
    Lift,
    /// The grippers miss: the fibre stays as it lay.
    Leave,
    /// The fibre is pushed across its axis by `push_um`.
    Push,
    /// The fibre is turned about its middle by `turn_deg`.
    Turn,
}

/// One simulated attempt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspPlay {
    /// Where the target fibre's centre is seen (image px): the fibre played
    /// on is the one nearest to it.
    pub at_px: [f64; 2],
    /// What happens to it.
    pub action: GraspAction,
    /// `push`: how far (µm).
    pub push_um: f64,
    /// `turn`: how far (degrees).
    pub turn_deg: f64,
    /// The fibres within `neighbour_um` of the target are pushed this far
    /// away from it (µm); 0: left alone.
    pub nudge_um: f64,
    /// Reach of the nudge (µm, closest approach to the target).
    pub neighbour_um: f64,
    /// Frames the jaws are in the view.
    pub jaw_frames: u32,
}

impl GraspPlay {
    /// Checks the values, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |v: f64, hi: f64| v.is_finite() && (0.0..=hi).contains(&v);
        if !self.at_px.iter().all(|v| v.is_finite()) {
            return Err("`at_px` must be finite".into());
        }
        if !ok(self.push_um, 10_000.0) {
            return Err(format!(
                "`push_um` must be within 0..=10000, got {}",
                self.push_um
            ));
        }
        if !ok(self.turn_deg.abs(), 180.0) {
            return Err(format!(
                "`turn_deg` must be within -180..=180, got {}",
                self.turn_deg
            ));
        }
        if !ok(self.nudge_um, 10_000.0) || !ok(self.neighbour_um, 100_000.0) {
            return Err(format!(
                "`nudge_um` must be within 0..=10000 and `neighbour_um` within 0..=100000, got {} and {}",
                self.nudge_um, self.neighbour_um
            ));
        }
        if !(2..=10_000).contains(&self.jaw_frames) {
            return Err(format!(
                "`jaw_frames` must be within 2..=10000, got {}",
                self.jaw_frames
            ));
        }
        Ok(())
    }
}

/// When a play is seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct Scheduled {
    /// The first frame with the jaws in it.
    pub shown_from_seq: u64,
    /// The first frame after them, with the fibre as the play left it.
    pub clear_from_seq: u64,
}

#[derive(Debug, Default)]
struct Cell {
    /// The play asked for, not yet taken by the camera.
    pending: Option<GraspPlay>,
    /// The number of the next frame the camera draws.
    next_seq: u64,
    /// Frames after this one are clear of the last play's jaws.
    busy_until: u64,
    /// Plays so far.
    played: u64,
}

/// The shared cell; clones share it.
#[derive(Debug, Clone, Default)]
pub struct SimGrasp(Arc<Mutex<Cell>>);

impl SimGrasp {
    /// A cell with nothing to play.
    pub fn new() -> Self {
        Self::default()
    }

    fn cell(&self) -> std::sync::MutexGuard<'_, Cell> {
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Asks for `play` from the next frame the camera draws; refused while
    /// another play is asked for or playing.
    ///
    /// ```
    /// use fibregrasp::source::sim::grasp::{GraspAction, GraspPlay, SimGrasp};
    /// let g = SimGrasp::new();
    /// let play = GraspPlay { at_px: [100.0, 80.0], action: GraspAction::Lift, push_um: 0.0,
    ///     turn_deg: 0.0, nudge_um: 0.0, neighbour_um: 1000.0, jaw_frames: 20 };
    /// let s = g.request(play).unwrap();
    /// assert_eq!((s.shown_from_seq, s.clear_from_seq), (0, 20));
    /// assert!(g.request(play).is_err());
    /// assert_eq!(g.take(0), Some(play));
    /// ```
    pub fn request(&self, play: GraspPlay) -> Result<Scheduled, String> {
        play.validate()?;
        let mut c = self.cell();
        if c.pending.is_some() || c.busy_until > c.next_seq {
            return Err(format!(
                "a simulated grasp is still playing (until frame {})",
                c.busy_until.max(c.next_seq)
            ));
        }
        c.pending = Some(play);
        let from = c.next_seq;
        c.busy_until = from + play.jaw_frames as u64;
        Ok(Scheduled {
            shown_from_seq: from,
            clear_from_seq: from + play.jaw_frames as u64,
        })
    }

    /// The play to start in frame `seq`, which the camera is about to draw.
    pub fn take(&self, seq: u64) -> Option<GraspPlay> {
        let mut c = self.cell();
        c.next_seq = c.next_seq.max(seq + 1);
        let p = c.pending.take();
        if let Some(p) = &p {
            // Counted from the frame it really starts in.
            c.busy_until = seq + p.jaw_frames as u64;
            c.played += 1;
        }
        p
    }

    /// Plays so far.
    pub fn played(&self) -> u64 {
        self.cell().played
    }
}
