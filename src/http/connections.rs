//! A listener's connections: accepting them, their limits, and closing them.
//!
//! - At most `[web] max_connections` at once; one more is answered `503`
//!   with a line naming the limit and closed (at once when even that
//!   cannot be afforded: more than [`REFUSING_AT_ONCE`] refusals under way).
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
use std::sync::atomic::{AtomicU64, Ordering};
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
use tokio::time::Instant;
use tokio_util::sync::CancellationToken;

/// Refusals (503 and close) in progress at once; past that a connection over
/// the limit is closed without an answer, so that a flood costs no more
/// descriptors than `max_connections` and this.
pub const REFUSING_AT_ONCE: usize = 64;

/// How long a refused connection is kept to let its client read the 503.
const REFUSAL_LINGER: Duration = Duration::from_secs(1);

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
        let Ok(place) = places.clone().try_acquire_owned() else {
            refuse(stream, &refusal, &refusing);
            continue;
        };
        let _ = socket2::SockRef::from(&stream).set_send_buffer_size(SEND_BUFFER_BYTES);
        let local = match stream.local_addr() {
            Ok(a) => a,
            Err(_) => continue,
        };
        let app = app.clone();
        let stopping = stopping.clone();
        tokio::spawn(async move {
            connection(stream, local, peer, app, limits, stopping).await;
            drop(place);
        });
    }
    // Every place back means every connection closed.
    let _ = places.acquire_many(max as u32).await;
    Ok(())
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
    let routes = TowerToHyperService::new(app);
    let service = hyper::service::service_fn(move |mut request: hyper::Request<Incoming>| {
        request.extensions_mut().insert(info.clone());
        // What axum's `ConnectInfo` extractor reads: pictures queue per peer.
        request
            .extensions_mut()
            .insert(axum::extract::ConnectInfo(peer));
        routes.call(request)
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

/// When bytes last moved on a connection.
struct Activity {
    /// The connection's start, the reference of `last_ms`.
    start: Instant,
    /// Milliseconds from `start` to the last read or write of a byte.
    last_ms: AtomicU64,
}

impl Activity {
    fn new() -> Activity {
        Activity {
            start: Instant::now(),
            last_ms: AtomicU64::new(0),
        }
    }

    fn moved(&self) {
        let ms = self.start.elapsed().as_millis() as u64;
        self.last_ms.store(ms, Ordering::Relaxed);
    }

    /// Completes once nothing has moved for `limit`.
    async fn idle_for(&self, limit: Duration) {
        loop {
            let due =
                self.start + Duration::from_millis(self.last_ms.load(Ordering::Relaxed)) + limit;
            if Instant::now() >= due {
                return;
            }
            tokio::time::sleep_until(due).await;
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
