//! Listens for the server's shutdown signal (as in mini-redis).

use tokio::sync::broadcast;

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
