//! `pairs`: which fibre to lift and lay across which, for a bond.
//!
//! `{"cmd":"pairs"}` (option `"limit": N`, at most `[pairs] max_pairs`)
//! answers, for the latest frame `seq`, the pairs the plan proposes, best
//! first: `{"ok":true,"seq":41,"pairs":[{"lift":{"track_id":7,"object":3},
//! "base":{"track_id":2,"object":0},"crossing_px":[x,y],
//! "crossing_stage_um":[x,y],"angle_deg":90,"free_um":{"lift":[a,b],
//! "base":[a,b]},"grasp_px":[[x,y],[x,y]],"place_px":[[x,y],[x,y]],
//! "place_stage_um":[[x,y],[x,y]],"turn_deg":..,"score":0.82}]}`. `object`
//! is the index in `objects` of frame `seq`; `place_px` is where A's two
//! grasp points (in the order of its `grasp.points_px`) must be put down
//! for A to cross B at C at `angle_deg`. The stage positions are `null`
//! without `[calibration] px_to_stage_um`. The plans are kept for
//! `pair_check`. No frame analysed yet is `no_result`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::pairs::PairPlan;
use crate::protocol::answer::Always;

/// The request's options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PairsRequest {
    /// Pairs listed at most (default and most: `[pairs] max_pairs`).
    #[serde(default)]
    pub limit: Option<usize>,
}

/// What `pairs` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct PairsAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The frame planned on: `object` indices are into its result.
    pub seq: u64,
    /// The pairs, best first.
    pub pairs: Vec<PairPlan>,
}
