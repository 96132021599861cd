//! `latest`: the result of the newest analysed frame.
//!
//! `{"cmd":"latest"}`; options `"graspable_only": true` (only graspable
//! objects) and `"min_seq": N` (wait, up to the server's timeout, for a frame
//! newer than N — one already seen). A client still waiting when the service
//! stops reads the shutdown line subscribers get, not a bare end of stream.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::protocol::event::ShutdownEvent;
use crate::protocol::result_line::ResultAnswer;

/// The request's options.
#[derive(Debug, Default, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Latest {
    /// Only the graspable objects.
    #[serde(default)]
    pub graspable_only: bool,
    /// Wait for a frame after this one.
    #[serde(default)]
    pub min_seq: Option<u64>,
}

/// What `latest` answers but errors: the result, or (when the service
/// stops while it waits for `min_seq`) the shutdown event.
#[derive(Serialize, JsonSchema)]
#[serde(untagged)]
pub enum LatestLine<'a> {
    /// The result.
    Result(ResultAnswer<'a>),
    /// The service stops.
    Shutdown(ShutdownEvent),
}
