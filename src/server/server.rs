//! The accept loop: a place per client in the [`Registry`] (evicting when
//! full), one task per client, and a graceful shutdown that tells every
//! connection and waits (briefly) for them. An accept error never ends the
//! service: the loop backs off (a few ms, growing to 1 s) and goes on.

use std::future::Future;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{broadcast, mpsc};

use super::cmd::{self, Context};
use super::connection::{self, Connection, Incoming};
use super::cross_protocol;
use super::registry::Registry;
use super::requests::NOT_A_COMMAND;
use super::response::Responses;
use super::settings::ServerSettings;
use super::shutdown::Shutdown;
use crate::pictures::Pictures;
use crate::protocol::error::{CmdError, ErrorCode};

/// The first pause after a failed accept; it doubles up to [`ACCEPT_BACKOFF_MAX`].
const ACCEPT_BACKOFF_MIN: Duration = Duration::from_millis(5);
/// The longest pause between accepts while they fail (e.g. out of file
/// descriptors): a client is served within about this long of one coming free.
const ACCEPT_BACKOFF_MAX: Duration = Duration::from_secs(1);
/// Failed accepts are logged at most this often (with how many failed).
const ACCEPT_LOG_EVERY: Duration = Duration::from_secs(10);

/// The listener's state.
struct Listener {
    /// The bound socket.
    listener: TcpListener,
    /// One place per client: a limit on connections, so a flood of clients
    /// cannot exhaust memory or file descriptors, and whom to evict when a
    /// newcomer finds them all taken.
    registry: Arc<Registry>,
    /// Failed accepts not yet logged, and when they last were: one line per
    /// [`ACCEPT_LOG_EVERY`], not one per retry.
    accept_failures: (u64, Option<Instant>),
    /// Dropped to tell every connection the server is shutting down.
    notify_shutdown: broadcast::Sender<()>,
    /// Every connection holds a clone; when all are dropped, the receiver
    /// learns that every connection has finished.
    shutdown_complete_tx: mpsc::Sender<()>,
    /// What commands need.
    context: Arc<Context>,
}

/// Per-connection handler.
struct Handler {
    /// The client.
    connection: Connection,
    /// Told when the server shuts down.
    shutdown: Shutdown,
    /// What commands need.
    context: Arc<Context>,
    /// Dropped with the handler: signals the server that this connection is done.
    _shutdown_complete: mpsc::Sender<()>,
}

/// Serves `listener` until `shutdown` completes; then tells every client,
/// waits up to `settings.drain_timeout` for the connections to close, and
/// returns. Answers come from `responses` (and through it the hub), pictures
/// from `pictures`; both are shared with the web page.
pub async fn run(
    listener: TcpListener,
    responses: Arc<Responses>,
    pictures: Arc<Pictures>,
    settings: ServerSettings,
    shutdown: impl Future,
) {
    let hub = responses.hub().clone();
    let (notify_shutdown, _) = broadcast::channel(1);
    let (shutdown_complete_tx, mut shutdown_complete_rx) = mpsc::channel(1);
    let drain = settings.drain_timeout;
    let registry = Registry::new(settings.max_clients, responses.clients().clone());
    let mut server = Listener {
        listener,
        registry,
        accept_failures: (0, None),
        notify_shutdown,
        shutdown_complete_tx,
        context: Arc::new(Context {
            hub,
            responses,
            settings,
            pictures,
        }),
    };
    tokio::select! {
        () = server.run() => {}
        _ = shutdown => {
            tracing::info!("server shutting down");
        }
    }
    let Listener {
        notify_shutdown,
        shutdown_complete_tx,
        ..
    } = server;
    drop(notify_shutdown);
    drop(shutdown_complete_tx);
    if tokio::time::timeout(drain, shutdown_complete_rx.recv())
        .await
        .is_err()
    {
        tracing::warn!("some connections did not close in time");
    }
}

impl Listener {
    /// Accepts clients for ever (until the caller stops awaiting it).
    async fn run(&mut self) {
        loop {
            let (socket, peer) = self.accept().await;
            if let Err(e) = connection::set_keepalive(&socket) {
                tracing::debug!(%peer, error = %e, "no TCP keepalive");
            }
            let Some(admission) = self.registry.admit() else {
                self.context
                    .responses
                    .clients()
                    .refused
                    .fetch_add(1, Ordering::Relaxed);
                tracing::warn!(%peer, "refused: too many clients, all in a request");
                tokio::spawn(refuse(socket, self.registry.max()));
                continue;
            };
            if let Some(why) = admission.evicted {
                tracing::debug!(%peer, ?why, "evicted a connection to make room");
            }
            let mut handler = Handler {
                connection: Connection::new(socket, self.context.settings.max_line_bytes)
                    .with_place(admission.ticket)
                    .counting(self.context.responses.clients().requests.clone()),
                shutdown: Shutdown::new(self.notify_shutdown.subscribe()),
                context: self.context.clone(),
                _shutdown_complete: self.shutdown_complete_tx.clone(),
            };
            tokio::spawn(async move {
                tracing::debug!(%peer, "client connected");
                if let Err(e) = handler.run().await {
                    tracing::debug!(%peer, error = %e, "connection error");
                }
                tracing::debug!(%peer, "client gone");
            });
        }
    }

    /// Accepts, retrying with back-off on errors such as running out of file
    /// descriptors, which pass when other connections close: never gives up.
    async fn accept(&mut self) -> (TcpStream, std::net::SocketAddr) {
        let mut backoff = ACCEPT_BACKOFF_MIN;
        loop {
            match self.listener.accept().await {
                Ok(s) => return s,
                Err(e) => {
                    let (failed, logged) = &mut self.accept_failures;
                    *failed += 1;
                    if logged.is_none_or(|t| t.elapsed() >= ACCEPT_LOG_EVERY) {
                        tracing::warn!(
                            error = %e,
                            failed = *failed,
                            "accept failed; retrying (logged at most every {} s)",
                            ACCEPT_LOG_EVERY.as_secs()
                        );
                        *failed = 0;
                        *logged = Some(Instant::now());
                    }
                }
            }
            tokio::time::sleep(backoff).await;
            backoff = (backoff * 2).min(ACCEPT_BACKOFF_MAX);
        }
    }
}

/// Tells a client over the limit why it is closed.
async fn refuse(socket: TcpStream, max: usize) {
    let mut c = Connection::new(socket, 256);
    let line = CmdError::new(
        ErrorCode::TooManyClients,
        format!(
            "the server already serves its maximum of {max} clients, every one in the \
             middle of a request; try again in a moment"
        ),
    )
    .to_line();
    let _ = tokio::time::timeout(Duration::from_secs(1), c.write_line(&line)).await;
}

impl Handler {
    /// Reads requests and answers them until the client leaves or the server stops.
    async fn run(&mut self) -> std::io::Result<()> {
        let idle = self.context.settings.idle_timeout;
        while !self.shutdown.is_shutdown() {
            let incoming = tokio::select! {
                r = read_with_timeout(&mut self.connection, idle) => r?,
                _ = self.shutdown.recv() => return Ok(()),
            };
            let line = match incoming {
                Some(Incoming::Line(line)) => line,
                Some(Incoming::Closed) => return Ok(()),
                Some(Incoming::Evicted(why)) => {
                    let max = self.context.settings.max_clients;
                    let e = CmdError::new(ErrorCode::Evicted, why.message(max));
                    self.connection.farewell(&e).await;
                    return Ok(());
                }
                Some(Incoming::TooLong) => {
                    self.connection.answering(NOT_A_COMMAND);
                    let e = CmdError::line_too_long(self.context.settings.max_line_bytes);
                    self.connection.write_line(&e.to_line()).await?;
                    continue;
                }
                Some(Incoming::NotText) => {
                    self.connection.answering(NOT_A_COMMAND);
                    let e = CmdError::bad_json("the line is not UTF-8 text");
                    self.connection.write_line(&e.to_line()).await?;
                    continue;
                }
                None => {
                    let e = CmdError::new(
                        ErrorCode::IdleTimeout,
                        format!(
                            "no request for {} s; closing",
                            idle.unwrap_or_default().as_secs()
                        ),
                    );
                    let _ = self.connection.write_line(&e.to_line()).await;
                    return Ok(());
                }
            };
            if line.trim().is_empty() {
                continue;
            }
            if cross_protocol::is_http(&line) {
                // Before anything after it (a body) is read: see `cross_protocol`.
                tracing::warn!("an HTTP request on the JSON-lines port; connection closed");
                self.connection.answering(NOT_A_COMMAND);
                let e = CmdError::bad_request(
                    "this port speaks newline-delimited JSON, not HTTP; closing the connection",
                );
                let _ = tokio::time::timeout(
                    Duration::from_millis(200),
                    self.connection.write_line(&e.to_line()),
                )
                .await;
                return Ok(());
            }
            match cmd::Command::parse_authorised(&line, self.context.settings.token.as_deref()) {
                Ok(command) => {
                    self.connection.answering(command.name());
                    self.connection.set_busy(true);
                    command
                        .apply(&self.context, &mut self.connection, &mut self.shutdown)
                        .await?;
                    self.connection.set_busy(false);
                }
                Err(e) => {
                    self.connection.answering(NOT_A_COMMAND);
                    self.connection.write_line(&e.to_line()).await?
                }
            }
        }
        Ok(())
    }
}

/// The next request, or `None` if the client stayed silent for `idle`.
async fn read_with_timeout(
    c: &mut Connection,
    idle: Option<Duration>,
) -> std::io::Result<Option<Incoming>> {
    match idle {
        Some(d) => match tokio::time::timeout(d, c.read()).await {
            Ok(r) => r.map(Some),
            Err(_) => Ok(None),
        },
        None => c.read().await.map(Some),
    }
}
