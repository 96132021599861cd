//! `pair_check`: after the bench put A down, does it cross B as planned?
//!
//! `{"cmd":"pair_check","lift":7,"base":2}` (the two track ids of a pair
//! `pairs` proposed; option `"min_seq": N` waits, up to the server's
//! timeout, for a frame newer than N, e.g. the frame before the put-down)
//! answers for the latest frame `seq`: `{"ok":true,"seq":60,
//! "planned_seq":41,"lift":7,"base":2,"outcome":"crossed","message":..,
//! "crossing_px":[x,y],"crossing_stage_um":[x,y],"angle_deg":88.9,
//! "angle_within_tolerance":true,"free_um":{"lift":[a,b],"base":[a,b]},
//! "deviation":{"crossing_um":6.1,"angle_deg":-1.1,"free_um":{..},
//! "place_um":[a,b]},"base_moved_um":3.2,"lift_grasp_px":[[x,y],[x,y]],
//! "objects":[5,5],"plan":{<the pair as proposed>}}`. `outcome` is
//! `crossed`, `not_crossed`, `moved` (B disturbed beyond `[pairs]
//! moved_um`) or `lost`; the measured fields are `null` where they do not
//! apply. A and B are found by their shapes before the move, so both ids
//! keep naming their fibres though the crossing makes them one object
//! (`objects` gives it twice). Each check is logged (`[pairs] log`). A pair
//! never proposed is `unknown_pair`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::pairs::{PairCheck, PairPlan};
use crate::protocol::answer::Always;

/// The request's options.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PairCheckRequest {
    /// A's `track_id` (the fibre put down).
    pub lift: u64,
    /// B's `track_id` (the fibre it was laid across).
    pub base: u64,
    /// Wait for a frame after this one.
    #[serde(default)]
    pub min_seq: Option<u64>,
}

/// What `pair_check` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct PairCheckAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The frame checked.
    pub seq: u64,
    /// The frame the pair was planned on.
    pub planned_seq: u64,
    /// A's `track_id`.
    pub lift: u64,
    /// B's `track_id`.
    pub base: u64,
    /// The verdict and what was measured.
    #[serde(flatten)]
    pub check: PairCheck,
    /// The pair as it was proposed.
    pub plan: PairPlan,
}
