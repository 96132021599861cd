//! From image pixels to the bench: stage coordinates of the grasp points and
//! the rotary-table rotation that aligns a fibre's grasp axis with the grippers
//! (the paper's Fig. 2, step b).

use crate::config::CalibrationConfig;
use crate::contract::{fold_axis_deg, AnalysisResult};

/// A validated calibration.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Calibration {
    /// Pixel → stage µm, rows `[a, b, c]`, `[d, e, f]`.
    pub px_to_stage_um: Option<[[f64; 3]; 2]>,
    /// The grippers' closing axis in stage coordinates (degrees).
    pub gripper_axis_deg: Option<f64>,
}

impl From<&CalibrationConfig> for Calibration {
    fn from(c: &CalibrationConfig) -> Self {
        Calibration {
            px_to_stage_um: c.px_to_stage_um,
            gripper_axis_deg: c.gripper_axis_deg,
        }
    }
}

impl Calibration {
    /// Maps a pixel position to stage µm.
    ///
    /// ```
    /// use fibregrasp::pipeline::calibration::Calibration;
    /// let c = Calibration { px_to_stage_um: Some([[11.0, 0.0, -100.0], [0.0, -11.0, 50.0]]), gripper_axis_deg: None };
    /// assert_eq!(c.to_stage([10.0, 2.0]), Some([10.0, 28.0]));
    /// ```
    pub fn to_stage(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        self.px_to_stage_um.map(|m| {
            [
                m[0][0] * p[0] + m[0][1] * p[1] + m[0][2],
                m[1][0] * p[0] + m[1][1] * p[1] + m[1][2],
            ]
        })
    }

    /// Whether there is anything to add to a result.
    pub fn is_empty(&self) -> bool {
        self.px_to_stage_um.is_none() && self.gripper_axis_deg.is_none()
    }

    /// Adds `points_stage_um` and `table_rotation_deg` to every grasp.
    ///
    /// The rotation θ (degrees, from +X towards +Y, in (−90, 90]) turns the
    /// grasp axis onto the gripper axis: a fibre whose axis lies at `a` in stage
    /// coordinates lies at `a + θ` after the table turned by θ. The axis is
    /// measured in stage coordinates when a transform is set (it may rotate or
    /// mirror the image), else in the image.
    pub fn apply(&self, result: &mut AnalysisResult) {
        if self.is_empty() {
            return;
        }
        for grasp in result.objects.iter_mut().filter_map(|o| o.grasp.as_mut()) {
            let [b, e] = grasp.points_px;
            let axis_deg = match (self.to_stage(b), self.to_stage(e)) {
                (Some(bs), Some(es)) => {
                    grasp.points_stage_um = Some([bs, es]);
                    (es[1] - bs[1]).atan2(es[0] - bs[0]).to_degrees()
                }
                _ => grasp.axis_deg,
            };
            if let Some(g) = self.gripper_axis_deg {
                grasp.table_rotation_deg = Some(fold_axis_deg(g - axis_deg));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{FibreObject, Grasp, Status, Timing};

    fn result_with_grasp(points_px: [[f64; 2]; 2], axis_deg: f64) -> AnalysisResult {
        AnalysisResult {
            schema: crate::contract::SCHEMA.into(),
            width: 100,
            height: 100,
            um_per_px: 11.0,
            params: serde_json::Value::Null,
            ring: None,
            objects: vec![FibreObject {
                id: 0,
                status: Status::Graspable,
                bbox_px: [0, 0, 10, 10],
                area_px: 10,
                skeleton_px: vec![],
                length_um: None,
                curl: None,
                clearance_um: None,
                width_um: None,
                grasp: Some(Grasp {
                    points_px,
                    span_um: 0.0,
                    axis_deg,
                    points_stage_um: None,
                    table_rotation_deg: None,
                }),
                track_id: None,
                stable_frames: None,
            }],
            timing_ms: Timing::default(),
        }
    }

    #[test]
    fn no_calibration_adds_nothing() {
        let mut r = result_with_grasp([[0.0, 0.0], [10.0, 10.0]], 45.0);
        let before = r.clone();
        Calibration::default().apply(&mut r);
        assert_eq!(r, before);
    }

    #[test]
    fn stage_points_and_table_rotation() {
        // Image axes scaled by 11 µm, y flipped (stage +Y points up the image).
        let cal = Calibration {
            px_to_stage_um: Some([[11.0, 0.0, 0.0], [0.0, -11.0, 0.0]]),
            gripper_axis_deg: Some(0.0),
        };
        // In the image the axis goes down-right at +45°; on the stage it is −45°.
        let mut r = result_with_grasp([[0.0, 0.0], [10.0, 10.0]], 45.0);
        cal.apply(&mut r);
        let g = r.objects[0].grasp.as_ref().unwrap();
        assert_eq!(g.points_stage_um, Some([[0.0, 0.0], [110.0, -110.0]]));
        assert!((g.table_rotation_deg.unwrap() - 45.0).abs() < 1e-9);
    }

    #[test]
    fn rotation_without_transform_uses_the_image_axis() {
        let cal = Calibration {
            px_to_stage_um: None,
            gripper_axis_deg: Some(90.0),
        };
        let mut r = result_with_grasp([[0.0, 0.0], [10.0, 0.0]], 0.0);
        cal.apply(&mut r);
        let g = r.objects[0].grasp.as_ref().unwrap();
        assert_eq!(g.points_stage_um, None);
        assert_eq!(g.table_rotation_deg, Some(90.0));
    }
}
