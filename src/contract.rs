//! The result document of one analysis, as fixed by the result contract.
//!
//! Every analysis of one image — from `fibregrasp analyze --json`, from the
//! service's TCP endpoint, from a test — produces an [`AnalysisResult`]. Other
//! programs read it, so the field names and meanings here must not change;
//! fields may be added (always optional, so older readers keep working).
//!
//! Coordinates are image pixels: `x` is the column, `y` the row, origin at the
//! top-left pixel's centre.

use serde::{Deserialize, Serialize};

/// The schema tag every result carries.
pub const SCHEMA: &str = "fibregrasp.result/1";

/// The analysis of one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisResult {
    /// Always [`SCHEMA`], so a reader can tell which contract it holds.
    pub schema: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Calibration used to turn pixel lengths into micrometres.
    pub um_per_px: f64,
    /// Every parameter actually used (the threshold as the value applied,
    /// even when it was chosen automatically).
    pub params: serde_json::Value,
    /// The plastic ring, or `None` when none was found or detection is off.
    pub ring: Option<Ring>,
    /// Every blob inside the region of interest that survived trash removal,
    /// in the paper's step-1 order (top-most, then left-most first pixel).
    pub objects: Vec<FibreObject>,
    /// Wall time of the analysis, decoding excluded.
    pub timing_ms: Timing,
}

/// The circle fitted to the ring's inner border.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ring {
    /// Centre `[x, y]` in pixels.
    pub center_px: [f64; 2],
    /// Radius of the fitted inner border, in pixels.
    pub inner_radius_px: f64,
}

/// Why an object is or is not graspable; the first that applies wins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Feret diameter above L_max: a cluster of fibres, not inspected further.
    TooLong,
    /// The pruned skeleton has a branch point or a loop, or the width profile
    /// shows two fibres lying side by side.
    Overlapping,
    /// Other foreground lies closer than d_min to the skeleton.
    TooClose,
    /// Skeleton length below l_min + 2·e_min.
    TooShort,
    /// No pair of points meets Conditions I–IV.
    NoGraspPoints,
    /// Can be grasped at `grasp.points_px`.
    Graspable,
}

impl Status {
    /// All statuses, in precedence order.
    pub const ALL: [Status; 6] = [
        Status::TooLong,
        Status::Overlapping,
        Status::TooClose,
        Status::TooShort,
        Status::NoGraspPoints,
        Status::Graspable,
    ];

    /// The contract's name of the status (`"too_long"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Status::TooLong => "too_long",
            Status::Overlapping => "overlapping",
            Status::TooClose => "too_close",
            Status::TooShort => "too_short",
            Status::NoGraspPoints => "no_grasp_points",
            Status::Graspable => "graspable",
        }
    }

    /// Whether the object was judged to be one single fibre (statuses 3–6),
    /// for which length, curl, clearance and width are reported.
    pub fn is_single_fibre(self) -> bool {
        !matches!(self, Status::TooLong | Status::Overlapping)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One blob that survived trash removal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FibreObject {
    /// Index in `objects` (per frame; not stable across frames).
    pub id: u32,
    /// The verdict.
    pub status: Status,
    /// `[x_min, y_min, x_max, y_max]` of the blob's pixels, inclusive.
    pub bbox_px: [u32; 4],
    /// Number of pixels of the (binarised, unclosed) blob.
    pub area_px: u32,
    /// The pruned skeleton's pixels `[x, y]`; for single fibres ordered from
    /// one end to the other.
    pub skeleton_px: Vec<[u32; 2]>,
    /// Fibre length L(n) in µm, for single fibres.
    pub length_um: Option<f64>,
    /// `L(n) / F_max − 1`, for single fibres.
    pub curl: Option<f64>,
    /// Distance from the skeleton to the nearest other foreground, for single
    /// fibres (capped at the search radius stated in `params`).
    pub clearance_um: Option<f64>,
    /// Median width along the centreline, for single fibres.
    pub width_um: Option<f64>,
    /// The chosen grasp, only when `status` is `graspable`.
    pub grasp: Option<Grasp>,
    /// Stable identity across frames, set by the service's tracker.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track_id: Option<u64>,
    /// How many consecutive frames this track has had its current status.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stable_frames: Option<u64>,
}

impl FibreObject {
    /// An object with what every blob has — its id, verdict, box, area and
    /// skeleton — and no measurements yet: `length_um`, `curl`,
    /// `clearance_um`, `width_um` and `grasp` are `None` (written as `null`),
    /// and so are `track_id` and `stable_frames` (left out of the document
    /// until a tracker sets them). Set the measurements that apply afterwards,
    /// or with `FibreObject { grasp: Some(g), ..FibreObject::new(..) }`.
    ///
    /// ```
    /// use fibregrasp::contract::{FibreObject, Status};
    /// let cluster = FibreObject::new(2, Status::TooLong, [4, 5, 6, 5], 9, vec![[4, 5], [5, 5], [6, 5]]);
    /// assert_eq!(
    ///     serde_json::to_string(&cluster).unwrap(),
    ///     r#"{"id":2,"status":"too_long","bbox_px":[4,5,6,5],"area_px":9,"skeleton_px":[[4,5],[5,5],[6,5]],"length_um":null,"curl":null,"clearance_um":null,"width_um":null,"grasp":null}"#
    /// );
    /// ```
    pub fn new(
        id: u32,
        status: Status,
        bbox_px: [u32; 4],
        area_px: u32,
        skeleton_px: Vec<[u32; 2]>,
    ) -> Self {
        FibreObject {
            id,
            status,
            bbox_px,
            area_px,
            skeleton_px,
            length_um: None,
            curl: None,
            clearance_um: None,
            width_um: None,
            grasp: None,
            track_id: None,
            stable_frames: None,
        }
    }
}

/// The two grasp points B and E and what follows from them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    /// B and E as `[x, y]` pixels.
    pub points_px: [[f64; 2]; 2],
    /// L(b) − L(a): fibre length between the grippers, µm.
    pub span_um: f64,
    /// Direction from the first point to the second, degrees from +x towards
    /// +y, in (−90, 90].
    pub axis_deg: f64,
    /// B and E in stage coordinates (µm), when a calibration is configured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points_stage_um: Option<[[f64; 2]; 2]>,
    /// Rotation of the rotary table (degrees) that aligns the grasp axis with
    /// the grippers, when a gripper axis is configured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table_rotation_deg: Option<f64>,
}

/// Time spent, in milliseconds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Wall time of the whole analysis, decoding excluded.
    pub total: f64,
    /// Wall time per pipeline stage, for profiling.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub stages: std::collections::BTreeMap<String, f64>,
}

/// Folds an angle in degrees into (−90, 90], the contract's range for `axis_deg`.
///
/// ```
/// use fibregrasp::contract::fold_axis_deg;
/// assert_eq!(fold_axis_deg(0.0), 0.0);
/// assert_eq!(fold_axis_deg(-90.0), 90.0);
/// assert_eq!(fold_axis_deg(180.0), 0.0);
/// assert!((fold_axis_deg(135.0) - -45.0).abs() < 1e-9);
/// ```
pub fn fold_axis_deg(deg: f64) -> f64 {
    let mut a = deg % 180.0;
    if a > 90.0 {
        a -= 180.0;
    } else if a <= -90.0 {
        a += 180.0;
    }
    if a == -0.0 {
        0.0
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_names_match_the_contract() {
        for s in Status::ALL {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.as_str()));
        }
    }

    #[test]
    fn contract_example_parses() {
        let doc = r#"{
          "schema": "fibregrasp.result/1", "width": 2452, "height": 2056, "um_per_px": 11.0,
          "params": { "threshold": 60, "l_min_um": 1000 },
          "ring": { "center_px": [1226.0, 1028.0], "inner_radius_px": 727.0 },
          "objects": [{
              "id": 0, "status": "graspable", "bbox_px": [100, 200, 340, 260], "area_px": 1450,
              "skeleton_px": [[101, 230], [102, 230]], "length_um": 2890.5, "curl": 0.043,
              "clearance_um": 812.0, "width_um": 38.5,
              "grasp": { "points_px": [[160.0, 228.0], [290.0, 240.0]], "span_um": 1436.0, "axis_deg": 5.3 }
          }],
          "timing_ms": { "total": 21.4 }
        }"#;
        let r: AnalysisResult = serde_json::from_str(doc).unwrap();
        assert_eq!(r.objects[0].status, Status::Graspable);
        let back = serde_json::to_value(&r).unwrap();
        assert!(back["objects"][0].get("track_id").is_none());
        assert_eq!(back["ring"]["inner_radius_px"], 727.0);
    }
}
