//! A listener's connections: accepting them, their limits, and closing them.
//!
//! - At most `[web] max_connections` at once; when all places are taken,
//!   the connection idle for longest (answering nothing) is closed to make
//!   room for the newcomer (`idle.rs`), as the TCP port does. Only when
//!   every place is answering a request is one more answered `503` with a
//!   line naming the limit and closed (at once when even that cannot be
//!   afforded: more than [`REFUSING_AT_ONCE`] refusals under way).
//! - A request's head must arrive within `[web] header_timeout_ms` of the
//!   connection's opening or of the previous answer (hyper's header timer),
//!   so idle keep-alive connections are closed after it too.
//! - A connection on which no byte moves either way for `[web]
//!   idle_timeout_s` is closed (an answer the client stopped reading).
//! - An accept error (e.g. the process is out of descriptors) never ends
//!   the page: it is logged and the loop tries again after a pause that
//!   doubles up to [`MOST_BACKOFF`].
//! - At shutdown: no new connection; each open one finishes its request and
//!   closes (event streams end by themselves), and [`serve`] returns when
//!   all are closed.

use std::future::Future;
use std::io;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use axum::Router;
use hyper::body::Incoming;
use hyper::service::Service as _;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::io::{AsyncRead, AsyncReadExt as _, AsyncWrite, AsyncWriteExt as _, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Semaphore};
use tokio_util::sync::CancellationToken;

use super::idle::{Activity, Open};

/// Refusals (503 and close) in progress at once; past that a connection over
/// the limit is closed without an answer, so that a flood costs no more
/// descriptors than `max_connections` and this.
pub const REFUSING_AT_ONCE: usize = 64;

/// How long a refused connection is kept to let its client read the 503.
const REFUSAL_LINGER: Duration = Duration::from_secs(1);

/// How long a newcomer waits for the place of the connection evicted for it
/// (its task ends at once when told; this only bounds a stuck one).
const EVICTION_WAIT: Duration = Duration::from_millis(250);

/// The longest pause between accept attempts after errors.
pub const MOST_BACKOFF: Duration = Duration::from_secs(1);

/// The first pause after an accept error.
const LEAST_BACKOFF: Duration = Duration::from_millis(10);

/// The send buffer of every page connection (the kernel doubles it): small
/// enough that a client that stops reading an event stream stalls it within
/// seconds rather than after megabytes, plenty for pictures on a LAN.
const SEND_BUFFER_BYTES: usize = 64 * 1024;

/// The limits of a listener's connections (`[web]`'s for every page).
#[derive(Debug, Clone, Copy)]
pub struct ConnectionLimits {
    /// Connections at once.
    pub max_connections: usize,
    /// Time for a request's head.
    pub header_timeout: Duration,
    /// Time without a byte either way before a connection is closed.
    pub idle_timeout: Duration,
}

/// What a request knows of the connection it came on (a request extension).
#[derive(Debug, Clone)]
pub struct PageConnection {
    /// The address the client reached (the `Host` check compares with it).
    pub local: SocketAddr,
    /// Cancelled to close the connection from outside its task, e.g. to
    /// take a stalled event stream's place (its task is not polled while
    /// its socket is full, so it could not notice a signal itself).
    pub close: CancellationToken,
}

/// Serves `app` on `listener` within `limits`; when `shutdown` completes,
/// `stop_tx` tells the connections (and the page's streams, which watch
/// `stop_rx` too) to end. The live page, the metrics listener and the
/// annotation page end so, all three.
pub async fn serve_until(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    stop_tx: watch::Sender<bool>,
    stop_rx: watch::Receiver<bool>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> io::Result<()> {
    tokio::spawn(async move {
        shutdown.await;
        let _ = stop_tx.send(true);
        // Keep the sender until every stream has seen the change.
        stop_tx.closed().await;
    });
    serve(listener, app, limits, stop_rx).await
}

/// Serves `app` on `listener` within `limits` until `stopping` turns true,
/// then waits for the open connections to close.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: ConnectionLimits,
    mut stopping: watch::Receiver<bool>,
) -> io::Result<()> {
    let max = limits.max_connections.max(1);
    let places = Arc::new(Semaphore::new(max));
    let refusing = Arc::new(Semaphore::new(REFUSING_AT_ONCE));
    let refusal = refusal_text(max);
    let open = Arc::new(Open::default());
    let mut backoff = Duration::ZERO;
    loop {
        let accepted = tokio::select! {
            _ = stopping.wait_for(|s| *s) => break,
            a = listener.accept() => a,
        };
        let (stream, peer) = match accepted {
            Ok(a) => {
                backoff = Duration::ZERO;
                a
            }
            // The client gave up before it was accepted: nothing to wait for.
            Err(e) if is_connection_error(&e) => continue,
            Err(e) => {
                backoff = (backoff * 2).clamp(LEAST_BACKOFF, MOST_BACKOFF);
                tracing::warn!(
                    error = %e,
                    retry_in_ms = backoff.as_millis() as u64,
                    "the page could not accept a connection; it keeps trying"
                );
                tokio::select! {
                    _ = stopping.wait_for(|s| *s) => break,
                    _ = tokio::time::sleep(backoff) => continue,
                }
            }
        };
        let place = match places.clone().try_acquire_owned() {
            Ok(p) => p,
            Err(_) => match make_room(&open, &places).await {
                Some(p) => p,
                None => {
                    refuse(stream, &refusal, &refusing);
                    continue;
                }
            },
        };
        let _ = socket2::SockRef::from(&stream).set_send_buffer_size(SEND_BUFFER_BYTES);
        let local = match stream.local_addr() {
            Ok(a) => a,
            Err(_) => continue,
        };
        let app = app.clone();
        let stopping = stopping.clone();
        let open = open.clone();
        tokio::spawn(async move {
            connection(stream, local, peer, app, limits, stopping, &open).await;
            drop(place);
        });
    }
    // Every place back means every connection closed.
    let _ = places.acquire_many(max as u32).await;
    Ok(())
}

/// A place for a newcomer when all are taken: the connection idle for
/// longest is closed and its place handed over; `None` when every
/// connection is answering a request.
async fn make_room(
    open: &Open,
    places: &Arc<Semaphore>,
) -> Option<tokio::sync::OwnedSemaphorePermit> {
    let idle = open.evict_longest_idle()?;
    tracing::debug!(
        idle_ms = idle.as_millis() as u64,
        "the page's places are full: the connection idle for longest was closed to make room"
    );
    tokio::time::timeout(EVICTION_WAIT, places.clone().acquire_owned())
        .await
        .ok()?
        .ok()
}

/// Errors of one connection that `accept` may report; the listener is fine.
fn is_connection_error(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::ConnectionAborted
            | io::ErrorKind::ConnectionReset
            | io::ErrorKind::ConnectionRefused
    )
}

/// The whole answer to a connection over the limit.
fn refusal_text(max: usize) -> Vec<u8> {
    let body = crate::protocol::error::CmdError::new(
        crate::protocol::error::ErrorCode::TooManyClients,
        format!("the page already serves its maximum of {max} connections ([web] max_connections)"),
    )
    .to_line();
    format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\n\
         content-length: {}\r\nretry-after: 1\r\nconnection: close\r\n\r\n{body}",
        body.len()
    )
    .into_bytes()
}

/// Answers a connection over the limit with `text` and closes it; when
/// too many refusals are under way already, closes it at once.
fn refuse(stream: TcpStream, text: &[u8], refusing: &Arc<Semaphore>) {
    // A fresh socket's send buffer takes the few hundred bytes at once.
    let _ = stream.try_write(text);
    let Ok(slot) = refusing.clone().try_acquire_owned() else {
        return;
    };
    tokio::spawn(async move {
        let mut stream = stream;
        // Closing with the request unread would reset the connection and
        // the client might not see the answer: read it (and drop it) first.
        let _ = stream.shutdown().await;
        let mut sink = [0u8; 1024];
        let _ = tokio::time::timeout(REFUSAL_LINGER, async {
            while let Ok(n) = stream.read(&mut sink).await {
                if n == 0 {
                    break;
                }
            }
        })
        .await;
        drop(slot);
    });
}

/// Serves one connection until it ends, stays idle too long, is closed from
/// outside, or (after its current request) the page stops.
async fn connection(
    stream: TcpStream,
    local: SocketAddr,
    peer: SocketAddr,
    app: Router,
    limits: ConnectionLimits,
    mut stopping: watch::Receiver<bool>,
    open: &Arc<Open>,
) {
    let activity = Arc::new(Activity::new());
    let io = TokioIo::new(Watched {
        stream,
        activity: activity.clone(),
    });
    let info = PageConnection {
        local,
        close: CancellationToken::new(),
    };
    let close = info.close.clone();
    let _registered = open.add(activity.clone(), close.clone());
    let routes = TowerToHyperService::new(app);
    let answered = activity.clone();
    let service = hyper::service::service_fn(move |mut request: hyper::Request<Incoming>| {
        request.extensions_mut().insert(info.clone());
        // What axum's `ConnectInfo` extractor reads: pictures queue per peer.
        request
            .extensions_mut()
            .insert(axum::extract::ConnectInfo(peer));
        // Not evicted while the answer is being made.
        let answering = answered.answering();
        let answer = routes.call(request);
        async move {
            let r = answer.await;
            drop(answering);
            r
        }
    });
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .keep_alive(true);
    let conn = http.serve_connection(io, service);
    tokio::pin!(conn);
    let mut finishing = false;
    loop {
        tokio::select! {
            r = conn.as_mut() => {
                if let Err(e) = r {
                    tracing::debug!(error = %e, "a page connection ended");
                }
                return;
            }
            _ = stopping.wait_for(|s| *s), if !finishing => {
                conn.as_mut().graceful_shutdown();
                finishing = true;
            }
            _ = close.cancelled() => return,
            _ = activity.idle_for(limits.idle_timeout) => {
                tracing::debug!(
                    idle_timeout_s = limits.idle_timeout.as_secs(),
                    "a page connection on which nothing moved was closed"
                );
                return;
            }
        }
    }
}

/// A connection that notes when bytes move on it.
struct Watched {
    stream: TcpStream,
    activity: Arc<Activity>,
}

impl AsyncRead for Watched {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let r = Pin::new(&mut self.stream).poll_read(cx, buf);
        if matches!(r, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            self.activity.moved();
        }
        r
    }
}

impl AsyncWrite for Watched {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        data: &[u8],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.stream).poll_write(cx, data);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.activity.moved();
        }
        r
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.stream).poll_write_vectored(cx, bufs);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.activity.moved();
        }
        r
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refusal_names_the_limit_and_is_whole() {
        let text = String::from_utf8(refusal_text(128)).unwrap();
        assert!(text.starts_with("HTTP/1.1 503 "), "{text}");
        let (head, body) = text.split_once("\r\n\r\n").unwrap();
        assert!(head.contains(&format!("content-length: {}", body.len())));
        assert!(body.contains("maximum of 128 connections") && body.contains("max_connections"));
        assert!(body.contains("too_many_clients"));
    }
}
