//! `sim_grasp`: the simulated camera plays a grasp attempt on a tracked
//! fibre, so that the attempts' protocol can be tried without a bench.
//!
//! `{"cmd":"sim_grasp","track_id":7,"action":"push"}` (actions `lift`,
//! `leave`, `push`, `turn`; options `push_um` (default 200), `turn_deg`
//! (20), `nudge_um` (0: neighbours within `neighbour_um`, default 1000, are
//! pushed this far away), `jaw_frames` (20)) answers
//! `{"ok":true,"shown_from_seq":41,"clear_from_seq":61}`: the jaws are in
//! frames 41 to 60; from frame 61 the fibre lies as the play left it. Only
//! the simulated camera's drifting scene plays grasps (`not_simulated`
//! otherwise); a play while another runs is `busy`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::protocol::answer::Always;
use crate::source::sim::grasp::{GraspAction, Scheduled};

/// What `sim_grasp` answers when the play is taken.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct SimGraspAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The frames the jaws are in, and the first clear of them.
    #[serde(flatten)]
    pub scheduled: Scheduled,
}

/// The request's options.
#[derive(Debug, Clone, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimGraspRequest {
    /// The fibre played on.
    pub track_id: u64,
    /// What happens to it.
    pub action: GraspAction,
    /// `push`: how far (µm).
    #[serde(default = "default_push")]
    pub push_um: f64,
    /// `turn`: how far (degrees).
    #[serde(default = "default_turn")]
    pub turn_deg: f64,
    /// Neighbours pushed away this far (µm).
    #[serde(default)]
    pub nudge_um: f64,
    /// Reach of the nudge (µm).
    #[serde(default = "default_reach")]
    pub neighbour_um: f64,
    /// Frames the jaws are in the view.
    #[serde(default = "default_jaw_frames")]
    pub jaw_frames: u32,
}

fn default_push() -> f64 {
    200.0
}

fn default_turn() -> f64 {
    20.0
}

fn default_reach() -> f64 {
    1000.0
}

fn default_jaw_frames() -> u32 {
    20
}
