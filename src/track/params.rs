//! The tracker's parameters (`[tracking]` in the config), in micrometres like
//! the analysis parameters, converted to pixels in one place
//! ([`TrackingParams::to_pixels`]) with the calibration of each frame.

use serde::{Deserialize, Serialize};

use crate::validate::{check, non_negative, positive, ParamError};

/// How the tracker associates fibres between frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingParams {
    /// Frames a fibre may go unseen before its track is retired: a gripper or
    /// a passing bubble can hide a fibre for a moment, and the bench should
    /// find it under the same id when it reappears.
    pub max_lost_frames: u32,
    /// Largest mean distance between a track's predicted skeleton and an
    /// object's skeleton for the two to be the same fibre. Bounds how far a
    /// fibre may drift in one frame beyond the estimated scene motion.
    pub match_distance_um: f64,
    /// Extra distance allowed per frame a track has been lost, because a
    /// hidden fibre keeps drifting; the extra is at most `match_distance_um`
    /// (beyond that a fibre pipetted in nearby would too easily inherit the
    /// id of one that was grasped).
    pub lost_drift_um: f64,
    /// A fibre agrees with a candidate scene motion when its predicted centre
    /// lies within this distance of a fibre of similar size. Must cover the
    /// per-frame drift plus the error of a motion guessed from one fibre.
    pub motion_inlier_um: f64,
    /// The assumed motion (none, or the announced stage move) is kept when at
    /// least this fraction of the fibres agree with it; otherwise the motion
    /// is searched for. Lower values search less often but risk keeping a
    /// wrong assumption.
    pub motion_keep_fraction: f64,
    /// A searched motion is used only when at least this many fibres agree
    /// with it: with fewer, one fibre could be matched to any other, so the
    /// assumed motion is kept and unmatched fibres get new ids (safe: a new id
    /// makes the bench look again, a wrong old one sends it to another fibre).
    pub motion_min_inliers: u32,
}

impl Default for TrackingParams {
    fn default() -> Self {
        TrackingParams {
            max_lost_frames: 10,
            match_distance_um: 330.0,
            lost_drift_um: 22.0,
            motion_inlier_um: 330.0,
            motion_keep_fraction: 0.6,
            motion_min_inliers: 3,
        }
    }
}

/// [`TrackingParams`] in pixels, for one calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelTracking {
    /// See [`TrackingParams::max_lost_frames`].
    pub max_lost_frames: u32,
    /// See [`TrackingParams::match_distance_um`] (px).
    pub match_distance: f64,
    /// See [`TrackingParams::lost_drift_um`] (px).
    pub lost_drift: f64,
    /// See [`TrackingParams::motion_inlier_um`] (px).
    pub motion_inlier: f64,
    /// See [`TrackingParams::motion_keep_fraction`].
    pub motion_keep_fraction: f64,
    /// See [`TrackingParams::motion_min_inliers`].
    pub motion_min_inliers: usize,
}

impl TrackingParams {
    /// Checks every value, naming the first bad key.
    ///
    /// ```
    /// use fibregrasp::track::TrackingParams;
    /// assert!(TrackingParams::default().validate().is_ok());
    /// let bad = TrackingParams { motion_keep_fraction: 1.5, ..Default::default() };
    /// assert_eq!(bad.validate().unwrap_err().key, "motion_keep_fraction");
    /// ```
    pub fn validate(&self) -> Result<(), ParamError> {
        check(self.max_lost_frames <= 100_000, "max_lost_frames", || {
            format!("must be at most 100000, got {}", self.max_lost_frames)
        })?;
        positive("match_distance_um", self.match_distance_um)?;
        non_negative("lost_drift_um", self.lost_drift_um)?;
        positive("motion_inlier_um", self.motion_inlier_um)?;
        check(
            self.motion_keep_fraction > 0.0 && self.motion_keep_fraction <= 1.0,
            "motion_keep_fraction",
            || format!("must be within (0, 1], got {}", self.motion_keep_fraction),
        )?;
        check(self.motion_min_inliers >= 2, "motion_min_inliers", || {
            format!(
                "must be at least 2 (one fibre agrees with any motion that maps it onto another), got {}",
                self.motion_min_inliers
            )
        })
    }

    /// The same in pixels at `um_per_px`.
    ///
    /// ```
    /// use fibregrasp::track::TrackingParams;
    /// let px = TrackingParams::default().to_pixels(11.0);
    /// assert_eq!(px.match_distance, 30.0);
    /// ```
    pub fn to_pixels(&self, um_per_px: f64) -> PixelTracking {
        PixelTracking {
            max_lost_frames: self.max_lost_frames,
            match_distance: self.match_distance_um / um_per_px,
            lost_drift: self.lost_drift_um / um_per_px,
            motion_inlier: self.motion_inlier_um / um_per_px,
            motion_keep_fraction: self.motion_keep_fraction,
            motion_min_inliers: self.motion_min_inliers as usize,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bad_value_names_its_key() {
        let d = TrackingParams::default;
        let cases = [
            (
                TrackingParams {
                    max_lost_frames: 1_000_000,
                    ..d()
                },
                "max_lost_frames",
            ),
            (
                TrackingParams {
                    match_distance_um: 0.0,
                    ..d()
                },
                "match_distance_um",
            ),
            (
                TrackingParams {
                    lost_drift_um: f64::NAN,
                    ..d()
                },
                "lost_drift_um",
            ),
            (
                TrackingParams {
                    motion_inlier_um: -3.0,
                    ..d()
                },
                "motion_inlier_um",
            ),
            (
                TrackingParams {
                    motion_keep_fraction: 0.0,
                    ..d()
                },
                "motion_keep_fraction",
            ),
            (
                TrackingParams {
                    motion_min_inliers: 1,
                    ..d()
                },
                "motion_min_inliers",
            ),
        ];
        for (p, key) in cases {
            assert_eq!(p.validate().unwrap_err().key, key);
        }
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let e = toml::from_str::<TrackingParams>("max_lost = 3").unwrap_err();
        assert!(e.message().contains("max_lost"), "{e}");
        let p: TrackingParams = toml::from_str("max_lost_frames = 3").unwrap();
        assert_eq!(p.max_lost_frames, 3);
    }
}
