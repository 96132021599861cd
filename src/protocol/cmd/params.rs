//! `params`: the analysis parameters the next frame will be analysed with.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::analysis::params::AnalysisParams;
use crate::protocol::answer::Always;

/// No options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Params {}

/// What `params` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ParamsAnswer<'a> {
    /// Always `true`.
    pub ok: Always<true>,
    /// The parameters the next frame will be analysed with (the keys of
    /// `[analysis]`).
    pub params: &'a AnalysisParams,
    /// Whether `set_params` may change them (`server.allow_set_params`).
    pub set_params_allowed: bool,
}
