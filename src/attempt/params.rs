//! `[attempts]` in the config: how an attempt's outcome is judged, how long
//! an attempt may stay open, and where finished attempts are logged.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::validate::{check, finite_within, ParamError};

/// How grasp attempts are judged and kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct AttemptParams {
    /// Frames analysed after `attempt_end` before the outcome is judged (on
    /// the median of them all, so that one frame's noise does not decide):
    /// the water and the fibres settle after the lift.
    pub settle_frames: u32,
    /// A fibre whose centre moved less than this (µm), after the scene's own
    /// motion is taken out, lies where it lay: beyond it, it was moved.
    pub tolerance_um: f64,
    /// A fibre that turned less than this (degrees) lies as it lay.
    pub tolerance_deg: f64,
    /// How far from its former place (µm, centre to centre) a fibre that
    /// lost its track is looked for before the target counts as lifted.
    pub search_um: f64,
    /// Tracks whose skeleton comes this close (µm) to the target's are its
    /// neighbours: held by the tracker during the attempt and checked for
    /// disturbance after it.
    pub neighbour_um: f64,
    /// An attempt open longer than this (s) ends as `timed_out`: the bench
    /// that began it is gone, and the tracker should not hold ids for ever.
    pub max_open_s: f64,
    /// Longest wait of `attempt_end` for its settle frames (s); then it
    /// answers `timeout`.
    pub end_timeout_s: f64,
    /// Finished attempts are appended here, one JSON line each; unset: no log.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<PathBuf>,
    /// The log is renamed to `<log>.1` (replacing an older one) before a
    /// line would take it past this size (bytes).
    pub log_max_bytes: u64,
}

impl Default for AttemptParams {
    fn default() -> Self {
        AttemptParams {
            settle_frames: 3,
            tolerance_um: 50.0,
            tolerance_deg: 5.0,
            search_um: 1500.0,
            neighbour_um: 1000.0,
            max_open_s: 300.0,
            end_timeout_s: 10.0,
            log: None,
            log_max_bytes: 16 * 1024 * 1024,
        }
    }
}

impl AttemptParams {
    /// Checks every value, naming the first bad key.
    ///
    /// ```
    /// use fibregrasp::attempt::AttemptParams;
    /// assert!(AttemptParams::default().validate().is_ok());
    /// let bad = AttemptParams { tolerance_deg: 95.0, ..Default::default() };
    /// assert_eq!(bad.validate().unwrap_err().key, "tolerance_deg");
    /// ```
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            (1..=1000).contains(&self.settle_frames),
            "settle_frames",
            || format!("must be within 1..=1000 frames, got {}", self.settle_frames),
        )?;
        check(
            finite_within(self.tolerance_um, 1.0..=10_000.0),
            "tolerance_um",
            || format!("must be within 1..=10000 µm, got {}", self.tolerance_um),
        )?;
        check(
            finite_within(self.tolerance_deg, 0.1..=90.0),
            "tolerance_deg",
            || {
                format!(
                    "must be within 0.1..=90 degrees, got {}",
                    self.tolerance_deg
                )
            },
        )?;
        check(
            finite_within(self.search_um, self.tolerance_um..=100_000.0),
            "search_um",
            || {
                format!(
                    "must be within tolerance_um ({})..=100000 µm, got {}",
                    self.tolerance_um, self.search_um
                )
            },
        )?;
        check(
            finite_within(self.neighbour_um, 0.0..=100_000.0),
            "neighbour_um",
            || format!("must be within 0..=100000 µm, got {}", self.neighbour_um),
        )?;
        check(
            finite_within(self.max_open_s, 1.0..=86_400.0),
            "max_open_s",
            || format!("must be within 1..=86400 s, got {}", self.max_open_s),
        )?;
        check(
            finite_within(self.end_timeout_s, 0.1..=3600.0),
            "end_timeout_s",
            || format!("must be within 0.1..=3600 s, got {}", self.end_timeout_s),
        )?;
        if let Some(p) = &self.log {
            check(!p.as_os_str().is_empty(), "log", || {
                "must be a file path (leave it out for no log)".into()
            })?;
        }
        check(self.log_max_bytes >= 4096, "log_max_bytes", || {
            format!("must be at least 4096 bytes, got {}", self.log_max_bytes)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bad_value_names_its_key() {
        let d = AttemptParams::default;
        let cases = [
            (
                AttemptParams {
                    settle_frames: 0,
                    ..d()
                },
                "settle_frames",
            ),
            (
                AttemptParams {
                    tolerance_um: f64::NAN,
                    ..d()
                },
                "tolerance_um",
            ),
            (
                AttemptParams {
                    tolerance_deg: 0.0,
                    ..d()
                },
                "tolerance_deg",
            ),
            (
                AttemptParams {
                    search_um: 10.0,
                    ..d()
                },
                "search_um",
            ),
            (
                AttemptParams {
                    neighbour_um: -1.0,
                    ..d()
                },
                "neighbour_um",
            ),
            (
                AttemptParams {
                    max_open_s: 0.0,
                    ..d()
                },
                "max_open_s",
            ),
            (
                AttemptParams {
                    end_timeout_s: f64::INFINITY,
                    ..d()
                },
                "end_timeout_s",
            ),
            (
                AttemptParams {
                    log: Some(PathBuf::new()),
                    ..d()
                },
                "log",
            ),
            (
                AttemptParams {
                    log_max_bytes: 100,
                    ..d()
                },
                "log_max_bytes",
            ),
        ];
        for (p, key) in cases {
            assert_eq!(p.validate().unwrap_err().key, key);
        }
    }

    #[test]
    fn the_log_is_off_by_default_and_unknown_keys_are_named() {
        assert_eq!(AttemptParams::default().log, None);
        let e = toml::from_str::<AttemptParams>("settle = 3").unwrap_err();
        assert!(e.message().contains("settle"), "{e}");
        let p: AttemptParams =
            toml::from_str("log = \"/var/lib/fibregrasp/attempts.jsonl\"").unwrap();
        assert_eq!(
            p.log,
            Some(PathBuf::from("/var/lib/fibregrasp/attempts.jsonl"))
        );
    }
}
