//! `fibregrasp serve`: the grasp-target service. Wires the configured frame
//! source, the pipeline and the TCP server; handles signals and systemd.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;

use fibregrasp::config::{Config, LogFormat, SourceKind};
use fibregrasp::live::{self, PictureSettings, Pictures, WebSettings};
use fibregrasp::notify::Notifier;
use fibregrasp::pipeline::{Calibration, Hub, HubSettings, Pipeline, PipelineSettings, Tracking};
use fibregrasp::server::{self, ServerSettings};
use fibregrasp::source::{replay::ReplaySource, sim::SimSource, FrameSource};

/// Arguments of `fibregrasp serve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The configuration file (without one: the simulated-camera demo on 127.0.0.1:7878).
    #[arg(long, short)]
    pub config: Option<PathBuf>,
    /// Listen on this address:port instead (`127.0.0.1:0` picks a free port).
    #[arg(long)]
    pub listen: Option<String>,
    /// Replay image files: a directory (played in name order) or files.
    #[arg(long, num_args = 1.., value_name = "PATH", conflicts_with = "sim")]
    pub replay: Vec<PathBuf>,
    /// Frame rate of the replay or simulated camera.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Play the replay once, then stop delivering frames (the service stays up).
    #[arg(long)]
    pub once: bool,
    /// Use the simulated camera.
    #[arg(long)]
    pub sim: bool,
    /// Serve the live view's web page on this address:port (enables `[web]`).
    #[arg(long, value_name = "ADDR")]
    pub web: Option<String>,
}

/// How long the service takes at most to stop after SIGINT / SIGTERM.
const STOP_BUDGET: Duration = Duration::from_millis(1900);

fn load_config(args: &Args) -> Result<Config, String> {
    let mut cfg = match &args.config {
        Some(path) => Config::load(path).map_err(|e| e.to_string())?,
        None => Config::default(),
    };
    if let Some(listen) = &args.listen {
        cfg.server.listen = listen.clone();
    }
    if args.sim {
        cfg.source.kind = SourceKind::Sim;
    }
    if !args.replay.is_empty() {
        cfg.source.kind = SourceKind::Replay;
        if args.replay.len() == 1 && args.replay[0].is_dir() {
            cfg.source.replay.dir = Some(args.replay[0].clone());
            cfg.source.replay.files.clear();
        } else {
            cfg.source.replay.files = args.replay.clone();
        }
    }
    if args.once {
        cfg.source.replay.once = true;
    }
    if let Some(web) = &args.web {
        cfg.web.enabled = true;
        cfg.web.listen = web.clone();
    }
    if let Some(fps) = args.fps {
        cfg.source.replay.fps = fps;
        cfg.source.sim.fps = fps;
    }
    cfg.validate("command line").map_err(|e| e.to_string())?;
    Ok(cfg)
}

/// Sets up `tracing`: `RUST_LOG` wins over `[log] level`.
fn init_logging(cfg: &Config) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(&cfg.log.level));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = match cfg.log.format {
        LogFormat::Json => builder.json().try_init(),
        LogFormat::Text => builder.try_init(),
    };
}

/// Opens the configured frame source.
fn open_source(cfg: &Config) -> anyhow::Result<Box<dyn FrameSource>> {
    Ok(match cfg.source.kind {
        SourceKind::Sim => {
            let s = &cfg.source.sim;
            Box::new(SimSource::new(s.spec.clone(), s.seed, s.fps))
        }
        SourceKind::Replay => {
            let r = &cfg.source.replay;
            let limits = cfg.image.clone();
            let source = if !r.files.is_empty() {
                ReplaySource::from_files(r.files.clone(), r.fps, r.once, limits)?
            } else {
                let dir = r.dir.as_ref().context("source.replay: no dir or files")?;
                ReplaySource::from_dir(dir, r.fps, r.once, limits)?
            };
            Box::new(source)
        }
        // The GigE Vision camera: opened (by address) on the acquisition
        // thread's first poll, from `[source.gige]`.
        #[cfg(feature = "gige")]
        SourceKind::Gige => Box::new(
            fibregrasp::source::gige::GigeSource::new(cfg.source.gige.clone())
                .map_err(|e| anyhow::anyhow!("source.gige.{}: {}", e.key, e.message))?,
        ),
        #[cfg(not(feature = "gige"))]
        SourceKind::Gige => anyhow::bail!(
            "source.kind = \"gige\": this build has no GigE Vision support (feature `gige`)"
        ),
    })
}

fn kind_name(kind: SourceKind) -> &'static str {
    match kind {
        SourceKind::Sim => "sim",
        SourceKind::Replay => "replay",
        SourceKind::Gige => "gige",
    }
}

/// Waits for SIGINT or SIGTERM.
async fn signalled() {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .expect("SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => tracing::info!("SIGINT: stopping"),
        _ = term.recv() => tracing::info!("SIGTERM: stopping"),
    }
}

/// The systemd `STATUS=` line.
fn status_line(hub: &Hub) -> String {
    let c = hub.counts();
    let state = serde_json::to_value(hub.source_state()).unwrap_or_default();
    format!(
        "source {}; {} frames analysed, {} dropped, {} skipped; {} clients",
        state["state"].as_str().unwrap_or("?"),
        c.analysed,
        c.dropped,
        c.skipped,
        hub.clients
            .connected
            .load(std::sync::atomic::Ordering::Relaxed)
    )
}

/// Feeds the systemd watchdog while both pipeline threads show life, and
/// keeps the STATUS line current. A hung analysis stops the pings, and
/// systemd restarts the service.
fn spawn_supervisor(hub: Arc<Hub>, notifier: Arc<Notifier>) {
    if !notifier.is_enabled() {
        return;
    }
    let watchdog = Notifier::watchdog_interval();
    let tick = watchdog
        .map(|w| (w / 3).min(Duration::from_secs(2)))
        .unwrap_or(Duration::from_secs(2));
    let _ = std::thread::Builder::new()
        .name("supervisor".into())
        .spawn(move || loop {
            std::thread::sleep(tick);
            let mut msg = format!("STATUS={}", status_line(&hub));
            if let Some(w) = watchdog {
                if hub.progress_age() < w / 2 {
                    msg.push_str("\nWATCHDOG=1");
                } else {
                    tracing::error!(
                        stalled_ms = hub.progress_age().as_millis() as u64,
                        "pipeline stalled; not feeding the watchdog"
                    );
                }
            }
            let _ = notifier.notify(&msg);
        });
}

/// Runs the subcommand; returns the exit code.
pub fn run(args: Args) -> anyhow::Result<i32> {
    let cfg = match load_config(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("fibregrasp: {e}");
            return Ok(2);
        }
    };
    init_logging(&cfg);
    let source = open_source(&cfg)?;
    let description = source.describe();
    tracing::info!(source = %description, "source open");
    let hub = Arc::new(Hub::new(HubSettings {
        source_kind: kind_name(cfg.source.kind).into(),
        source_description: description,
        params: cfg.analysis.clone(),
        allow_set_params: cfg.server.allow_set_params,
        subscriber_queue: cfg.server.subscriber_queue,
        stale_after: Duration::from_millis(cfg.pipeline.stale_after_ms),
        timing_window: cfg.pipeline.timing_window,
    }));
    // Every result gets track ids right after the analysis (`[tracking]`).
    // Stage moves may be announced in stage units through the calibration.
    let tracking =
        Tracking::with_calibration(cfg.tracking.clone(), Calibration::from(&cfg.calibration))
            .context("tracking parameters")?;
    hub.attach_tracking(tracking.clone());
    let pipeline = Pipeline::start(
        source,
        hub.clone(),
        PipelineSettings {
            channel_capacity: cfg.pipeline.channel_capacity,
            calibration: Calibration::from(&cfg.calibration),
            stages: vec![tracking.stage()],
            ..Default::default()
        },
    )
    .context("starting the pipeline threads")?;
    let notifier = Arc::new(Notifier::from_env().context("NOTIFY_SOCKET")?);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("server")
        .enable_all()
        .build()
        .context("starting the server runtime")?;
    let settings = ServerSettings::from(&cfg.server);
    let addr = cfg.server.listen_addr();
    let stopping_at = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("server.listen: cannot listen on {addr}"))?;
        let bound = listener.local_addr()?;
        tracing::info!(%bound, "listening");
        println!("listening on {bound}");
        let _ = notifier.notify(&format!("READY=1\nSTATUS=listening on {bound}"));
        spawn_supervisor(hub.clone(), notifier.clone());
        let pictures = Arc::new(Pictures::new(
            hub.clone(),
            PictureSettings {
                max_render_rate: cfg.web.max_render_rate,
            },
        ));
        let (web_stop, mut web_stopping) = tokio::sync::watch::channel(false);
        let web = if cfg.web.enabled {
            let addr = cfg.web.listen_addr();
            let listener = tokio::net::TcpListener::bind(addr)
                .await
                .with_context(|| format!("web.listen: cannot listen on {addr}"))?;
            let bound = listener.local_addr()?;
            tracing::info!(%bound, "live view");
            println!("live view on http://{bound}/");
            let web = WebSettings {
                max_viewers: cfg.web.max_viewers,
            };
            let stopped = async move {
                let _ = web_stopping.wait_for(|s| *s).await;
            };
            Some(tokio::spawn(live::serve(
                listener,
                pictures.clone(),
                web,
                stopped,
            )))
        } else {
            None
        };
        let stop_at = std::sync::Mutex::new(None);
        server::run_with_pictures(listener, pictures, settings, async {
            signalled().await;
            let _ = web_stop.send(true);
            *stop_at.lock().unwrap() = Some(Instant::now());
            let _ = notifier.notify("STOPPING=1");
            // Stop acquisition first; the worker finishes the frame in hand.
            pipeline.request_stop();
        })
        .await;
        let _ = web_stop.send(true);
        if let Some(web) = web {
            match tokio::time::timeout(Duration::from_millis(500), web).await {
                Ok(Ok(Err(e))) => tracing::error!(error = %e, "the web page failed"),
                Err(_) => tracing::warn!("the web page did not close in time"),
                _ => {}
            }
        }
        let at = stop_at.lock().unwrap().unwrap_or_else(Instant::now);
        anyhow::Ok(at)
    })?;
    runtime.shutdown_timeout(Duration::from_millis(100));
    let left = STOP_BUDGET.saturating_sub(stopping_at.elapsed());
    if !pipeline.stop(left) {
        tracing::warn!("the analysis did not finish its frame in time; exiting anyway");
    }
    tracing::info!("stopped");
    Ok(0)
}
