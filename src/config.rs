//! The configuration: a file read and parsed into a [`RawConfig`], the
//! command line's flags set over it, then validated once into a
//! [`Config`], which the service builder and every subcommand take.
//!
//! ```text
//! file ──read──► text ──parse──► RawConfig ──flags──► RawConfig ──validate──► Config
//!                 (errors name file:line:column and the full key)
//! ```
//!
//! [`load`] and [`load_with`] are that one way for every subcommand;
//! [`RawConfig::validate`] is the last step alone, for a configuration made
//! in code (tests, benchmarks). A [`Config`] is made by nothing else, so a
//! holder of one never checks it again.
//!
//! One file configures everything (`config/fibregrasp.toml` documents every
//! key; [`reference::page`] lists them). Each section is its own struct in
//! its own file; the analysis', the tracker's, the attempts', the image
//! limits' and the camera's live beside the code they configure. Unknown
//! keys and out-of-range values are errors that name the key, e.g.
//! `analysis.e_max_um`.

use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::analysis::params::AnalysisParams;
use crate::attempt::AttemptParams;
use crate::imageio::ImageLimits;
use crate::track::TrackingParams;
use crate::validate::{key_of_toml_error, toml_message, toml_place, written_place};

mod calibration;
mod log;
mod metrics;
mod pairs;
mod pipeline;
pub mod reference;
mod replay;
mod server;
mod sim;
mod source;
mod web;

pub use calibration::CalibrationConfig;
pub use log::{LogConfig, LogFormat};
pub use metrics::MetricsConfig;
pub use pairs::PairsParams;
pub use pipeline::PipelineConfig;
pub use replay::ReplayConfig;
pub use server::ServerConfig;
pub use sim::{SimConfig, SimMode};
pub use source::{SourceConfig, SourceKind};
pub use web::WebConfig;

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
    #[error("{path}: {}{message}", keyed(key))]
    Parse {
        /// The file.
        path: String,
        /// The offending key, as far as it can be told; empty when the
        /// error is about none (a character in a comment).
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

/// `` `key`: `` before a message, or nothing when there is no key.
fn keyed(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("`{key}`: ")
    }
}

/// The whole configuration as written: every section, with the defaults
/// for what the file leaves out, not yet checked. Validated into a
/// [`Config`] by [`RawConfig::validate`] (or by [`load`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RawConfig {
    /// `[analysis]`: the paper's parameters.
    pub analysis: AnalysisParams,
    /// `[image]`: limits on and conversion of input images.
    pub image: ImageLimits,
    /// `[source]`: where the service's frames come from.
    pub source: SourceConfig,
    /// `[pipeline]`: the frame channel between acquisition and analysis.
    pub pipeline: PipelineConfig,
    /// `[server]`: the TCP/JSON endpoint and its limits.
    pub server: ServerConfig,
    /// `[calibration]`: pixel → stage coordinates for the bench.
    pub calibration: CalibrationConfig,
    /// `[log]`: how the service logs.
    pub log: LogConfig,
    /// `[web]`: the live view's web page.
    pub web: WebConfig,
    /// `[tracking]`: how fibres keep their ids across frames.
    pub tracking: TrackingParams,
    /// `[metrics]`: `/metrics` on a listener of its own.
    pub metrics: MetricsConfig,
    /// `[attempts]`: how grasp attempts are judged and logged.
    pub attempts: AttemptParams,
    /// `[pairs]`: how fibre pairs for bonds are planned, checked and logged.
    pub pairs: PairsParams,
}

/// A configuration that passed validation: every section in range. Made
/// only by [`load`], [`load_with`], [`Config::from_toml_str`] and
/// [`RawConfig::validate`]; its sections are read through `Deref` (as
/// `cfg.server.listen_addr()`) and cannot be changed, so nothing that
/// takes one needs to check it again.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// The sections, checked.
    raw: RawConfig,
    /// What errors about it name: the file, or where it came from when
    /// there was none (for the one check left until a source is needed,
    /// [`Config::source_kind`]).
    origin: String,
}

impl std::ops::Deref for Config {
    type Target = RawConfig;

    fn deref(&self) -> &RawConfig {
        &self.raw
    }
}

/// What errors name when a subcommand was given no configuration file:
/// whatever is wrong came from its flags.
const COMMAND_LINE: &str = "command line";

/// What errors name about a configuration made in code.
const IN_CODE: &str = "configuration";

/// The configuration file at `path` (or, without one, the defaults),
/// validated. Every subcommand loads its configuration with this or with
/// [`load_with`].
pub fn load(path: Option<&Path>) -> Result<Config, ConfigError> {
    load_with(path, |_| Ok(()))
}

/// The configuration file at `path` (or the defaults), with what `flags`
/// sets over it, validated once: a value a flag set is judged as the
/// command line's (the error names `command line` and the key), the
/// file's by its line and column.
///
/// ```
/// # fn main() -> Result<(), fibregrasp::config::ConfigError> {
/// let cfg = fibregrasp::config::load_with(None, |flags| {
///     flags.set("server.listen").server.listen = "127.0.0.1:0".into();
///     Ok(())
/// })?;
/// assert_eq!(cfg.server.listen_addr().port(), 0);
/// let e = fibregrasp::config::load_with(None, |flags| {
///     flags.set("server.listen").server.listen = "nowhere".into();
///     Ok(())
/// })
/// .unwrap_err();
/// assert!(e.to_string().starts_with("command line: `server.listen`: "), "{e}");
/// # Ok(())
/// # }
/// ```
pub fn load_with(
    path: Option<&Path>,
    flags: impl FnOnce(&mut Flags<'_>) -> Result<(), ConfigError>,
) -> Result<Config, ConfigError> {
    let (text, origin) = match path {
        Some(path) => {
            let origin = path.display().to_string();
            let bytes = std::fs::read(path).map_err(|source| ConfigError::Read {
                path: origin.clone(),
                source,
            })?;
            (utf8_text(bytes, &origin)?, origin)
        }
        None => (String::new(), format!("{COMMAND_LINE} (no --config)")),
    };
    let mut raw = RawConfig::parse(&text, &origin)?;
    let mut set = Flags {
        raw: &mut raw,
        keys: Vec::new(),
    };
    flags(&mut set)?;
    let keys = set.keys;
    raw.validate_as(&origin, |key| {
        if path.is_none()
            || keys
                .iter()
                .any(|k| key == *k || key.starts_with(&format!("{k}.")))
        {
            COMMAND_LINE.to_string()
        } else {
            at_key(&text, &origin, key)
        }
    })
}

/// The configuration as a subcommand's flags change it, before it is
/// validated: each change names the key it sets, so that an error about
/// it is the command line's.
pub struct Flags<'a> {
    /// The configuration being changed.
    raw: &'a mut RawConfig,
    /// The full keys set (`server.listen`; a table, `source.replay`, covers
    /// its keys).
    keys: Vec<&'static str>,
}

impl Flags<'_> {
    /// The configuration, to set `key` (its full name) in.
    pub fn set(&mut self, key: &'static str) -> &mut RawConfig {
        self.keys.push(key);
        self.raw
    }

    /// The configuration as it stands, to read.
    pub fn get(&self) -> &RawConfig {
        self.raw
    }
}

impl RawConfig {
    /// Parses configuration text; `origin` names it in errors, with the
    /// line and column.
    fn parse(text: &str, origin: &str) -> Result<RawConfig, ConfigError> {
        toml::from_str(text).map_err(|e| {
            let message = toml_message(text, &e);
            match toml_place(text, &e) {
                // `file:line:column`, as compilers say it, and the full key
                // (none for an error inside a comment).
                Some(place) => ConfigError::Parse {
                    path: format!("{origin}:{}:{}", place.line, place.column),
                    key: place.key.unwrap_or_default(),
                    message,
                },
                // No span (a key left out): where its table is written.
                None => {
                    let key = Some(key_of_toml_error(&e))
                        .filter(|k| k != "(config)")
                        .unwrap_or_default();
                    ConfigError::Parse {
                        path: at_key(text, origin, &key),
                        key,
                        message,
                    }
                }
            }
        })
    }

    /// Checks every section, naming the first bad key in full (errors say
    /// `configuration`): the one way from a configuration made in code to
    /// a [`Config`].
    ///
    /// ```
    /// use fibregrasp::config::{RawConfig, ServerConfig};
    /// let raw = RawConfig {
    ///     server: ServerConfig { max_clients: 0, ..ServerConfig::default() },
    ///     ..RawConfig::default()
    /// };
    /// let e = raw.validate().unwrap_err();
    /// assert_eq!(e.to_string(), "configuration: `server.max_clients`: must be within 1..=100000, got 0");
    /// assert!(RawConfig::default().validate().is_ok());
    /// ```
    pub fn validate(self) -> Result<Config, ConfigError> {
        self.validate_as(IN_CODE, |_| IN_CODE.to_string())
    }

    /// Checks every section; `place` says where a bad key was written.
    fn validate_as(
        self,
        origin: &str,
        place: impl Fn(&str) -> String,
    ) -> Result<Config, ConfigError> {
        let sections = [
            ("analysis", self.analysis.validate()),
            ("image", self.image.validate()),
            ("source", self.source.validate()),
            ("pipeline", self.pipeline.validate()),
            ("server", self.server.validate()),
            ("calibration", self.calibration.validate()),
            ("log", self.log.validate()),
            ("web", self.web.validate()),
            ("tracking", self.tracking.validate()),
            ("metrics", self.metrics.validate()),
            ("attempts", self.attempts.validate()),
            ("pairs", self.pairs.validate()),
        ];
        for (section, checked) in sections {
            checked.map_err(|e| {
                let e = e.under(section);
                ConfigError::Invalid {
                    path: place(&e.key),
                    key: e.key,
                    message: e.message,
                }
            })?;
        }
        Ok(Config {
            raw: self,
            origin: origin.to_string(),
        })
    }
}

impl Config {
    /// Parses and validates configuration text; `origin` names it in
    /// errors, with the line and column.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        RawConfig::parse(text, origin)?.validate_as(origin, |key| at_key(text, origin, key))
    }

    /// The source `[source] kind` chose, or the error naming the key and
    /// the choices (and the file, or `command line (no --config)`): the
    /// one check that waits until a source is wanted, since only `serve`
    /// and the service builder need one.
    pub fn source_kind(&self) -> Result<SourceKind, ConfigError> {
        self.source.chosen().map_err(|e| ConfigError::Invalid {
            path: self.origin.clone(),
            key: format!("source.{}", e.key),
            message: e.message,
        })
    }

    /// The sections, to take apart.
    pub fn into_raw(self) -> RawConfig {
        self.raw
    }
}

/// A file's bytes as text, or the error naming the line and column of the
/// first byte that is not UTF-8.
fn utf8_text(bytes: Vec<u8>, origin: &str) -> Result<String, ConfigError> {
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let before = String::from_utf8_lossy(&bytes[..at]);
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
        ConfigError::Parse {
            path: format!("{origin}:{line}:{column}"),
            key: String::new(),
            message: format!(
                "the file is not UTF-8 text (byte 0x{:02X}); TOML files are UTF-8",
                bytes[at]
            ),
        }
    })
}

/// `origin:line:column` of where `key` is written in `text`, or of the
/// nearest table around it; `origin` alone when no part of it is written
/// (a key of a table the file leaves out), or line 1 of a file that has
/// text.
fn at_key(text: &str, origin: &str, key: &str) -> String {
    match written_place(text, key) {
        Some((line, column)) => format!("{origin}:{line}:{column}"),
        None if text.trim().is_empty() => origin.to_string(),
        None => format!("{origin}:1:1"),
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod example_file;

#[cfg(test)]
mod malformed;
