//! The server's goodbye: the line a client waiting for results (a
//! subscriber, or `latest` with `min_seq`) reads when the service stops.

use schemars::JsonSchema;
use serde::Serialize;

use super::answer::Always;

/// What a client waiting for results (a subscriber, or `latest` with
/// `min_seq`) reads when the service stops, instead of a bare end of stream.
pub const SHUTDOWN_LINE: &str =
    "{\"ok\":true,\"event\":\"shutdown\",\"message\":\"the service is stopping\"}";

/// [`SHUTDOWN_LINE`], typed: the schemas' description of it (a test holds
/// the two together).
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ShutdownEvent {
    /// Always `true`: the service ends the stream on purpose.
    pub ok: Always<true>,
    /// Always `shutdown`.
    pub event: EventName,
    /// For a person.
    pub message: String,
}

/// The events a line may announce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EventName {
    /// The service is stopping; no more lines follow.
    Shutdown,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shutdown_line_is_the_typed_event() {
        let typed = ShutdownEvent {
            ok: Always,
            event: EventName::Shutdown,
            message: "the service is stopping".into(),
        };
        assert_eq!(serde_json::to_string(&typed).unwrap(), SHUTDOWN_LINE);
    }
}
