//! From image pixels to the bench: stage coordinates of the grasp points and
//! the rotary-table rotation that aligns a fibre's grasp axis with the grippers
//! (the paper's Fig. 2, step b).
//!
//! Measuring the map is `fibregrasp calibrate`'s, from parts kept pure here:
//! [`positions`] (the stage positions, from a file or typed), [`settle`]
//! (each fibre's point in a result, and when a position has settled),
//! [`follow`] (the same fibres found again after a move) and [`fit`] (the
//! linear part of `px_to_stage_um` by least squares, with residuals).

use crate::config::CalibrationConfig;
use crate::contract::{fold_axis_deg, AnalysisResult};
use crate::mat2::{self, Mat2};
use crate::track::StageMove;
use crate::validate::ParamError;

pub mod fit;
pub mod follow;
pub mod positions;
pub mod settle;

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
    /// use fibregrasp::calibration::Calibration;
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

    /// Maps a stage position (µm) back to pixels: the inverse of
    /// [`to_stage`](Calibration::to_stage).
    ///
    /// ```
    /// use fibregrasp::calibration::Calibration;
    /// let c = Calibration { px_to_stage_um: Some([[11.0, 0.0, -100.0], [0.0, -11.0, 50.0]]), gripper_axis_deg: None };
    /// assert_eq!(c.to_px([10.0, 28.0]), Some([10.0, 2.0]));
    /// ```
    pub fn to_px(&self, q: [f64; 2]) -> Option<[f64; 2]> {
        let (inv, [b0, b1]) = self.inverse()?;
        Some(mat2::mul_vec(inv, [q[0] - b0, q[1] - b1]))
    }

    /// The inverse of the linear part, and the offset `[c, f]`; `None`
    /// without a transform (a configured one is never singular: see
    /// [`CalibrationConfig::validate`]).
    fn inverse(&self) -> Option<(Mat2, [f64; 2])> {
        let m = self.px_to_stage_um?;
        let inv = mat2::inverse([[m[0][0], m[0][1]], [m[1][0], m[1][1]]])?;
        Some((inv, [m[0][2], m[1][2]]))
    }

    /// A stage move given in the bench's units, as the image sees it.
    ///
    /// The stage turned by `rotation_deg` (degrees in stage coordinates, from
    /// +X towards +Y, as `table_rotation_deg`) about `center_stage_um`, then
    /// shifted by `translation_stage_um`. Seen through the calibration `A`,
    /// a pixel `p` moves to `A⁻¹(move(A(p)))`: a rotation about
    /// `A⁻¹(center)` by the same angle, or by its opposite when the
    /// calibration mirrors the image (the usual y-down image, y-up stage),
    /// then a shift by the linear part's inverse applied to the translation.
    /// For a calibration with shear or unequal axis scales that motion is not
    /// rigid; its rotation is the closest one, and the tracker corrects the
    /// rest against the fibres. Without a centre, the rotation is about the
    /// ring's centre found in the image, as for a move in pixels.
    ///
    /// ```
    /// use fibregrasp::calibration::Calibration;
    /// // 11 µm per pixel, stage +Y up the image.
    /// let c = Calibration { px_to_stage_um: Some([[11.0, 0.0, 0.0], [0.0, -11.0, 0.0]]), gripper_axis_deg: None };
    /// let m = c.stage_move_to_px(30.0, Some([1100.0, -2200.0]), [110.0, 0.0]).unwrap();
    /// assert!((m.rotation_deg + 30.0).abs() < 1e-9); // mirrored: the other way on screen
    /// assert_eq!(m.center_px, Some([100.0, 200.0]));
    /// assert_eq!(m.translation_px, [10.0, 0.0]);
    /// ```
    pub fn stage_move_to_px(
        &self,
        rotation_deg: f64,
        center_stage_um: Option<[f64; 2]>,
        translation_stage_um: [f64; 2],
    ) -> Result<StageMove, ParamError> {
        let plausible = |v: &[f64; 2]| v.iter().all(|c| c.is_finite() && c.abs() <= 1.0e9);
        if let Some(c) = &center_stage_um {
            if !plausible(c) {
                return Err(ParamError::new(
                    "center_stage_um",
                    format!("must be two finite stage coordinates in µm, got {c:?}"),
                ));
            }
        }
        if !plausible(&translation_stage_um) {
            return Err(ParamError::new(
                "translation_stage_um",
                format!("must be two finite stage offsets in µm, got {translation_stage_um:?}"),
            ));
        }
        if !rotation_deg.is_finite() {
            return Err(ParamError::new(
                "rotation_deg",
                format!("must be a finite angle, got {rotation_deg}"),
            ));
        }
        let Some((inv, _)) = self.inverse() else {
            return Err(ParamError::new(
                "calibration.px_to_stage_um",
                "a stage move in stage units needs the pixel -> stage calibration \
                 ([calibration] px_to_stage_um); without it give center_px and \
                 translation_px in pixels",
            ));
        };
        let m = self.px_to_stage_um.expect("an inverse means a transform");
        let lin = [[m[0][0], m[0][1]], [m[1][0], m[1][1]]];
        // N = L⁻¹·R·L, the rotation as the image sees it; its closest
        // rotation's angle is atan2(n10 − n01, n00 + n11).
        let (s, c) = rotation_deg.to_radians().sin_cos();
        let n = mat2::mul(inv, mat2::mul([[c, -s], [s, c]], lin));
        let image_deg = (n[1][0] - n[0][1]).atan2(n[0][0] + n[1][1]).to_degrees();
        let center_px = center_stage_um.map(|c| self.to_px(c).expect("an inverse"));
        let move_px = StageMove {
            rotation_deg: image_deg,
            center_px,
            translation_px: mat2::mul_vec(inv, translation_stage_um),
        };
        move_px.validate()?;
        Ok(move_px)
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
                grasp: Some(Grasp {
                    points_px,
                    span_um: 0.0,
                    axis_deg,
                    points_stage_um: None,
                    table_rotation_deg: None,
                }),
                ..FibreObject::new(0, Status::Graspable, [0, 0, 10, 10], 10, vec![])
            }],
            timing_ms: Timing::default(),
            width_reference: None,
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

    /// Where pixel `p` goes when the stage makes the move in stage units:
    /// to the stage, moved there, and back (the slow obvious way).
    fn through_the_stage(
        cal: &Calibration,
        p: [f64; 2],
        deg: f64,
        c: [f64; 2],
        t: [f64; 2],
    ) -> [f64; 2] {
        let q = cal.to_stage(p).unwrap();
        let (s, co) = deg.to_radians().sin_cos();
        let (x, y) = (q[0] - c[0], q[1] - c[1]);
        cal.to_px([c[0] + co * x - s * y + t[0], c[1] + s * x + co * y + t[1]])
            .unwrap()
    }

    #[test]
    fn stage_moves_convert_to_the_same_motion_of_the_image() {
        let (s, c) = 20f64.to_radians().sin_cos();
        let calibrations = [
            // 11 µm/px, stage +Y up the image (mirrored), offset.
            [[11.0, 0.0, -13_000.0], [0.0, -11.0, 11_000.0]],
            // Turned by 20°, 9.5 µm/px, not mirrored.
            [[9.5 * c, -9.5 * s, 500.0], [9.5 * s, 9.5 * c, -700.0]],
            // Turned and mirrored.
            [[9.5 * c, 9.5 * s, 0.0], [9.5 * s, -9.5 * c, 0.0]],
        ];
        for m in calibrations {
            let cal = Calibration {
                px_to_stage_um: Some(m),
                gripper_axis_deg: None,
            };
            for (deg, centre, shift) in [
                (30.0, [-1000.0, 2500.0], [0.0, 0.0]),
                (-90.0, [0.0, 0.0], [350.0, -120.0]),
                (0.0, [5.0, 5.0], [-44.0, 88.0]),
                (135.0, [12_345.0, -6_789.0], [1.0, 2.0]),
            ] {
                let mv = cal.stage_move_to_px(deg, Some(centre), shift).unwrap();
                let rigid = mv.to_rigid([0.0, 0.0]);
                for p in [[0.0, 0.0], [2452.0, 0.0], [1226.0, 1028.0], [100.0, 2000.0]] {
                    let want = through_the_stage(&cal, p, deg, centre, shift);
                    let got = rigid.apply(p);
                    assert!(
                        (got[0] - want[0]).hypot(got[1] - want[1]) < 1e-6,
                        "{m:?}, {deg}° about {centre:?} + {shift:?}: {p:?} -> {got:?}, want {want:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_stage_move_without_a_centre_turns_about_the_ring() {
        let cal = Calibration {
            px_to_stage_um: Some([[11.0, 0.0, 0.0], [0.0, -11.0, 0.0]]),
            gripper_axis_deg: None,
        };
        let mv = cal.stage_move_to_px(10.0, None, [0.0, 22.0]).unwrap();
        assert_eq!(mv.center_px, None);
        assert!((mv.rotation_deg + 10.0).abs() < 1e-9);
        assert_eq!(mv.translation_px, [0.0, -2.0]);
    }

    #[test]
    fn stage_units_need_a_calibration_and_finite_values() {
        let e = Calibration::default()
            .stage_move_to_px(30.0, None, [0.0, 0.0])
            .unwrap_err();
        assert_eq!(e.key, "calibration.px_to_stage_um");
        assert!(e.message.contains("center_px"), "{e:?}");
        let cal = Calibration {
            px_to_stage_um: Some([[11.0, 0.0, 0.0], [0.0, 11.0, 0.0]]),
            gripper_axis_deg: None,
        };
        let key = |r: Result<StageMove, ParamError>| r.unwrap_err().key;
        assert_eq!(
            key(cal.stage_move_to_px(1.0, Some([f64::NAN, 0.0]), [0.0, 0.0])),
            "center_stage_um"
        );
        assert_eq!(
            key(cal.stage_move_to_px(1.0, None, [0.0, f64::INFINITY])),
            "translation_stage_um"
        );
        assert_eq!(
            key(cal.stage_move_to_px(f64::NAN, None, [0.0, 0.0])),
            "rotation_deg"
        );
        // A stage shift beyond any image.
        assert_eq!(
            key(cal.stage_move_to_px(0.0, None, [1.0e8, 0.0])),
            "translation_px"
        );
    }
}
