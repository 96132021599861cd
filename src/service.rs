//! The whole service in this process, on ports of the system's choosing on
//! 127.0.0.1: a frame source through the real pipeline into the hub, the TCP
//! server and, when asked for, the live view's web page, on a tokio runtime
//! of their own.
//!
//! For benchmarks, tests and demos that talk to the service over real sockets
//! without starting the binary. `fibregrasp serve` wires the same parts
//! itself, because it also listens where it is configured to, handles signals,
//! talks to systemd and stops within a budget.

use std::io;
use std::net::{Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::config::ServerConfig;
use crate::live::{self, PictureSettings, Pictures, WebSettings};
use crate::pipeline::{Hub, Pipeline, PipelineSettings};
use crate::server::{self, ServerSettings};
use crate::source::FrameSource;

/// How long dropping a [`LocalService`] waits for the analysis to finish the
/// frame in hand: generous, for a loaded machine.
const STOP_WAIT: Duration = Duration::from_secs(10);

/// How to start a [`LocalService`].
pub struct LocalSettings {
    /// The pipeline: channel, analysis and the stages after it.
    pub pipeline: PipelineSettings,
    /// The TCP server.
    pub server: ServerSettings,
    /// The pictures of `snapshot`, shared with the web page.
    pub pictures: PictureSettings,
    /// The live view's web page on a port of its own, or `None` for no page.
    pub web: Option<WebSettings>,
}

impl Default for LocalSettings {
    /// The defaults of the configuration file, without the web page.
    fn default() -> Self {
        LocalSettings {
            pipeline: PipelineSettings::default(),
            server: ServerSettings::from(&ServerConfig::default()),
            pictures: PictureSettings::default(),
            web: None,
        }
    }
}

/// The running service; dropping it stops the server and the web page, then
/// the pipeline.
pub struct LocalService {
    /// Where the TCP server listens.
    pub addr: SocketAddr,
    /// Where the web page is served, when one was asked for.
    pub web_addr: Option<SocketAddr>,
    /// The hub, for counters and results without a client.
    pub hub: Arc<Hub>,
    /// The picture maker of `snapshot` and the web page, e.g. for counting
    /// renderings.
    pub pictures: Arc<Pictures>,
    /// Set to true to stop the server and the web page.
    stop: watch::Sender<bool>,
    /// The thread running the tokio runtime, until joined.
    runtime: Option<JoinHandle<()>>,
    /// The acquisition and analysis threads, stopped after the server.
    pipeline: Option<Pipeline>,
}

impl LocalService {
    /// Starts the pipeline on `source` into `hub`, then the server (and the
    /// web page) on 127.0.0.1:0. `hub` is made by the caller, with whatever
    /// it needs attached (e.g. the tracker of a tracking stage).
    ///
    /// Blocks only until the listeners are bound, so it may be called from
    /// async code too.
    pub fn start(
        source: Box<dyn FrameSource>,
        hub: Arc<Hub>,
        settings: LocalSettings,
    ) -> io::Result<LocalService> {
        let LocalSettings {
            pipeline,
            server: server_settings,
            pictures,
            web,
        } = settings;
        let pipeline = Pipeline::start(source, hub.clone(), pipeline)?;
        let pictures = Arc::new(Pictures::new(hub.clone(), pictures));
        let (stop, stopping) = watch::channel(false);
        let (bound_tx, bound_rx) = std::sync::mpsc::channel();
        let shared = pictures.clone();
        let runtime = std::thread::Builder::new()
            .name("server".into())
            .spawn(move || {
                let rt = match tokio::runtime::Builder::new_multi_thread()
                    .worker_threads(2)
                    .thread_name("server")
                    .enable_all()
                    .build()
                {
                    Ok(rt) => rt,
                    Err(e) => {
                        let _ = bound_tx.send(Err(e));
                        return;
                    }
                };
                rt.block_on(async move {
                    let bound = Listeners::bind(web.is_some())
                        .await
                        .and_then(|l| Ok((l.addrs()?, l)));
                    let listeners = match bound {
                        Ok((addrs, l)) => {
                            let _ = bound_tx.send(Ok(addrs));
                            l
                        }
                        Err(e) => {
                            let _ = bound_tx.send(Err(e));
                            return;
                        }
                    };
                    let stopped = |mut rx: watch::Receiver<bool>| async move {
                        let _ = rx.wait_for(|s| *s).await;
                    };
                    let page = listeners.web.zip(web).map(|(listener, web)| {
                        tokio::spawn(live::serve(
                            listener,
                            shared.clone(),
                            web,
                            stopped(stopping.clone()),
                        ))
                    });
                    server::run_with_pictures(
                        listeners.tcp,
                        shared,
                        server_settings,
                        stopped(stopping),
                    )
                    .await;
                    if let Some(page) = page {
                        match page.await {
                            Ok(Ok(())) => {}
                            Ok(Err(e)) => tracing::error!(error = %e, "the web page failed"),
                            Err(e) => tracing::error!(error = %e, "the web page's task failed"),
                        }
                    }
                });
            })?;
        let bound = bound_rx.recv().unwrap_or_else(|_| {
            Err(io::Error::other(
                "the server thread ended before it listened",
            ))
        });
        let (addr, web_addr) = match bound {
            Ok(a) => a,
            Err(e) => {
                let _ = runtime.join();
                return Err(e);
            }
        };
        Ok(LocalService {
            addr,
            web_addr,
            hub,
            pictures,
            stop,
            runtime: Some(runtime),
            pipeline: Some(pipeline),
        })
    }
}

/// The listeners, bound before the server starts so that their addresses
/// are known to the caller.
struct Listeners {
    /// The TCP server's.
    tcp: TcpListener,
    /// The web page's, when one was asked for.
    web: Option<TcpListener>,
}

impl Listeners {
    /// Both on 127.0.0.1 at ports of the system's choosing (the web page's
    /// only if `web`).
    async fn bind(web: bool) -> io::Result<Listeners> {
        let any_port = SocketAddr::from((Ipv4Addr::LOCALHOST, 0));
        let tcp = TcpListener::bind(any_port).await?;
        let web = if web {
            Some(TcpListener::bind(any_port).await?)
        } else {
            None
        };
        Ok(Listeners { tcp, web })
    }

    /// The TCP server's address and the web page's.
    fn addrs(&self) -> io::Result<(SocketAddr, Option<SocketAddr>)> {
        let web = self.web.as_ref().map(TcpListener::local_addr).transpose()?;
        Ok((self.tcp.local_addr()?, web))
    }
}

impl Drop for LocalService {
    fn drop(&mut self) {
        let _ = self.stop.send(true);
        if let Some(t) = self.runtime.take() {
            let _ = t.join();
        }
        if let Some(p) = self.pipeline.take() {
            p.stop(STOP_WAIT);
        }
    }
}
