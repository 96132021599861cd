//! `sim_place`: the simulated camera puts a pair's A down across its B, as
//! the plan says, with the errors asked for, so that `pairs` →
//! `sim_place` → `pair_check` runs without a bench.
//!
//! `{"cmd":"sim_place","lift":7,"base":2}` (a pair `pairs` proposed;
//! options `turn_deg` (0) and `shift_um` (`[0,0]`): the put-down's errors,
//! A turned about its middle and shifted; `push_base_um` (`[0,0]`): B pushed
//! at the same time) answers `{"ok":true,"shown_from_seq":61}`: from frame
//! 61 on A lies where it was put. Only the simulated camera's drifting
//! scene plays it (`not_simulated` otherwise); a put-down while another
//! waits for its frame is `busy`; a pair never proposed is `unknown_pair`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::protocol::answer::Always;

/// The request's options.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimPlaceRequest {
    /// A's `track_id`.
    pub lift: u64,
    /// B's `track_id`.
    pub base: u64,
    /// Error: A turned by this much more (degrees).
    #[serde(default)]
    pub turn_deg: f64,
    /// Error: A shifted by this much more (µm, image axes).
    #[serde(default)]
    pub shift_um: [f64; 2],
    /// B pushed by this much at the same time (µm, image axes).
    #[serde(default)]
    pub push_base_um: [f64; 2],
}

/// What `sim_place` answers.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct SimPlaceAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The first frame in which A lies where it was put.
    pub shown_from_seq: u64,
}
