//! The tracker as a step of the analysis worker: every result gets its
//! `track_id`s right after the analysis and the calibration, before it is
//! published. The tracker itself is shared state, in the hub
//! ([`Tracking`]), so the server can reach it too.

use std::sync::Arc;

use super::stage::ResultStage;
use crate::contract::AnalysisResult;
use crate::hub::Tracking;

/// The worker's step that tracks every result.
pub struct TrackingStage(pub Arc<Tracking>);

impl ResultStage for TrackingStage {
    fn apply(&mut self, seq: u64, result: &mut AnalysisResult) {
        self.0.apply(seq, result);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{FibreObject, Status, Timing, SCHEMA};
    use crate::track::{TrackState, TrackingParams};

    #[test]
    fn the_stage_tracks_into_the_shared_tracker() {
        let t = Tracking::new(TrackingParams::default()).unwrap();
        let mut stage: Box<dyn ResultStage> = Box::new(TrackingStage(t.clone()));
        let mut r = AnalysisResult {
            schema: SCHEMA.into(),
            width: 640,
            height: 480,
            um_per_px: 11.0,
            params: serde_json::Value::Null,
            ring: None,
            objects: vec![FibreObject::new(
                0,
                Status::Graspable,
                [100, 200, 249, 200],
                450,
                (100..250).map(|x| [x, 200]).collect(),
            )],
            timing_ms: Timing::default(),
            width_reference: None,
        };
        stage.apply(3, &mut r);
        let id = r.objects[0].track_id.expect("a track id");
        assert!(matches!(t.track(id), (TrackState::Active(_), Some(3))));
    }
}
