//! `status`: the source's state, the frame counters, analysis times, uptime, version.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::protocol::answer::Always;
use crate::protocol::status::StatusDocument;

/// No options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StatusRequest {}

/// What `status` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct StatusAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The source, frames, timings, attempts and clients.
    #[serde(flatten)]
    pub status: StatusDocument,
}
