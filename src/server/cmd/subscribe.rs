//! `subscribe`: one result per line as frames are analysed, until the client
//! closes or the server stops.
//!
//! First `{"ok":true,"subscribed":true,"queue":N}`, then result lines, each
//! with `"skipped"`: results this subscriber missed since its previous line
//! because it read too slowly (its queue holds N). A slow subscriber only ever
//! loses its own results; the pipeline and other clients do not wait for it.
//! The last line, when the server stops, is `{"ok":true,"event":"shutdown",..}`.

use std::sync::atomic::Ordering;
use std::time::Duration;

use serde::Deserialize;
use tokio::sync::broadcast::error::RecvError;

use super::context::Context;
use crate::server::connection::{Connection, Incoming};
use crate::server::shutdown::Shutdown;

/// The request's options.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Subscribe {
    /// Only the graspable objects.
    #[serde(default)]
    pub graspable_only: bool,
}

/// Decrements the subscriber count however the subscription ends.
struct Counted<'a>(&'a std::sync::atomic::AtomicUsize);

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

impl Subscribe {
    /// Streams results until the client closes or the server shuts down.
    pub async fn apply(
        self,
        ctx: &Context,
        conn: &mut Connection,
        shutdown: &mut Shutdown,
    ) -> std::io::Result<()> {
        let hub = &ctx.hub;
        let mut rx = hub.subscribe();
        let clients = ctx.responses.clients();
        clients.subscribers.fetch_add(1, Ordering::Relaxed);
        let _counted = Counted(&clients.subscribers);
        let queue = hub.subscriber_queue();
        conn.write_line(&format!(
            "{{\"ok\":true,\"subscribed\":true,\"queue\":{queue}}}"
        ))
        .await?;
        let mut skipped: u64 = 0;
        let mut skipped_total: u64 = 0;
        loop {
            tokio::select! {
                r = rx.recv() => match r {
                    Ok(p) => {
                        let extra = format!("\"skipped\":{skipped},\"skipped_total\":{skipped_total}");
                        skipped = 0;
                        // A stalled client blocks this write; meanwhile only its
                        // own queue fills and overflows.
                        let line = ctx.responses.render_parts(&p, self.graspable_only, &extra);
                        tokio::select! {
                            w = conn.write_rendered(&line) => w?,
                            _ = shutdown.recv() => return Ok(()),
                        }
                    }
                    Err(RecvError::Lagged(n)) => {
                        skipped += n;
                        skipped_total += n;
                        clients.skipped.fetch_add(n, Ordering::Relaxed);
                    }
                    Err(RecvError::Closed) => return Ok(()),
                },
                incoming = conn.read() => {
                    // The stream is one-way: further requests are ignored.
                    if incoming? == Incoming::Closed {
                        return Ok(());
                    }
                }
                _ = shutdown.recv() => {
                    let line = "{\"ok\":true,\"event\":\"shutdown\",\"message\":\"the service is stopping\"}";
                    let _ = tokio::time::timeout(Duration::from_millis(200), conn.write_line(line)).await;
                    return Ok(());
                }
            }
        }
    }
}
