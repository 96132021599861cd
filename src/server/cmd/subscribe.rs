//! `subscribe`: answering it. The request and its answer are the protocol's
//! ([`crate::protocol::cmd::subscribe`]).

use std::collections::VecDeque;
use std::io::{self, IoSlice};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use tokio::net::tcp::OwnedWriteHalf;
use tokio::sync::broadcast::error::RecvError;

use super::context::Context;
use crate::hub::Published;
use crate::protocol::answer::Always;
use crate::protocol::cmd::subscribe::{Subscribe, Subscribed};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::protocol::result_line::{fields_of, Skipped};
use crate::server::connection::{self, Connection, Incoming};
use crate::server::response::RenderedLine;
use crate::server::shutdown::Shutdown;

/// How often a subscription whose socket still holds unacknowledged bytes
/// looks again whether it can hand over the newest result.
const DRAIN_POLL: Duration = Duration::from_millis(10);

/// Lines waiting to be answered to requests sent on the subscription, at
/// most; beyond, the server stops reading the client's requests until they
/// have gone out.
const ANSWERS_QUEUED: usize = 8;

/// How long the last line (shutdown, eviction, lag) may take to go out.
const LAST_LINE_TIMEOUT: Duration = Duration::from_millis(200);

/// Decrements the subscriber count however the subscription ends.
struct Counted<'a>(&'a std::sync::atomic::AtomicUsize);

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// A line handed to the socket, perhaps only in part.
enum Outgoing {
    /// A result line.
    Result(RenderedLine),
    /// Any other line, newline included.
    Text(String),
}

impl Outgoing {
    fn text(line: &str) -> Outgoing {
        Outgoing::Text(format!("{line}\n"))
    }

    fn parts(&self) -> [&str; 3] {
        match self {
            Outgoing::Result(r) => r.parts(),
            Outgoing::Text(t) => [t, "", ""],
        }
    }
}

/// What the subscription has yet to write: lines in order, the first
/// perhaps begun.
#[derive(Default)]
struct Outbox {
    /// The lines.
    lines: VecDeque<Outgoing>,
    /// Bytes of the first line already written.
    written: usize,
}

impl Outbox {
    fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// Whether a result line is waiting or begun.
    fn has_result(&self) -> bool {
        self.lines.iter().any(|l| matches!(l, Outgoing::Result(_)))
    }

    /// Writes what the socket takes now, without waiting.
    fn write_some(&mut self, w: &OwnedWriteHalf) -> io::Result<()> {
        while !self.lines.is_empty() {
            let mut skip = self.written;
            let mut bufs: Vec<IoSlice<'_>> = Vec::with_capacity(4);
            let mut left = 0;
            for line in self.lines.iter().take(4) {
                for part in line.parts() {
                    let b = part.as_bytes();
                    if skip >= b.len() {
                        skip -= b.len();
                        continue;
                    }
                    bufs.push(IoSlice::new(&b[skip..]));
                    left += b.len() - skip;
                    skip = 0;
                }
            }
            if left == 0 {
                self.lines.clear();
                self.written = 0;
                return Ok(());
            }
            let mut n = match w.try_write_vectored(&bufs) {
                Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(()),
                Err(e) => return Err(e),
            };
            // Drop the lines that went out whole.
            n += self.written;
            self.written = 0;
            while let Some(line) = self.lines.front() {
                let len: usize = line.parts().iter().map(|p| p.len()).sum();
                if n < len {
                    self.written = n;
                    break;
                }
                n -= len;
                self.lines.pop_front();
            }
        }
        Ok(())
    }

    /// Writes everything, and `last` after it, waiting at most `limit`.
    async fn finish(&mut self, w: &OwnedWriteHalf, last: Option<String>, limit: Duration) {
        if let Some(l) = last {
            self.lines.push_back(Outgoing::text(&l));
        }
        let _ = tokio::time::timeout(limit, async {
            while !self.is_empty() {
                self.write_some(w)?;
                if !self.is_empty() {
                    w.writable().await?;
                }
            }
            io::Result::Ok(())
        })
        .await;
    }
}

impl Subscribe {
    /// Streams results until the client closes, lags beyond the bound, is
    /// evicted, or the server shuts down.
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
        let subscribed = Subscribed {
            ok: Always,
            subscribed: Always,
            queue,
        };
        conn.write_line(&serde_json::to_string(&subscribed).unwrap_or_default())
            .await?;
        // A subscription may be evicted (when it is behind, or idle for
        // longest), unlike a request being answered.
        conn.set_busy(false);
        let lag_limit = ctx.settings.subscriber_lag;
        let max_clients = ctx.settings.max_clients;
        let (lines, w, place) = conn.split();
        let place = place.map(|t| &**t);
        let evicted = async {
            match place {
                Some(p) => p.evicted().await,
                None => std::future::pending().await,
            }
        };
        tokio::pin!(evicted);
        let mut out = Outbox::default();
        // The newest result not yet handed to the socket.
        let mut waiting: Option<Arc<Published>> = None;
        let mut skipped: u64 = 0;
        let mut skipped_total: u64 = 0;
        // Since when a result has been waiting for the socket.
        let mut behind_since: Option<tokio::time::Instant> = None;
        loop {
            out.write_some(w)?;
            // Hand over the newest result once all before it is acknowledged;
            // its age is the age now.
            if waiting.is_some()
                && !out.has_result()
                && connection::unacknowledged_bytes(w).unwrap_or(0) == 0
            {
                if let Some(p) = waiting.take() {
                    let extra = fields_of(&Skipped {
                        skipped,
                        skipped_total,
                    });
                    skipped = 0;
                    let line = ctx.responses.render_parts(&p, self.graspable_only, &extra);
                    out.lines.push_back(Outgoing::Result(line));
                    out.write_some(w)?;
                    behind_since = None;
                    if let Some(p) = place {
                        p.set_behind(false);
                    }
                }
            }
            let behind = waiting.is_some();
            if behind && behind_since.is_none() {
                behind_since = Some(tokio::time::Instant::now());
                if let Some(p) = place {
                    p.set_behind(true);
                }
            }
            if let Some(since) = behind_since.filter(|s| s.elapsed() >= lag_limit) {
                clients.lagging.fetch_add(1, Ordering::Relaxed);
                let e = CmdError::new(
                    ErrorCode::Lagging,
                    format!(
                        "this subscription could not take a result for {} ms (the limit is \
                         server.subscriber_lag_ms = {}): closed, so that it does not read \
                         old results later",
                        since.elapsed().as_millis(),
                        lag_limit.as_millis()
                    ),
                );
                out.finish(w, Some(e.to_line()), LAST_LINE_TIMEOUT).await;
                lines.close();
                return Ok(());
            }
            let lag_deadline = behind_since.map(|s| s + lag_limit);
            tokio::select! {
                biased;
                _ = shutdown.recv() => {
                    let line = crate::protocol::event::SHUTDOWN_LINE;
                    out.finish(w, Some(line.into()), LAST_LINE_TIMEOUT).await;
                    return Ok(());
                }
                why = &mut evicted => {
                    let e = CmdError::new(ErrorCode::Evicted, why.message(max_clients));
                    out.finish(w, Some(e.to_line()), LAST_LINE_TIMEOUT).await;
                    lines.close();
                    return Ok(());
                }
                r = rx.recv() => match r {
                    Ok(p) => {
                        if waiting.replace(p).is_some() {
                            skipped += 1;
                            skipped_total += 1;
                            clients.skipped.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                    Err(RecvError::Lagged(n)) => {
                        skipped += n;
                        skipped_total += n;
                        clients.skipped.fetch_add(n, Ordering::Relaxed);
                    }
                    Err(RecvError::Closed) => return Ok(()),
                },
                r = w.writable(), if !out.is_empty() => r?,
                _ = tokio::time::sleep(DRAIN_POLL), if waiting.is_some() && !out.has_result() => {}
                _ = tokio::time::sleep_until(lag_deadline.unwrap_or_else(tokio::time::Instant::now)), if lag_deadline.is_some() => {}
                incoming = lines.read(), if out.lines.len() < ANSWERS_QUEUED => {
                    let what = match incoming? {
                        Incoming::Closed => return Ok(()),
                        Incoming::Evicted(_) => continue,
                        Incoming::Line(l) if l.trim().is_empty() => continue,
                        _ => "a request",
                    };
                    if let Some(p) = place {
                        p.touch();
                    }
                    let e = CmdError::new(
                        ErrorCode::Subscribed,
                        format!(
                            "{what} on a subscription: this connection only streams results \
                             now; send requests on another connection"
                        ),
                    );
                    out.lines.push_back(Outgoing::text(&e.to_line()));
                }
            }
        }
    }
}
