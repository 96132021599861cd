//! The live page's `frame` event: what its table needs of a result —
//! everything but the skeletons' pixels (the picture shows them), so that an
//! event is a few hundred bytes per fibre rather than the full document. The
//! reason goes whole (its message is the status' tooltip).
//!
//! Written with its keys in alphabetical order at every depth
//! ([`to_sorted_json`](super::to_sorted_json)); the schema is
//! `docs/schema/live.frame.json`.

use schemars::JsonSchema;
use serde::Serialize;

use crate::contract::{FibreObject, Grasp, Reason, Ring, Status};

/// One analysed frame, for the page's table.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct FrameEvent<'a> {
    /// The result's age when the event was made (ms).
    pub age_ms: f64,
    /// Wall time of the analysis (ms).
    pub analysis_ms: f64,
    /// The open grasp attempts' targets (`track_id`), empty when none is open.
    pub attempt_track_ids: &'a [u64],
    /// When the frame was captured (ms since the Unix epoch).
    pub captured_unix_ms: f64,
    /// Whether the result may be called fresh.
    pub fresh: bool,
    /// The frame's height (px).
    pub height: u32,
    /// The objects, without their skeletons.
    pub objects: Vec<EventObject<'a>>,
    /// The circle fitted to the ring's inner border, if one was found.
    pub ring: &'a Option<Ring>,
    /// The source's frame number.
    pub seq: u64,
    /// Micrometres per pixel.
    pub um_per_px: f64,
    /// The frame's width (px).
    pub width: u32,
}

/// An object of a [`FrameEvent`]: the result's object less its skeleton;
/// every field is written, `null` when the result has none.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct EventObject<'a> {
    /// Pixels of the blob.
    pub area_px: u32,
    /// `[x_min, y_min, x_max, y_max]` of the blob's pixels, inclusive.
    pub bbox_px: [u32; 4],
    /// Distance from the skeleton to the nearest other foreground (µm),
    /// for single fibres.
    pub clearance_um: Option<f64>,
    /// `L(n) / F_max − 1`, for single fibres.
    pub curl: Option<f64>,
    /// The chosen grasp, only when `status` is `graspable`.
    pub grasp: Option<&'a Grasp>,
    /// Index in the result's `objects` (per frame).
    pub id: u32,
    /// Fibre length (µm), for single fibres.
    pub length_um: Option<f64>,
    /// Why it has its status: the rule that decided it, with the evidence.
    pub reason: Option<&'a Reason>,
    /// Consecutive frames its track has had this status, when tracked.
    pub stable_frames: Option<u64>,
    /// The verdict.
    pub status: Status,
    /// Its identity across frames, when tracked.
    pub track_id: Option<u64>,
    /// Median width along the centreline (µm), for single fibres.
    pub width_um: Option<f64>,
}

impl<'a> From<&'a FibreObject> for EventObject<'a> {
    fn from(o: &'a FibreObject) -> Self {
        EventObject {
            area_px: o.area_px,
            bbox_px: o.bbox_px,
            clearance_um: o.clearance_um,
            curl: o.curl,
            grasp: o.grasp.as_ref(),
            id: o.id,
            length_um: o.length_um,
            reason: o.reason.as_ref(),
            stable_frames: o.stable_frames,
            status: o.status,
            track_id: o.track_id,
            width_um: o.width_um,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::to_sorted_json;

    #[test]
    fn an_event_has_every_field_sorted_with_nulls_and_no_skeleton() {
        let o = FibreObject {
            track_id: Some(12),
            length_um: Some(1250.5),
            ..FibreObject::new(2, Status::TooLong, [4, 5, 6, 5], 9, vec![[4, 5], [5, 5]])
        };
        let event = FrameEvent {
            age_ms: 64.2,
            analysis_ms: 31.0,
            attempt_track_ids: &[12],
            captured_unix_ms: 1.5e12,
            fresh: true,
            height: 30,
            objects: vec![EventObject::from(&o)],
            ring: &None,
            seq: 812,
            um_per_px: 11.0,
            width: 40,
        };
        assert_eq!(
            to_sorted_json(&event),
            r#"{"age_ms":64.2,"analysis_ms":31.0,"attempt_track_ids":[12],"captured_unix_ms":1500000000000.0,"fresh":true,"height":30,"objects":[{"area_px":9,"bbox_px":[4,5,6,5],"clearance_um":null,"curl":null,"grasp":null,"id":2,"length_um":1250.5,"reason":null,"stable_frames":null,"status":"too_long","track_id":12,"width_um":null}],"ring":null,"seq":812,"um_per_px":11.0,"width":40}"#
        );
    }
}
