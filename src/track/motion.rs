//! Rigid motions of the scene between frames: announced stage moves, and the
//! least-squares fit of a rotation and translation to matched points.
//!
//! Angles follow the contract's `axis_deg`: from +x towards +y in image
//! coordinates (y down), so a positive angle turns clockwise on screen.

use serde::{Deserialize, Serialize};

use crate::validate::ParamError;

/// A rotation followed by a translation: `p ↦ R·p + t`, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Rotation angle in radians (from +x towards +y).
    pub angle_rad: f64,
    /// Translation `[x, y]` applied after the rotation, pixels.
    pub translation: [f64; 2],
}

impl Default for Rigid {
    fn default() -> Self {
        Rigid::IDENTITY
    }
}

impl Rigid {
    /// No motion.
    pub const IDENTITY: Rigid = Rigid {
        angle_rad: 0.0,
        translation: [0.0, 0.0],
    };

    /// A rotation by `angle_rad` about `center`, then a shift by `translation`.
    ///
    /// ```
    /// use fibregrasp::track::Rigid;
    /// let m = Rigid::about(90f64.to_radians(), [10.0, 10.0], [0.0, 0.0]);
    /// let p = m.apply([20.0, 10.0]);
    /// assert!((p[0] - 10.0).abs() < 1e-9 && (p[1] - 20.0).abs() < 1e-9);
    /// assert_eq!(m.apply([10.0, 10.0]).map(|v| v.round()), [10.0, 10.0]);
    /// ```
    pub fn about(angle_rad: f64, center: [f64; 2], translation: [f64; 2]) -> Rigid {
        let r = Rigid {
            angle_rad,
            translation: [0.0, 0.0],
        };
        let rc = r.apply(center);
        Rigid {
            angle_rad,
            translation: [
                center[0] - rc[0] + translation[0],
                center[1] - rc[1] + translation[1],
            ],
        }
    }

    /// The image of `p`.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.angle_rad.sin_cos();
        [
            c * p[0] - s * p[1] + self.translation[0],
            s * p[0] + c * p[1] + self.translation[1],
        ]
    }

    /// `self` after `first`: the motion that applies `first`, then `self`.
    pub fn after(&self, first: &Rigid) -> Rigid {
        let t = self.apply(first.translation);
        Rigid {
            angle_rad: wrap_angle(self.angle_rad + first.angle_rad),
            translation: t,
        }
    }

    /// The rotation in degrees, in (−180, 180].
    pub fn angle_deg(&self) -> f64 {
        wrap_angle(self.angle_rad).to_degrees()
    }
}

/// Wraps an angle in radians into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut r = a % tau;
    if r > std::f64::consts::PI {
        r -= tau;
    } else if r <= -std::f64::consts::PI {
        r += tau;
    }
    r
}

/// A move of the stage announced by the bench, between the previous frame and
/// the next one: the scene turns by `rotation_deg` about `center_px`, then
/// shifts by `translation_px`. Every track is predicted through it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StageMove {
    /// Rotation of the rotary table as seen in the image, degrees from +x
    /// towards +y (clockwise on screen).
    #[serde(default)]
    pub rotation_deg: f64,
    /// Centre of the rotation `[x, y]` in pixels; when absent, the centre of
    /// the ring found in the frame after the move (the well sits on the
    /// table's axis), or the image centre if there is no ring.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center_px: Option<[f64; 2]>,
    /// Shift `[x, y]` in pixels applied after the rotation.
    #[serde(default)]
    pub translation_px: [f64; 2],
}

impl StageMove {
    /// Checks the values, naming the first bad field.
    ///
    /// ```
    /// use fibregrasp::track::StageMove;
    /// let m: StageMove = serde_json::from_str(r#"{"rotation_deg": 30}"#).unwrap();
    /// assert!(m.validate().is_ok());
    /// let bad = StageMove { rotation_deg: f64::NAN, ..m };
    /// assert_eq!(bad.validate().unwrap_err().key, "rotation_deg");
    /// ```
    pub fn validate(&self) -> Result<(), ParamError> {
        if !(self.rotation_deg.is_finite() && self.rotation_deg.abs() <= 3600.0) {
            return Err(ParamError::new(
                "rotation_deg",
                format!(
                    "must be a finite angle within ±3600, got {}",
                    self.rotation_deg
                ),
            ));
        }
        let plausible = |v: &[f64; 2]| v.iter().all(|c| c.is_finite() && c.abs() <= 1.0e6);
        if let Some(c) = &self.center_px {
            if !plausible(c) {
                return Err(ParamError::new(
                    "center_px",
                    format!("must be two finite pixel coordinates, got {c:?}"),
                ));
            }
        }
        if !plausible(&self.translation_px) {
            return Err(ParamError::new(
                "translation_px",
                format!(
                    "must be two finite pixel offsets, got {:?}",
                    self.translation_px
                ),
            ));
        }
        Ok(())
    }

    /// The motion, with `default_center` standing in for a missing centre.
    pub fn to_rigid(&self, default_center: [f64; 2]) -> Rigid {
        Rigid::about(
            self.rotation_deg.to_radians(),
            self.center_px.unwrap_or(default_center),
            self.translation_px,
        )
    }
}

/// The rigid motion that best maps `from[i]` onto `to[i]` in the least-squares
/// sense (2-D Kabsch / Procrustes without scale); `None` for fewer than two
/// pairs or pairs that do not fix a rotation (all `from` points coincide).
///
/// Written here because it is a dozen lines of closed form in 2-D.
///
/// ```
/// use fibregrasp::track::{fit_rigid, Rigid};
/// let m = Rigid::about(0.5, [3.0, 4.0], [1.0, -2.0]);
/// let from = [[0.0, 0.0], [10.0, 0.0], [0.0, 5.0]];
/// let to: Vec<_> = from.iter().map(|&p| m.apply(p)).collect();
/// let fit = fit_rigid(&from, &to).unwrap();
/// assert!((fit.angle_rad - 0.5).abs() < 1e-12);
/// ```
pub fn fit_rigid(from: &[[f64; 2]], to: &[[f64; 2]]) -> Option<Rigid> {
    let n = from.len().min(to.len());
    if n < 2 {
        return None;
    }
    let mean = |v: &[[f64; 2]]| {
        let mut m = [0.0, 0.0];
        for p in &v[..n] {
            m[0] += p[0];
            m[1] += p[1];
        }
        [m[0] / n as f64, m[1] / n as f64]
    };
    let (mf, mt) = (mean(from), mean(to));
    let (mut sxx, mut sxy, mut spread) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let a = [from[i][0] - mf[0], from[i][1] - mf[1]];
        let b = [to[i][0] - mt[0], to[i][1] - mt[1]];
        sxx += a[0] * b[0] + a[1] * b[1];
        sxy += a[0] * b[1] - a[1] * b[0];
        spread += a[0] * a[0] + a[1] * a[1];
    }
    if spread < 1e-9 {
        return None;
    }
    let angle_rad = sxy.atan2(sxx);
    let rot = Rigid {
        angle_rad,
        translation: [0.0, 0.0],
    };
    let rm = rot.apply(mf);
    Some(Rigid {
        angle_rad,
        translation: [mt[0] - rm[0], mt[1] - rm[1]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
        (a[0] - b[0]).hypot(a[1] - b[1]) <= tol
    }

    #[test]
    fn a_stage_move_keeps_its_centre_fixed() {
        let m = StageMove {
            rotation_deg: 37.0,
            center_px: Some([1226.0, 1028.0]),
            translation_px: [0.0, 0.0],
        }
        .to_rigid([0.0, 0.0]);
        assert!(close(m.apply([1226.0, 1028.0]), [1226.0, 1028.0], 1e-9));
        // Positive angles turn +x towards +y.
        let p = m.apply([1326.0, 1028.0]);
        assert!(p[1] > 1028.0 + 50.0, "{p:?}");
    }

    #[test]
    fn a_missing_centre_is_the_default_one() {
        let m: StageMove = serde_json::from_str(r#"{"rotation_deg": 90}"#).unwrap();
        let r = m.to_rigid([100.0, 100.0]);
        assert!(close(r.apply([100.0, 100.0]), [100.0, 100.0], 1e-9));
        assert!(close(r.apply([110.0, 100.0]), [100.0, 110.0], 1e-9));
    }

    #[test]
    fn stage_moves_reject_unknown_fields_and_bad_values() {
        assert!(serde_json::from_str::<StageMove>(r#"{"rotation": 3}"#).is_err());
        let m = StageMove {
            rotation_deg: 0.0,
            center_px: Some([f64::INFINITY, 0.0]),
            translation_px: [0.0, 0.0],
        };
        assert_eq!(m.validate().unwrap_err().key, "center_px");
        let m = StageMove {
            rotation_deg: 0.0,
            center_px: None,
            translation_px: [0.0, f64::NAN],
        };
        assert_eq!(m.validate().unwrap_err().key, "translation_px");
    }

    #[test]
    fn fitting_needs_two_distinct_points() {
        assert!(fit_rigid(&[[1.0, 1.0]], &[[2.0, 2.0]]).is_none());
        assert!(fit_rigid(&[[1.0, 1.0], [1.0, 1.0]], &[[2.0, 2.0], [3.0, 3.0]]).is_none());
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn composition_is_applying_in_turn(
            a in -7.0f64..7.0, b in -7.0f64..7.0,
            tx in -500.0f64..500.0, ty in -500.0f64..500.0,
            px in -2000.0f64..2000.0, py in -2000.0f64..2000.0,
        ) {
            let first = Rigid { angle_rad: a, translation: [tx, ty] };
            let then = Rigid { angle_rad: b, translation: [ty, -tx] };
            let p = [px, py];
            prop_assert!(close(then.after(&first).apply(p), then.apply(first.apply(p)), 1e-6));
        }

        #[test]
        fn the_fit_recovers_an_exact_motion(
            angle in -3.1f64..3.1,
            cx in 0.0f64..2500.0, cy in 0.0f64..2000.0,
            tx in -100.0f64..100.0, ty in -100.0f64..100.0,
            pts in proptest::collection::vec((0.0f64..2452.0, 0.0f64..2056.0), 2..40),
        ) {
            let from: Vec<[f64; 2]> = pts.iter().map(|&(x, y)| [x, y]).collect();
            prop_assume!(from.iter().any(|p| !close(*p, from[0], 1.0)));
            let m = Rigid::about(angle, [cx, cy], [tx, ty]);
            let to: Vec<[f64; 2]> = from.iter().map(|&p| m.apply(p)).collect();
            let fit = fit_rigid(&from, &to).unwrap();
            for (p, q) in from.iter().zip(&to) {
                prop_assert!(close(fit.apply(*p), *q, 1e-6));
            }
        }
    }
}
