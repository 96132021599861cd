//! `set_params`: changes analysis parameters live, from the next frame on.
//!
//! `{"cmd":"set_params","params":{"threshold":70}}`: the given keys replace
//! the current values, the whole set is validated, and a bad value is refused
//! naming its key. Refused unless the configuration allows it
//! (`server.allow_set_params`), since a bad threshold changes what the bench
//! is told it can grasp.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::analysis::params::AnalysisParams;
use crate::protocol::answer::{Always, AppliesFrom};

/// What `set_params` answers when the change is taken.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SetParamsAnswer<'a> {
    /// Always `true`.
    pub ok: Always<true>,
    /// The whole set now in use.
    pub params: &'a AnalysisParams,
    /// Always `next frame`.
    pub applies_from: AppliesFrom,
}

/// The change.
#[derive(Debug, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SetParams {
    /// Keys of `[analysis]` and their new values; the others keep theirs.
    /// (Every key has a default, so the schema requires none.)
    #[schemars(with = "AnalysisParams")]
    pub params: Map<String, Value>,
}
