//! `[calibration]`: pixel → stage coordinates for the bench.

use serde::{Deserialize, Serialize};

use crate::validate::{check, ParamError};

/// `[calibration]`: from image pixels to the bench's stage.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Affine map pixel → stage µm, rows `[a, b, c]` and `[d, e, f]`:
    /// `X = a·x + b·y + c`, `Y = d·x + e·y + f`. When set, grasps carry `points_stage_um`.
    pub px_to_stage_um: Option<[[f64; 3]; 2]>,
    /// Direction of the grippers' closing axis in stage coordinates (degrees from
    /// +X towards +Y). When set, graspable fibres carry `table_rotation_deg`.
    pub gripper_axis_deg: Option<f64>,
}

impl CalibrationConfig {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        if let Some(m) = &self.px_to_stage_um {
            check(
                m.iter().flatten().all(|v| v.is_finite()),
                "px_to_stage_um",
                || "every coefficient must be a finite number".into(),
            )?;
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            check(det.abs() > 1e-12, "px_to_stage_um", || {
                "the 2x2 part is singular: it would map the image onto a line".into()
            })?;
        }
        if let Some(a) = self.gripper_axis_deg {
            check(a.is_finite(), "gripper_axis_deg", || {
                format!("must be a finite angle, got {a}")
            })?;
        }
        Ok(())
    }
}
