//! The configuration file: raw TOML parsed, then validated into settings.
//!
//! One file configures everything (`config/fibregrasp.toml` documents every
//! key). Each section is its own struct; unknown keys and out-of-range values
//! are errors that name the key, e.g. `analysis.e_max_um`.

use std::path::Path;

use serde::Deserialize;

use crate::imageio::ImageLimits;
use crate::params::{key_of_toml_error, AnalysisParams};
use crate::track::TrackingParams;

/// A configuration that cannot be used, naming the key (or the file).
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Malformed TOML, an unknown key or a value of the wrong type.
    #[error("{path}: `{key}`: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The offending key, as far as it can be told.
        key: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of range.
    #[error("{path}: `{key}`: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// The full key, e.g. `analysis.e_max_um`.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// The whole configuration file.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[analysis]`: the paper's parameters.
    pub analysis: AnalysisParams,
    /// `[image]`: limits on and conversion of input images.
    pub image: ImageLimits,
    /// `[tracking]`: how fibres keep their ids across frames.
    pub tracking: TrackingParams,
}

impl Config {
    /// Parses and validates configuration text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: origin.to_string(),
            key: key_of_toml_error(&e),
            message: e.message().to_string(),
        })?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Reads, parses and validates a configuration file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: origin.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// Checks every section, naming the first bad key in full.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let invalid = |section: &str, key: String, message: String| ConfigError::Invalid {
            path: origin.to_string(),
            key: format!("{section}.{key}"),
            message,
        };
        self.analysis
            .validate()
            .map_err(|e| invalid("analysis", e.key, e.message))?;
        self.image
            .validate()
            .map_err(|e| invalid("image", e.key, e.message))?;
        self.tracking
            .validate()
            .map_err(|e| invalid("tracking", e.key, e.message))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(Config::from_toml_str("", "t").unwrap(), Config::default());
    }

    #[test]
    fn bad_values_name_the_full_key() {
        let e = Config::from_toml_str("[analysis]\nd_min_um = -1\n", "t").unwrap_err();
        assert!(e.to_string().contains("analysis.d_min_um"), "{e}");
        let e = Config::from_toml_str("[analysis]\nbogus = 1\n", "t").unwrap_err();
        assert!(e.to_string().contains("bogus"), "{e}");
        let e = Config::from_toml_str("[tracking]\nmotion_min_inliers = 1\n", "t").unwrap_err();
        assert!(e.to_string().contains("tracking.motion_min_inliers"), "{e}");
        let e = Config::from_toml_str("[nosuch]\n", "t").unwrap_err();
        assert!(e.to_string().contains("nosuch"), "{e}");
    }
}

#[cfg(test)]
mod example_file {
    #[test]
    fn the_documented_example_is_valid_and_is_the_defaults() {
        let text = include_str!("../config/fibregrasp.toml");
        let cfg = super::Config::from_toml_str(text, "config/fibregrasp.toml").unwrap();
        assert_eq!(cfg.analysis, crate::params::AnalysisParams::default());
        assert_eq!(cfg.tracking, crate::track::TrackingParams::default());
    }
}
