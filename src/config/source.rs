//! `[source]`: which camera feeds the service, and each camera's table.

use serde::{Deserialize, Serialize};

use super::replay::ReplayConfig;
use super::sim::SimConfig;
use crate::source::gige_config::GigeConfig;
use crate::validate::{check, ParamError};

/// Which camera feeds the service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SourceKind {
    /// Synthetic scenes made on the fly: the built-in demo, no camera, no files.
    Sim,
    /// Image files played back at a frame rate: the fake camera of the tests.
    Replay,
    /// The GigE Vision camera (Aravis), configured in `[source.gige]`.
    Gige,
}

/// `[source]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SourceConfig {
    /// Which source runs; the others' sections are ignored. No default: a
    /// service serves nothing until a source is chosen on purpose, so that
    /// a freshly installed one never serves simulated fibres to a bench
    /// that expects its camera (see [`SourceConfig::chosen`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<SourceKind>,
    /// `[source.replay]`.
    pub replay: ReplayConfig,
    /// `[source.sim]`.
    pub sim: SimConfig,
    /// `[source.gige]`: the GigE Vision camera (its keys are documented in
    /// `source::gige_config`).
    pub gige: GigeConfig,
}

impl SourceConfig {
    /// What `source.kind` says when it is not set: the key, and the three
    /// choices.
    pub const NOT_CHOSEN: &'static str = "not set: the service serves nothing until a source \
         is chosen on purpose; set `kind` under [source] to \"gige\" (the camera at \
         [source.gige] address), \"replay\" (image files in [source.replay]) or \"sim\" \
         (simulated fibres, to try the service; never for the bench), or give \
         `serve` --sim or --replay PATH";

    /// The source chosen, or the error naming `source.kind` and the choices.
    ///
    /// ```
    /// use fibregrasp::config::{SourceConfig, SourceKind};
    /// let mut s = SourceConfig::default();
    /// let e = s.chosen().unwrap_err();
    /// assert_eq!(e.key, "kind");
    /// assert!(e.message.contains("\"gige\"") && e.message.contains("\"sim\""), "{e}");
    /// s.kind = Some(SourceKind::Gige);
    /// assert_eq!(s.chosen().unwrap(), SourceKind::Gige);
    /// ```
    pub fn chosen(&self) -> Result<SourceKind, ParamError> {
        self.kind
            .ok_or_else(|| ParamError::new("kind", Self::NOT_CHOSEN))
    }

    /// Checks the section of the selected source (and the others' ranges).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.replay.validate().map_err(|e| e.under("replay"))?;
        if self.kind == Some(SourceKind::Replay) {
            check(
                self.replay.dir.is_some() || !self.replay.files.is_empty(),
                "replay.dir",
                || "a replay source needs `dir` or `files`".into(),
            )?;
        }
        self.sim.validate().map_err(|e| e.under("sim"))?;
        // The camera's table needs an address only when it is used; a table
        // written but not selected is still checked.
        if self.kind == Some(SourceKind::Gige) || self.gige != GigeConfig::default() {
            self.gige.validate().map_err(|e| e.under("gige"))?;
        }
        Ok(())
    }
}
