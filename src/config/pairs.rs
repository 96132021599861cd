//! `[pairs]`: how fibre pairs for bond tests are planned (`pairs`) and
//! checked (`pair_check`), and where pair attempts are logged. The planner
//! itself is [`crate::pairs`].

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::validate::{check, finite_within, ParamError};

/// The geometry asked of a crossing, and the tolerances of its check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct PairsParams {
    /// The angle (degrees, 1..=90) at which the lifted fibre A is laid
    /// across the base fibre B. 90 by default: a right-angle crossing is the
    /// bond test's usual geometry, its bonded area is simply the two widths'
    /// product, and it is the crossing least sensitive to a placement error
    /// along either fibre.
    pub angle_deg: f64,
    /// How far (degrees) the crossing's angle may be from `angle_deg`: the
    /// planner turns A by up to this much when the asked angle does not fit,
    /// and `pair_check` reports whether the measured angle is within it.
    /// 10° by default, about the spread of hand-made crossings.
    pub angle_tolerance_deg: f64,
    /// Free length (µm) of B on each side of the crossing, along B, and the
    /// least distance from the crossing to any other object: the bond
    /// tester's clamps hold B there. 400 µm by default, a little more than
    /// a gripper jaw's section (`analysis.e_min_um`, 300 µm).
    pub base_free_um: f64,
    /// Free length (µm) of A on each side of the crossing, along A, for the
    /// same clamps. 400 µm by default, as `base_free_um`.
    pub lift_free_um: f64,
    /// No other object's edge (µm) may come closer than this to A where it
    /// is put down, nor to B's free lengths away from the crossing: the
    /// drying bond must be the only one. 150 µm by default, several fibre
    /// widths, and more than the jitter of a put-down (under 50 µm).
    pub clearance_um: f64,
    /// The crossing lies on a straight stretch of each fibre this long (µm,
    /// centred on it), so that the angle is the fibres' and not a bend's.
    /// 300 µm by default: ten fibre widths.
    pub straight_um: f64,
    /// ... straight meaning its centreline strays at most this far (µm)
    /// from the line fitted to the stretch. 15 µm by default: about one
    /// pixel at the bench's 11 µm/px, the skeleton's own jitter.
    pub straight_dev_um: f64,
    /// `pair_check` says `moved` when B moved farther than this (µm) at any
    /// point from where it lay when the pair was planned: the crossing was
    /// made, but not on the B that was measured. 50 µm by default, as
    /// `attempts.tolerance_um`.
    pub moved_um: f64,
    /// How far (µm) across itself from where the plan put it (A) or where
    /// it lay (B) `pair_check` looks for each fibre; a fibre not found
    /// within it is `lost`. Along itself A is looked for as far as its
    /// length: a put-down that slid along A is found (and may miss B).
    /// 500 µm by default: ten times a put-down's jitter.
    pub search_um: f64,
    /// Pairs proposed at most, best first.
    pub max_pairs: usize,
    /// Pair attempts (each `pair_check`: the plan, the crossing measured
    /// and the verdict) are appended here, one JSON line each; unset: no
    /// log.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<PathBuf>,
    /// The log is renamed to `<log>.1` (replacing an older one) before a
    /// line would take it past this size (bytes).
    pub log_max_bytes: u64,
}

impl Default for PairsParams {
    fn default() -> Self {
        PairsParams {
            angle_deg: 90.0,
            angle_tolerance_deg: 10.0,
            base_free_um: 400.0,
            lift_free_um: 400.0,
            clearance_um: 150.0,
            straight_um: 300.0,
            straight_dev_um: 15.0,
            moved_um: 50.0,
            search_um: 500.0,
            max_pairs: 10,
            log: None,
            log_max_bytes: 16 * 1024 * 1024,
        }
    }
}

impl PairsParams {
    /// Checks every value, naming the first bad key.
    ///
    /// ```
    /// use fibregrasp::config::PairsParams;
    /// assert!(PairsParams::default().validate().is_ok());
    /// let bad = PairsParams { angle_deg: 120.0, ..Default::default() };
    /// assert_eq!(bad.validate().unwrap_err().key, "angle_deg");
    /// ```
    pub fn validate(&self) -> Result<(), ParamError> {
        let within = |key: &str, v: f64, lo: f64, hi: f64| {
            check(finite_within(v, lo..=hi), key, || {
                format!("must be within {lo}..={hi}, got {v}")
            })
        };
        within("angle_deg", self.angle_deg, 1.0, 90.0)?;
        within("angle_tolerance_deg", self.angle_tolerance_deg, 0.0, 45.0)?;
        for (key, v) in [
            ("base_free_um", self.base_free_um),
            ("lift_free_um", self.lift_free_um),
            ("clearance_um", self.clearance_um),
            ("straight_um", self.straight_um),
            ("moved_um", self.moved_um),
        ] {
            within(key, v, 0.0, 100_000.0)?;
        }
        within("straight_dev_um", self.straight_dev_um, 0.1, 1000.0)?;
        within("search_um", self.search_um, 1.0, 100_000.0)?;
        check(self.search_um > self.moved_um, "search_um", || {
            format!(
                "must be larger than `moved_um` ({}), got {}",
                self.moved_um, self.search_um
            )
        })?;
        check((1..=1000).contains(&self.max_pairs), "max_pairs", || {
            format!("must be within 1..=1000, got {}", self.max_pairs)
        })?;
        check(self.log_max_bytes >= 4096, "log_max_bytes", || {
            format!("must be at least 4096, got {}", self.log_max_bytes)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_values_name_their_key() {
        for (p, key) in [
            (
                PairsParams {
                    angle_deg: 0.0,
                    ..Default::default()
                },
                "angle_deg",
            ),
            (
                PairsParams {
                    base_free_um: f64::NAN,
                    ..Default::default()
                },
                "base_free_um",
            ),
            (
                PairsParams {
                    search_um: 40.0,
                    ..Default::default()
                },
                "search_um",
            ),
            (
                PairsParams {
                    max_pairs: 0,
                    ..Default::default()
                },
                "max_pairs",
            ),
        ] {
            assert_eq!(p.validate().unwrap_err().key, key);
        }
    }
}
