//! The accept loop: a connection limit, one task per client, and a graceful
//! shutdown that tells every connection and waits (briefly) for them.

use std::future::Future;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{broadcast, mpsc, Semaphore};

use super::cmd::{self, Context};
use super::connection::{Connection, Incoming};
use super::error::{CmdError, ErrorCode};
use super::response::Responses;
use super::shutdown::Shutdown;
use super::ServerSettings;
use crate::pictures::Pictures;

/// The listener's state.
struct Listener {
    /// The bound socket.
    listener: TcpListener,
    /// One permit per client: a limit on connections, so a flood of clients
    /// cannot exhaust memory or file descriptors.
    limit_connections: Arc<Semaphore>,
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
    let mut server = Listener {
        listener,
        limit_connections: Arc::new(Semaphore::new(settings.max_clients)),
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
        res = server.run() => {
            if let Err(e) = res {
                tracing::error!(error = %e, "accept loop failed");
            }
        }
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
    async fn run(&mut self) -> std::io::Result<()> {
        loop {
            let (socket, peer) = self.accept().await?;
            let permit = match self.limit_connections.clone().try_acquire_owned() {
                Ok(p) => p,
                Err(_) => {
                    self.context
                        .responses
                        .clients()
                        .refused
                        .fetch_add(1, Ordering::Relaxed);
                    tracing::warn!(%peer, "refused: too many clients");
                    tokio::spawn(refuse(socket, self.context.settings.max_clients));
                    continue;
                }
            };
            let mut handler = Handler {
                connection: Connection::new(socket, self.context.settings.max_line_bytes),
                shutdown: Shutdown::new(self.notify_shutdown.subscribe()),
                context: self.context.clone(),
                _shutdown_complete: self.shutdown_complete_tx.clone(),
            };
            tokio::spawn(async move {
                let clients = handler.context.responses.clients();
                clients.connected.fetch_add(1, Ordering::Relaxed);
                tracing::debug!(%peer, "client connected");
                if let Err(e) = handler.run().await {
                    tracing::debug!(%peer, error = %e, "connection error");
                }
                handler
                    .context
                    .responses
                    .clients()
                    .connected
                    .fetch_sub(1, Ordering::Relaxed);
                tracing::debug!(%peer, "client gone");
                drop(permit);
            });
        }
    }

    /// Accepts, retrying with back-off on errors such as running out of file
    /// descriptors, which pass when other connections close.
    async fn accept(&mut self) -> std::io::Result<(TcpStream, std::net::SocketAddr)> {
        let mut backoff = 1;
        loop {
            match self.listener.accept().await {
                Ok(s) => return Ok(s),
                Err(e) => {
                    if backoff > 64 {
                        return Err(e);
                    }
                    tracing::warn!(error = %e, "accept failed; retrying");
                }
            }
            tokio::time::sleep(Duration::from_secs(backoff)).await;
            backoff *= 2;
        }
    }
}

/// Tells a client over the limit why it is closed.
async fn refuse(socket: TcpStream, max: usize) {
    let mut c = Connection::new(socket, 256);
    let line = CmdError::new(
        ErrorCode::TooManyClients,
        format!("the server already serves its maximum of {max} clients"),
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
                Some(Incoming::TooLong) => {
                    let e = CmdError::line_too_long(self.context.settings.max_line_bytes);
                    self.connection.write_line(&e.to_line()).await?;
                    continue;
                }
                Some(Incoming::NotText) => {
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
            match cmd::Command::parse_authorised(&line, self.context.settings.token.as_deref()) {
                Ok(command) => {
                    command
                        .apply(&self.context, &mut self.connection, &mut self.shutdown)
                        .await?
                }
                Err(e) => self.connection.write_line(&e.to_line()).await?,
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
