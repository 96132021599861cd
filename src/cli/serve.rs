//! `fibregrasp serve`: the grasp-target service. The parts are wired by
//! [`Service`] from the configuration; this adds what is the command's
//! own: the configured addresses, signals, systemd and the stop budget.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;

use fibregrasp::config::{Config, ConfigError, LogFormat, SourceKind};
use fibregrasp::hub::Hub;
use fibregrasp::notify::Notifier;
use fibregrasp::server::ClientCounts;
use fibregrasp::service::{server_runtime, Service, ServiceError};

use super::{CliResult, Failure};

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

fn load_config(args: &Args) -> Result<Config, ConfigError> {
    let mut cfg = match &args.config {
        Some(path) => Config::load(path)?,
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
    cfg.validate("command line")?;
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
fn status_line(hub: &Hub, clients: &ClientCounts) -> String {
    let c = hub.counts();
    let state = serde_json::to_value(hub.source_state()).unwrap_or_default();
    format!(
        "source {}; {} frames analysed, {} dropped, {} skipped; {} clients",
        state["state"].as_str().unwrap_or("?"),
        c.analysed,
        c.dropped,
        c.skipped,
        clients.connected.load(Ordering::Relaxed)
    )
}

/// Feeds the systemd watchdog while both pipeline threads show life, and
/// keeps the STATUS line current. A hung analysis stops the pings, and
/// systemd restarts the service.
fn spawn_supervisor(hub: Arc<Hub>, clients: Arc<ClientCounts>, notifier: Arc<Notifier>) {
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
            let mut msg = format!("STATUS={}", status_line(&hub, &clients));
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

/// The service's own errors: a bad configuration is the user's to fix (exit 2).
fn failure(e: ServiceError) -> Failure {
    if e.is_config() {
        Failure::Usage(e.into())
    } else {
        Failure::Failed(e.into())
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    let cfg = load_config(&args).map_err(Failure::usage)?;
    init_logging(&cfg);
    let service = Service::new(&cfg).map_err(failure)?;
    tracing::info!(source = %service.source_description(), "source open");
    let (addr, web_addr) = (service.listen_addr(), service.web_listen_addr());
    let running = service.start().map_err(failure)?;
    let notifier = Arc::new(Notifier::from_env().context("NOTIFY_SOCKET")?);
    let runtime = server_runtime().context("starting the server runtime")?;
    let stopping_at = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("server.listen: cannot listen on {addr}"))?;
        let bound = listener.local_addr()?;
        tracing::info!(%bound, "listening");
        println!("listening on {bound}");
        let _ = notifier.notify(&format!("READY=1\nSTATUS=listening on {bound}"));
        spawn_supervisor(
            running.hub().clone(),
            running.clients().clone(),
            notifier.clone(),
        );
        let web = match web_addr {
            Some(addr) => {
                let listener = tokio::net::TcpListener::bind(addr)
                    .await
                    .with_context(|| format!("web.listen: cannot listen on {addr}"))?;
                let bound = listener.local_addr()?;
                tracing::info!(%bound, "live view");
                println!("live view on http://{bound}/");
                Some(listener)
            }
            None => None,
        };
        let stop_at = std::sync::Mutex::new(None);
        running
            .serve(listener, web, async {
                signalled().await;
                *stop_at.lock().unwrap() = Some(Instant::now());
                let _ = notifier.notify("STOPPING=1");
                // Stop acquisition first; the worker finishes the frame in hand.
                running.request_stop();
            })
            .await;
        let at = stop_at.lock().unwrap().unwrap_or_else(Instant::now);
        anyhow::Ok(at)
    })?;
    runtime.shutdown_timeout(Duration::from_millis(100));
    let left = STOP_BUDGET.saturating_sub(stopping_at.elapsed());
    if !running.stop(left) {
        tracing::warn!("the analysis did not finish its frame in time; exiting anyway");
    }
    tracing::info!("stopped");
    Ok(())
}
