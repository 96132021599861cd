//! The one place that wires the service: from a validated configuration to
//! the running parts (as ripgrep's `HiArgs` "knows how to create" its
//! runtime objects from the parsed arguments).
//!
//! ```text
//! Config ──Service::builder──► Service ──start──► Running ──serve(listeners)──► until shutdown
//!           opens the source      (nothing       pipeline threads     TCP server and web page
//!           hub, tracker,          runs yet)     (acquisition,        on the caller's runtime
//!           responses, pictures                   analysis worker)
//! ```
//!
//! - [`Service`] holds every part, built once: the frame source, the
//!   [`Hub`] made with the tracker it holds, the pipeline's settings with
//!   the tracker as its stage, the server's [`Responses`], the [`Pictures`]
//!   shared by `snapshot` and the page, and the listen addresses. A
//!   simulated camera's drifting scene sits on a
//!   [`SimStage`](crate::source::sim::SimStage) and plays the grasps of a
//!   [`SimGrasp`](crate::source::sim::SimGrasp): cells the hub is made
//!   with and hands to the server's `sim_jog` and `sim_grasp`, so the
//!   server never holds the camera.
//! - [`Running`] is the service with its pipeline threads started; its
//!   [`serve`](Running::serve) runs the TCP server and the page on listeners
//!   the caller bound, until a shutdown future completes.
//! - [`LocalService`] is the same on 127.0.0.1 at ports the system picks,
//!   on a runtime of its own: for benchmarks, tests and demos.
//!
//! `fibregrasp serve` adds only what is its own: its addresses, signals,
//! systemd and the stop budget.

use std::future::Future;
use std::io;
use std::net::{Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use tokio::net::TcpListener;
use tokio::sync::watch;

use crate::attempt::AttemptLog;
use crate::calibration::Calibration;
use crate::config::{Config, ConfigError, SimMode, SourceKind};
use crate::fd_budget::Budget;
use crate::hub::{Hub, HubParts, HubSettings, Tracking};
use crate::live::{self, WebSettings};
use crate::pairs::{PairLog, Pairs};
use crate::pictures::{PictureSettings, Pictures};
use crate::pipeline::{AnalyzeFn, Pipeline, PipelineSettings, ResultStage, TrackingStage};
use crate::server::{self, ClientCounts, Responses, ServerSettings};
use crate::source::replay::ReplaySource;
use crate::source::sim::{SimCells, SimSource};
use crate::source::{FrameSource, SourceError};
use crate::validate::ParamError;

/// How long dropping a [`LocalService`] waits for the analysis to finish the
/// frame in hand: generous, for a loaded machine.
const STOP_WAIT: Duration = Duration::from_secs(10);

/// Connections at once to `[metrics] listen`: a scraper holds one.
const METRICS_CONNECTIONS: usize = 4;

/// How long the web page gets to close its streams once the server stopped.
const WEB_CLOSE_WAIT: Duration = Duration::from_millis(500);

/// Why the service cannot be built or started.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The configuration is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The replay's files cannot be played.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The camera's section is not usable.
    #[error("source.gige.{}: {}", .0.key, .0.message)]
    Gige(ParamError),
    /// `source.kind = "gige"` in a build without the camera.
    #[error("source.kind = \"gige\": this build has no GigE Vision support (feature `gige`)")]
    NoGige,
    /// The tracker's parameters are out of range.
    #[error("tracking parameters: {0}")]
    Tracking(ParamError),
    /// A thread, runtime or listener could not be had.
    #[error("{what}: {source}")]
    Io {
        /// What was being done, e.g. `server.listen: cannot listen on 127.0.0.1:7878`.
        what: String,
        /// Why not.
        source: io::Error,
    },
}

impl ServiceError {
    /// Whether the configuration is at fault (and not the machine or the
    /// files), so the command line can say so with its exit code.
    pub fn is_config(&self) -> bool {
        matches!(self, ServiceError::Config(_))
    }

    fn io(what: impl Into<String>) -> impl FnOnce(io::Error) -> ServiceError {
        let what = what.into();
        move |source| ServiceError::Io { what, source }
    }
}

/// A source kind's name as the configuration spells it (`sim`, `replay`,
/// `gige`): its serde name.
pub fn kind_name(kind: SourceKind) -> String {
    serde_json::to_value(kind)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// Opens the configured frame source, with the simulated stage and grasps
/// it draws when it is the simulated camera's drifting scene (only that
/// scene has them). The camera itself is opened (by address) on the
/// acquisition thread's first poll.
fn open_source(
    cfg: &Config,
    kind: SourceKind,
) -> Result<(Box<dyn FrameSource>, Option<SimCells>), ServiceError> {
    if kind == SourceKind::Sim && cfg.source.sim.mode == SimMode::Drift {
        let cells = SimCells::default();
        let source = SimSource::on_stage(cfg.source.sim.clone(), cells.stage.clone())
            .with_grasp(cells.grasp.clone())
            .with_place(cells.place.clone());
        return Ok((Box::new(source), Some(cells)));
    }
    Ok((open_other_source(cfg, kind)?, None))
}

/// Opens a source that has no simulated stage.
fn open_other_source(cfg: &Config, kind: SourceKind) -> Result<Box<dyn FrameSource>, ServiceError> {
    Ok(match kind {
        SourceKind::Sim => Box::new(SimSource::new(cfg.source.sim.clone())),
        SourceKind::Replay => {
            let r = &cfg.source.replay;
            let limits = cfg.image.clone();
            let source = if !r.files.is_empty() {
                ReplaySource::from_files(r.files.clone(), r.fps, r.once, limits)?
            } else if let Some(dir) = &r.dir {
                ReplaySource::from_dir(dir, r.fps, r.once, limits)?
            } else {
                // `validate` requires one of them.
                return Err(ConfigError::Invalid {
                    path: "configuration".into(),
                    key: "source.replay.dir".into(),
                    message: "a replay source needs `dir` or `files`".into(),
                }
                .into());
            };
            Box::new(source.with_watchdog(r.watchdog()))
        }
        #[cfg(feature = "gige")]
        SourceKind::Gige => Box::new(
            crate::source::gige::GigeSource::new(cfg.source.gige.clone())
                .map_err(ServiceError::Gige)?,
        ),
        #[cfg(not(feature = "gige"))]
        SourceKind::Gige => return Err(ServiceError::NoGige),
    })
}

/// Where a configuration has the service listen: known before anything is
/// opened, so `serve` binds them first and a port in use fails at once,
/// without touching the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ListenAddrs {
    /// The TCP server's address (`server.listen`).
    pub tcp: SocketAddr,
    /// The page's address (`web.listen`), when the page is enabled.
    pub web: Option<SocketAddr>,
    /// `/metrics` alone (`metrics.listen`), when set.
    pub metrics: Option<SocketAddr>,
}

impl ListenAddrs {
    /// The addresses of a validated configuration.
    pub fn of(cfg: &Config) -> ListenAddrs {
        ListenAddrs {
            tcp: cfg.server.listen_addr(),
            web: cfg.web.enabled.then(|| cfg.web.listen_addr()),
            metrics: cfg.metrics.listen_addr(),
        }
    }
}

/// What to build a [`Service`] from: the configuration, and what a test or
/// benchmark puts in place of the configured parts.
pub struct ServiceBuilder {
    /// The validated configuration.
    cfg: Config,
    /// A source given by the caller instead of the configured one, with the
    /// kind it reports.
    source: Option<(SourceKind, Box<dyn FrameSource>)>,
    /// A stand-in for the analysis (tests that inject faults or slowness).
    analyze: Option<AnalyzeFn>,
    /// Whether results get track ids (on, as the service always runs; off
    /// for tests that compare served results with the bare analysis).
    tracking: bool,
    /// The process' descriptor limit, when the connection limits are to be
    /// sized to it (`serve` does; a service inside a test process does not).
    descriptor_limit: Option<u64>,
}

impl ServiceBuilder {
    /// Frames from `source` instead of the configured source; `kind` is what
    /// `status` reports of it.
    pub fn source(mut self, kind: SourceKind, source: Box<dyn FrameSource>) -> Self {
        self.source = Some((kind, source));
        self
    }

    /// Analyses with `analyze` instead of the analysis.
    pub fn analyze(mut self, analyze: AnalyzeFn) -> Self {
        self.analyze = Some(analyze);
        self
    }

    /// Serves the bare analysis, without track ids.
    pub fn without_tracking(mut self) -> Self {
        self.tracking = false;
        self
    }

    /// Sizes the connection limits to a descriptor limit of `limit` (see
    /// [`crate::fd_budget`]): a limit lowered to fit is warned about, naming
    /// its key and both numbers.
    pub fn descriptor_limit(mut self, limit: u64) -> Self {
        self.descriptor_limit = Some(limit);
        self
    }

    /// Opens the source (unless one was given) and makes every part.
    pub fn build(self) -> Result<Service, ServiceError> {
        let ServiceBuilder {
            cfg,
            source,
            analyze,
            tracking,
            descriptor_limit,
        } = self;
        let budget = descriptor_limit.map(|limit| descriptor_budget(&cfg, limit));
        let (kind, source, sim) = match source {
            Some((kind, given)) => (kind, given, None),
            None => {
                let kind = cfg.source_kind()?;
                let (source, sim) = open_source(&cfg, kind)?;
                (kind, source, sim)
            }
        };
        let calibration = Calibration::from(&cfg.calibration);
        // Every result gets track ids right after the analysis; the server
        // announces stage moves (in stage units through the calibration) to
        // the same tracker, which the hub holds.
        let tracking = if tracking {
            Some(open_tracking(&cfg, &calibration)?)
        } else {
            None
        };
        let mut stages: Vec<Box<dyn ResultStage>> = Vec::new();
        if let Some(tracker) = &tracking {
            stages.push(Box::new(TrackingStage(tracker.clone())));
        }
        // `sim_jog` and `sim_grasp` reach the simulated camera's cells
        // through the hub: cells the camera reads, not the camera.
        let hub = Arc::new(Hub::new(
            HubSettings {
                source_kind: kind_name(kind),
                source_description: source.describe(),
                params: cfg.analysis.clone(),
                allow_set_params: cfg.server.allow_set_params,
                subscriber_queue: cfg.server.subscriber_queue,
                stale_after: Duration::from_millis(cfg.pipeline.stale_after_ms),
                timing_window: cfg.pipeline.timing_window,
            },
            HubParts {
                tracking,
                sim,
                pairs: Arc::new(open_pairs(&cfg, &calibration)?),
            },
        ));
        let clients = Arc::new(ClientCounts::default());
        Ok(Service {
            source,
            pipeline: PipelineSettings {
                channel_capacity: cfg.pipeline.channel_capacity,
                calibration,
                analyze,
                analysis_threads: cfg.pipeline.analysis_threads,
                stages,
            },
            responses: Arc::new(Responses::new(hub.clone(), clients)),
            pictures: Arc::new(Pictures::new(
                hub.clone(),
                PictureSettings {
                    max_render_rate: cfg.web.max_render_rate,
                },
            )),
            hub,
            server: ServerSettings {
                max_clients: budget.map_or(cfg.server.max_clients, |b| b.tcp),
                ..ServerSettings::from(&cfg.server)
            },
            web: cfg.web.enabled.then(|| WebSettings {
                max_viewers: cfg.web.max_viewers,
                max_connections: budget.map_or(cfg.web.max_connections, |b| b.web),
                header_timeout: Duration::from_millis(cfg.web.header_timeout_ms),
                idle_timeout: Duration::from_secs(cfg.web.idle_timeout_s),
                token: cfg.server.token.clone(),
                allowed_hosts: cfg.web.allowed_hosts.clone(),
            }),
            // A scraper or two: a few connections out of the reserve.
            metrics: cfg.metrics.listen.is_some().then(|| WebSettings {
                max_viewers: 1,
                max_connections: METRICS_CONNECTIONS,
                header_timeout: Duration::from_millis(cfg.web.header_timeout_ms),
                idle_timeout: Duration::from_secs(cfg.web.idle_timeout_s),
                token: cfg.server.token.clone(),
                allowed_hosts: cfg.web.allowed_hosts.clone(),
            }),
            budget,
        })
    }
}

/// The tracker of `cfg`, with its attempt book and the book's log (opened
/// here, so that a log that cannot be written fails the build).
fn open_tracking(cfg: &Config, calibration: &Calibration) -> Result<Arc<Tracking>, ServiceError> {
    let log = match &cfg.attempts.log {
        Some(path) => Some(
            AttemptLog::open(path, cfg.attempts.log_max_bytes).map_err(|e| ServiceError::Io {
                what: format!("attempts.log: cannot open {}", path.display()),
                source: e.source,
            })?,
        ),
        None => None,
    };
    Tracking::with_attempts(
        cfg.tracking.clone(),
        calibration.clone(),
        cfg.attempts.clone(),
        log,
    )
    .map_err(ServiceError::Tracking)
}

/// The pairs' room of `cfg`, with its log (opened here, so that a log
/// that cannot be written fails the build).
fn open_pairs(cfg: &Config, calibration: &Calibration) -> Result<Pairs, ServiceError> {
    let log =
        match &cfg.pairs.log {
            Some(path) => Some(PairLog::open(path, cfg.pairs.log_max_bytes).map_err(|e| {
                ServiceError::Io {
                    what: format!("pairs.log: cannot open {}", path.display()),
                    source: e.source,
                }
            })?),
            None => None,
        };
    Ok(Pairs::new(cfg.pairs.clone(), calibration.clone(), log))
}

/// The web page's connections wanted before sizing: its cap
/// (`web.max_connections`), none when the page is off. (The page's few
/// lingering refusals come out of the reserve.)
fn wanted_web_connections(cfg: &Config) -> usize {
    if cfg.web.enabled {
        cfg.web.max_connections
    } else {
        0
    }
}

/// The connection limits sized to `limit` descriptors, with a warning for
/// each that had to be lowered.
fn descriptor_budget(cfg: &Config, limit: u64) -> Budget {
    let wanted_web = wanted_web_connections(cfg);
    let budget = Budget::new(limit, cfg.server.max_clients, wanted_web);
    for (key, wanted, got) in [
        ("server.max_clients", cfg.server.max_clients, budget.tcp),
        ("web.max_connections", wanted_web, budget.web),
    ] {
        if got < wanted {
            tracing::warn!(
                key,
                configured = wanted,
                lowered_to = got,
                descriptor_limit = limit,
                reserve = budget.reserve,
                "{key} lowered from {wanted} to {got}: the descriptor limit (RLIMIT_NOFILE) \
                 is {limit}, {} of them kept for files, sockets and logs; raise LimitNOFILE",
                budget.reserve
            );
        }
    }
    budget
}

/// Every part of the service, made from the configuration; nothing runs yet.
pub struct Service {
    /// Where frames come from, until the pipeline's acquisition thread takes it.
    source: Box<dyn FrameSource>,
    /// The shared state: results, counters, parameters, the tracker.
    hub: Arc<Hub>,
    /// The pipeline: channel, analysis, calibration and the tracker's stage.
    pipeline: PipelineSettings,
    /// The wire format of results and status, shared by the server and the page.
    responses: Arc<Responses>,
    /// The pictures of `snapshot`, shared with the page.
    pictures: Arc<Pictures>,
    /// The TCP server's limits and token.
    server: ServerSettings,
    /// The page's settings, when `[web]` is enabled.
    web: Option<WebSettings>,
    /// The settings of `/metrics` alone, when `[metrics] listen` is set.
    metrics: Option<WebSettings>,
    /// The descriptor limit the connection limits were sized to, if they were.
    budget: Option<Budget>,
}

impl Service {
    /// A builder from `cfg`, validated once where it was loaded (see
    /// [`crate::config::load`]); building checks only that a source was
    /// chosen, when none is given.
    pub fn builder(cfg: &Config) -> ServiceBuilder {
        ServiceBuilder {
            cfg: cfg.clone(),
            source: None,
            analyze: None,
            tracking: true,
            descriptor_limit: None,
        }
    }

    /// The service as `cfg` configures it.
    pub fn new(cfg: &Config) -> Result<Service, ServiceError> {
        Self::builder(cfg).build()
    }

    /// The source's description (`"replay of 12 files at 9 fps"`).
    pub fn source_description(&self) -> String {
        self.source.describe()
    }

    /// The descriptor limit and the connection limits sized to it, when
    /// the builder was given a [limit](ServiceBuilder::descriptor_limit).
    pub fn descriptor_budget(&self) -> Option<Budget> {
        self.budget
    }

    /// Starts the pipeline's threads: frames flow into the hub from now on.
    pub fn start(self) -> Result<Running, ServiceError> {
        let Service {
            source,
            hub,
            pipeline,
            responses,
            pictures,
            server,
            web,
            metrics,
            ..
        } = self;
        let pipeline = Pipeline::start(source, hub.clone(), pipeline)
            .map_err(ServiceError::io("starting the pipeline threads"))?;
        Ok(Running {
            hub,
            responses,
            pictures,
            server,
            web,
            metrics,
            pipeline,
        })
    }

    /// Starts everything in this process on 127.0.0.1, at ports the system
    /// picks, on a tokio runtime of its own. Blocks only until the
    /// listeners are bound, so it may be called from async code too.
    pub fn start_local(self) -> Result<LocalService, ServiceError> {
        let web = self.web.is_some();
        let running = self.start()?;
        let hub = running.hub.clone();
        let pictures = running.pictures.clone();
        let clients = running.clients().clone();
        let (stop, mut stopping) = watch::channel(false);
        let (bound_tx, bound_rx) = std::sync::mpsc::channel();
        let runtime = std::thread::Builder::new()
            .name("server".into())
            .spawn(move || {
                let rt = match server_runtime() {
                    Ok(rt) => rt,
                    Err(e) => {
                        let _ = bound_tx.send(Err(e));
                        return running;
                    }
                };
                rt.block_on(async {
                    let any_port = SocketAddr::from((Ipv4Addr::LOCALHOST, 0));
                    let bound = async {
                        let tcp = TcpListener::bind(any_port).await?;
                        let page = match web {
                            true => Some(TcpListener::bind(any_port).await?),
                            false => None,
                        };
                        let addrs = (
                            tcp.local_addr()?,
                            page.as_ref().map(TcpListener::local_addr).transpose()?,
                        );
                        io::Result::Ok((tcp, page, addrs))
                    }
                    .await;
                    let (tcp, page) = match bound {
                        Ok((tcp, page, addrs)) => {
                            let _ = bound_tx.send(Ok(addrs));
                            (tcp, page)
                        }
                        Err(e) => {
                            let _ = bound_tx.send(Err(e));
                            return;
                        }
                    };
                    let end = running
                        .serve(tcp, page, None, async move {
                            let _ = stopping.wait_for(|s| *s).await;
                        })
                        .await;
                    if let ServeEnd::Failed(why) = end {
                        tracing::error!(%why, "the server ended on its own");
                    }
                });
                running
            })
            .map_err(ServiceError::io("starting the server thread"))?;
        let bound = bound_rx.recv().unwrap_or_else(|_| {
            Err(io::Error::other(
                "the server thread ended before it listened",
            ))
        });
        match bound {
            Ok((addr, web_addr)) => Ok(LocalService {
                addr,
                web_addr,
                hub,
                pictures,
                clients,
                stop,
                runtime: Some(runtime),
            }),
            Err(e) => {
                if let Ok(running) = runtime.join() {
                    running.stop(STOP_WAIT);
                }
                Err(ServiceError::Io {
                    what: "listening on 127.0.0.1".into(),
                    source: e,
                })
            }
        }
    }
}

/// The tokio runtime the server and the page run on: two worker threads,
/// apart from the analysis.
pub fn server_runtime() -> io::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("server")
        .enable_all()
        .build()
}

/// How [`Running::serve`] ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ServeEnd {
    /// The caller's shutdown future completed.
    Requested,
    /// The TCP server or the web page ended on its own; the message says which and why.
    Failed(String),
}

/// The service with its pipeline running.
pub struct Running {
    /// The shared state.
    hub: Arc<Hub>,
    /// The wire format, shared by the server and the page.
    responses: Arc<Responses>,
    /// The pictures, shared by `snapshot` and the page.
    pictures: Arc<Pictures>,
    /// The TCP server's limits and token.
    server: ServerSettings,
    /// The page's settings, when it is enabled.
    web: Option<WebSettings>,
    /// The settings of `/metrics` alone, when it has a listener.
    metrics: Option<WebSettings>,
    /// The acquisition and analysis threads.
    pipeline: Pipeline,
}

impl Running {
    /// The shared state.
    pub fn hub(&self) -> &Arc<Hub> {
        &self.hub
    }

    /// The server's client counters (for systemd's status line).
    pub fn clients(&self) -> &Arc<ClientCounts> {
        self.responses.clients()
    }

    /// Serves `tcp` (and the page on `web`, when the page is enabled, and
    /// `/metrics` alone on `metrics`, when that is set) until `shutdown`
    /// completes, or until the server or the page ends on its
    /// own; then the page is told to close, every client is told goodbye,
    /// and this returns, once both are done (or their time is up), how it
    /// ended. The pipeline keeps running: stop it with
    /// [`request_stop`](Running::request_stop) or [`stop`](Running::stop).
    pub async fn serve(
        &self,
        tcp: TcpListener,
        web: Option<TcpListener>,
        metrics: Option<TcpListener>,
        shutdown: impl Future,
    ) -> ServeEnd {
        let (web_stop, mut web_stopping) = watch::channel(false);
        let scrapes = metrics
            .zip(self.metrics.clone())
            .map(|(listener, settings)| {
                let mut stopping = web_stop.subscribe();
                tokio::spawn(crate::metrics::serve(
                    listener,
                    self.responses.clone(),
                    settings.limits(),
                    settings.guard(),
                    async move {
                        let _ = stopping.wait_for(|s| *s).await;
                    },
                ))
            });
        let (page_end_tx, page_end_rx) = tokio::sync::oneshot::channel::<String>();
        let page = web.zip(self.web.clone()).map(|(listener, settings)| {
            let page = live::serve(
                listener,
                self.responses.clone(),
                self.pictures.clone(),
                settings,
                async move {
                    let _ = web_stopping.wait_for(|s| *s).await;
                },
            );
            tokio::spawn(async move {
                let outcome = page.await;
                let why = match &outcome {
                    Ok(()) => "the web page stopped serving".to_string(),
                    Err(e) => format!("the web page failed: {e}"),
                };
                let _ = page_end_tx.send(why);
                outcome
            })
        });
        let page_ended = async {
            match page {
                // A page task that panicked drops its sender unsent.
                Some(_) => page_end_rx
                    .await
                    .unwrap_or_else(|_| "the web page's task failed".into()),
                None => std::future::pending().await,
            }
        };
        let requested = std::sync::atomic::AtomicBool::new(false);
        let page_failure = std::sync::Mutex::new(None);
        server::run(
            tcp,
            self.responses.clone(),
            self.pictures.clone(),
            self.server.clone(),
            async {
                tokio::select! {
                    _ = shutdown => requested.store(true, std::sync::atomic::Ordering::Relaxed),
                    why = page_ended => *page_failure.lock().unwrap() = Some(why),
                }
                let _ = web_stop.send(true);
            },
        )
        .await;
        let _ = web_stop.send(true);
        if let Some(scrapes) = scrapes {
            match tokio::time::timeout(WEB_CLOSE_WAIT, scrapes).await {
                Ok(Ok(Ok(()))) => {}
                Ok(Ok(Err(e))) => tracing::error!(error = %e, "the metrics listener failed"),
                Ok(Err(e)) => tracing::error!(error = %e, "the metrics listener's task failed"),
                Err(_) => tracing::warn!("the metrics listener did not close in time"),
            }
        }
        if let Some(page) = page {
            match tokio::time::timeout(WEB_CLOSE_WAIT, page).await {
                Ok(Ok(Ok(()))) => {}
                Ok(Ok(Err(e))) => tracing::error!(error = %e, "the web page failed"),
                Ok(Err(e)) => tracing::error!(error = %e, "the web page's task failed"),
                Err(_) => tracing::warn!("the web page did not close in time"),
            }
        }
        if requested.into_inner() {
            ServeEnd::Requested
        } else if let Some(why) = page_failure.into_inner().unwrap() {
            ServeEnd::Failed(why)
        } else {
            ServeEnd::Failed("the TCP server stopped accepting connections".into())
        }
    }

    /// Why a pipeline thread ended when nobody asked it to (it panicked):
    /// the service cannot go on without it. A replay that finished is not
    /// such an end.
    pub fn pipeline_failure(&self) -> Option<String> {
        self.pipeline.unexpected_end()
    }

    /// Asks the pipeline to stop: acquisition stops polling, the worker
    /// finishes the frame in hand.
    pub fn request_stop(&self) {
        self.pipeline.request_stop();
    }

    /// Stops the pipeline and waits up to `timeout` for its threads; `false`
    /// if the analysis was still busy then.
    pub fn stop(self, timeout: Duration) -> bool {
        self.pipeline.stop(timeout)
    }
}

/// The whole service in this process on 127.0.0.1 (see
/// [`Service::start_local`]); dropping it stops the server and the web
/// page, then the pipeline.
pub struct LocalService {
    /// Where the TCP server listens.
    pub addr: SocketAddr,
    /// Where the web page is served, when `[web]` is enabled.
    pub web_addr: Option<SocketAddr>,
    /// The hub, for counters and results without a client.
    pub hub: Arc<Hub>,
    /// The picture maker of `snapshot` and the web page, e.g. for counting
    /// renderings.
    pub pictures: Arc<Pictures>,
    /// The server's client counters.
    pub clients: Arc<ClientCounts>,
    /// Set to true to stop the server and the web page.
    stop: watch::Sender<bool>,
    /// The thread running the tokio runtime, until joined; it hands back
    /// the running service, whose pipeline is stopped last.
    runtime: Option<JoinHandle<Running>>,
}

impl Drop for LocalService {
    fn drop(&mut self) {
        let _ = self.stop.send(true);
        if let Some(t) = self.runtime.take() {
            if let Ok(running) = t.join() {
                running.stop(STOP_WAIT);
            }
        }
    }
}
