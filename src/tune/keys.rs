//! The parameters `tune` may change: any number of `[analysis]` but the
//! scale (`um_per_px`), each with the steps of its search, read from the
//! parameters as their TOML/JSON key names them.
//!
//! A key's first step is a quarter of its default value and its finest
//! step a fiftieth (the threshold: 16 grey levels, then down to 1), so that
//! a search from a value that is off by half covers the distance in a few
//! moves and stops at a resolution the figures cannot tell apart.

use crate::analysis::params::{AnalysisParams, Threshold};

/// The keys searched when none are given: those that depend on the images
/// (light, focus, the fibres' width and contrast) rather than on the
/// grippers, whose limits (`d_min_um`, `e_min_um`, ...) are the bench's.
pub const DEFAULT_KEYS: &[&str] = &[
    "threshold",
    "lambda_um",
    "fibre_width_max_um",
    "double_width_ratio",
    "double_width_min_um",
    "tip_bridge_um",
];

/// Keys that are not searched: the scale is the optics' calibration.
const NOT_TUNABLE: &[&str] = &["um_per_px"];

/// One parameter under search.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// Its name in `[analysis]`.
    pub name: String,
    /// The first step of the search.
    pub first_step: f64,
    /// The search stops refining below this step.
    pub finest_step: f64,
    /// Values are whole numbers (the grey-level threshold).
    pub integer: bool,
}

/// Why a list of keys cannot be searched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyError {
    /// No such numeric parameter.
    #[error("--keys: {name:?} is not a numeric [analysis] parameter that can be tuned; these are: {known}")]
    Unknown {
        /// The key given.
        name: String,
        /// The keys that can be given.
        known: String,
    },
    /// The threshold is chosen per image.
    #[error("--keys: threshold is \"auto\" in the configuration; give a fixed starting threshold (e.g. threshold = 60) to tune it")]
    AutoThreshold,
    /// No key at all.
    #[error("--keys: no key given")]
    Empty,
}

/// Every key that can be tuned, in the parameters' order.
pub fn tunable() -> Vec<String> {
    let v = serde_json::to_value(AnalysisParams::default()).expect("parameters serialise");
    v.as_object()
        .expect("parameters are a table")
        .iter()
        .filter(|(k, v)| v.is_number() && !NOT_TUNABLE.contains(&k.as_str()))
        .map(|(k, _)| k.clone())
        .collect()
}

/// The keys named, checked against the starting parameters.
pub fn parse(names: &[String], start: &AnalysisParams) -> Result<Vec<Key>, KeyError> {
    if names.is_empty() {
        return Err(KeyError::Empty);
    }
    let known = tunable();
    let defaults = serde_json::to_value(AnalysisParams::default()).expect("parameters serialise");
    let mut keys: Vec<Key> = Vec::new();
    for name in names {
        let name = name.trim();
        if !known.iter().any(|k| k == name) {
            return Err(KeyError::Unknown {
                name: name.to_string(),
                known: known.join(", "),
            });
        }
        if keys.iter().any(|k| k.name == name) {
            continue;
        }
        let key = if name == "threshold" {
            if start.threshold == Threshold::Auto {
                return Err(KeyError::AutoThreshold);
            }
            Key {
                name: name.to_string(),
                first_step: 16.0,
                finest_step: 1.0,
                integer: true,
            }
        } else {
            let d = defaults[name].as_f64().unwrap_or(1.0).abs().max(1e-3);
            Key {
                name: name.to_string(),
                first_step: d / 4.0,
                finest_step: d / 50.0,
                integer: false,
            }
        };
        keys.push(key);
    }
    Ok(keys)
}

impl Key {
    /// The key's value in `p`.
    pub fn get(&self, p: &AnalysisParams) -> f64 {
        let v = serde_json::to_value(p).expect("parameters serialise");
        v[self.name.as_str()].as_f64().unwrap_or(f64::NAN)
    }

    /// `p` with the key set to `value` (rounded to the key's resolution),
    /// or `None` when the parameters would not be valid.
    ///
    /// ```
    /// use fibregrasp::analysis::params::AnalysisParams;
    /// use fibregrasp::tune::keys;
    /// let p = AnalysisParams::default();
    /// let k = &keys::parse(&["threshold".into()], &p).unwrap()[0];
    /// assert_eq!(k.get(&k.set(&p, 84.6).unwrap()), 85.0);
    /// assert!(k.set(&p, 300.0).is_none(), "a grey level is at most 255");
    /// ```
    pub fn set(&self, p: &AnalysisParams, value: f64) -> Option<AnalysisParams> {
        let value = self.round(value);
        let mut v = serde_json::to_value(p).expect("parameters serialise");
        v[self.name.as_str()] = if self.integer {
            serde_json::Value::from(value as i64)
        } else {
            serde_json::Value::from(value)
        };
        let p: AnalysisParams = serde_json::from_value(v).ok()?;
        p.validate().ok()?;
        Some(p)
    }

    /// `value` on the key's grid: whole numbers, or the decimals that show
    /// half the finest step.
    fn round(&self, value: f64) -> f64 {
        if self.integer {
            return value.round();
        }
        let decimals = (-(self.finest_step / 2.0).log10()).ceil().max(0.0) as i32;
        let scale = 10f64.powi(decimals);
        (value * scale).round() / scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_numeric_parameter_but_the_scale_can_be_tuned() {
        let t = tunable();
        assert!(t.contains(&"threshold".to_string()));
        assert!(t.contains(&"fibre_width_max_um".to_string()));
        assert!(!t.contains(&"um_per_px".to_string()));
        assert!(!t.contains(&"ring".to_string()), "not a number");
        for k in DEFAULT_KEYS {
            assert!(t.contains(&k.to_string()), "{k}");
        }
    }

    #[test]
    fn unknown_and_untunable_keys_are_named() {
        let p = AnalysisParams::default();
        for bad in ["thresold", "um_per_px", "polarity"] {
            let e = parse(&[bad.to_string()], &p).unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains("lambda_um"), "{e}");
        }
        let auto = AnalysisParams {
            threshold: Threshold::Auto,
            ..p.clone()
        };
        assert_eq!(
            parse(&["threshold".into()], &auto),
            Err(KeyError::AutoThreshold)
        );
        assert_eq!(parse(&[], &p), Err(KeyError::Empty));
    }

    #[test]
    fn a_value_that_breaks_a_rule_between_keys_is_no_candidate() {
        let p = AnalysisParams::default();
        let k = &parse(&["e_min_um".into()], &p).unwrap()[0];
        assert!(k.set(&p, p.e_max_um + 10.0).is_none(), "e_min above e_max");
        assert_eq!(k.get(&k.set(&p, 480.04).unwrap()), 480.0);
        let w = &parse(&["double_width_ratio".into()], &p).unwrap()[0];
        assert_eq!(w.get(&w.set(&p, 1.6321).unwrap()), 1.63);
    }
}
