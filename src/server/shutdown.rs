//! Listens for the server's shutdown signal (as in mini-redis).

use schemars::JsonSchema;
use serde::Serialize;
use tokio::sync::broadcast;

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

/// Told once that the server is shutting down; every connection holds one.
#[derive(Debug)]
pub struct Shutdown {
    /// Set once the signal has been received, so later calls return at once.
    is_shutdown: bool,
    /// The server drops the sender (or sends) to signal shutdown.
    notify: broadcast::Receiver<()>,
}

impl Shutdown {
    /// Wraps a receiver of the server's shutdown broadcast.
    pub fn new(notify: broadcast::Receiver<()>) -> Shutdown {
        Shutdown {
            is_shutdown: false,
            notify,
        }
    }

    /// Whether the signal has been received.
    pub fn is_shutdown(&self) -> bool {
        self.is_shutdown
    }

    /// Waits for the signal (returns at once if it already came).
    pub async fn recv(&mut self) {
        if self.is_shutdown {
            return;
        }
        // Sent or closed: either way it is time to go.
        let _ = self.notify.recv().await;
        self.is_shutdown = true;
    }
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
