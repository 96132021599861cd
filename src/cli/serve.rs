//! `fibregrasp serve`: the grasp-target service. The parts are wired by
//! [`Service`] from the configuration; this adds what is the command's
//! own: the configured addresses, the descriptor limit, signals, systemd,
//! the stop budget and the exit status.
//!
//! Signals: SIGTERM and SIGINT stop the service (exit 0). SIGHUP is logged
//! and ignored: logs go to stderr (the journal under systemd), so there is
//! nothing to reopen, and a hang-up must not cut the bench's subscribers.
//! Any other end (the TCP server or the page ending on their own, a
//! pipeline thread dying) is a failure: an error line says why and the
//! exit status is 1, so that systemd's `Restart=on-failure` restarts it.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;

use tokio::signal::unix::{signal, Signal, SignalKind};

use fibregrasp::config::{self, Config, ConfigError, Flags, SourceKind};
use fibregrasp::fd_budget::{self, Budget};
use fibregrasp::hub::Hub;
use fibregrasp::notify::Notifier;
use fibregrasp::server::ClientCounts;
use fibregrasp::service::{server_runtime, ListenAddrs, Running, ServeEnd, Service, ServiceError};

use super::{CliResult, Failure};

/// Arguments of `fibregrasp serve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The configuration file (without one: the defaults, on 127.0.0.1:7878;
    /// a source must then be chosen with --sim or --replay).
    #[arg(long, short)]
    pub config: Option<PathBuf>,
    /// Listen on this address:port instead (`127.0.0.1:0` picks a free port).
    /// Only the TCP port: the page's address is --web-listen's, so a second
    /// instance on one machine needs both.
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
    /// Serve the live view's web page on this address:port instead of
    /// `[web] listen` (and enable it); `127.0.0.1:0` picks a free port.
    #[arg(long = "web-listen", visible_alias = "web", value_name = "ADDR")]
    pub web_listen: Option<String>,
}

/// How long the service takes at most to stop after SIGINT / SIGTERM.
const STOP_BUDGET: Duration = Duration::from_millis(1900);

/// How often the pipeline's threads are checked for an unexpected end.
const PIPELINE_CHECK: Duration = Duration::from_millis(250);

/// The configuration file (or the defaults) with the flags set over it,
/// validated once; and a source chosen, since the service serves nothing
/// without one.
fn load_config(args: &Args) -> Result<Config, ConfigError> {
    let cfg = config::load_with(args.config.as_deref(), |flags| set_flags(args, flags))?;
    // Never a source by default: see `SourceConfig::kind`.
    cfg.source_kind()?;
    Ok(cfg)
}

/// Sets what the flags say over the file's values.
fn set_flags(args: &Args, flags: &mut Flags<'_>) -> Result<(), ConfigError> {
    if let Some(listen) = &args.listen {
        flags.set("server.listen").server.listen = listen.clone();
    }
    if args.sim {
        flags.set("source.kind").source.kind = Some(SourceKind::Sim);
    }
    if let Some(missing) = args.replay.iter().find(|p| !p.exists()) {
        // Refused now rather than started to skip every frame.
        return Err(ConfigError::Invalid {
            path: "command line".into(),
            key: "--replay".into(),
            message: format!("{}: no such file or directory", missing.display()),
        });
    }
    if !args.replay.is_empty() {
        flags.set("source.kind").source.kind = Some(SourceKind::Replay);
        flags.set("source.replay.files");
        let replay = &mut flags.set("source.replay.dir").source.replay;
        if args.replay.len() == 1 && args.replay[0].is_dir() {
            replay.dir = Some(args.replay[0].clone());
            replay.files.clear();
        } else {
            replay.files = args.replay.clone();
        }
    }
    if args.once {
        flags.set("source.replay.once").source.replay.once = true;
    }
    if let Some(web) = &args.web_listen {
        let cfg = flags.set("web.listen");
        cfg.web.enabled = true;
        cfg.web.listen = web.clone();
    }
    if let Some(fps) = args.fps {
        // The flag's own name in the error: the user typed `--fps`, and it
        // sets only the chosen source's rate.
        fibregrasp::source::check_fps(fps).map_err(|e| ConfigError::Invalid {
            path: "command line".into(),
            key: "--fps".into(),
            message: e.message,
        })?;
        match flags.get().source.kind {
            Some(SourceKind::Sim) => flags.set("source.sim.fps").source.sim.fps = fps,
            Some(SourceKind::Replay) => flags.set("source.replay.fps").source.replay.fps = fps,
            _ => {
                return Err(ConfigError::Invalid {
                    path: "command line".into(),
                    key: "--fps".into(),
                    message: "sets the rate of --sim or --replay (or of a configured sim or \
                              replay source); the camera's rate is its own"
                        .into(),
                })
            }
        }
    }
    Ok(())
}

/// The signals the service handles, registered before it listens, so that
/// none arriving once the port is bound takes the default action.
struct Signals {
    /// SIGTERM: stop (systemd's `KillSignal`).
    term: Signal,
    /// SIGINT: stop (Ctrl-C).
    int: Signal,
    /// SIGHUP: logged and ignored.
    hup: Signal,
}

impl Signals {
    fn register() -> std::io::Result<Signals> {
        Ok(Signals {
            term: signal(SignalKind::terminate())?,
            int: signal(SignalKind::interrupt())?,
            hup: signal(SignalKind::hangup())?,
        })
    }
}

/// What made the service begin to stop.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Stop {
    /// A signal asking it to (its name).
    Signal(&'static str),
    /// A pipeline thread ended unexpectedly (why).
    Pipeline(String),
}

/// How the service ended, deciding its exit status.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Ending {
    /// Asked to stop (SIGTERM or SIGINT): exit 0.
    Requested,
    /// Anything else: an error line naming why, exit 1.
    Failed(String),
}

/// The exit decision: the service ends well only when a signal asked it to.
/// `stop` is what completed the shutdown future, if anything did; `served`
/// is how the server ended. A server that ended on its own is a failure
/// even if a signal came after; a replay that finished ends nothing (the
/// service stays up), so it never comes here.
fn ending(stop: Option<&Stop>, served: ServeEnd) -> Ending {
    match (served, stop) {
        (ServeEnd::Failed(why), _) => Ending::Failed(why),
        (ServeEnd::Requested, Some(Stop::Signal(_))) => Ending::Requested,
        (ServeEnd::Requested, Some(Stop::Pipeline(why))) => Ending::Failed(why.clone()),
        (ServeEnd::Requested, None) => {
            Ending::Failed("the server stopped without being asked to".into())
        }
    }
}

/// Waits for SIGINT or SIGTERM (logging and ignoring SIGHUP), or for a
/// pipeline thread to end unexpectedly.
async fn stop_wanted(signals: &mut Signals, running: &Running) -> Stop {
    let pipeline_failed = async {
        loop {
            if let Some(why) = running.pipeline_failure() {
                return why;
            }
            tokio::time::sleep(PIPELINE_CHECK).await;
        }
    };
    tokio::pin!(pipeline_failed);
    loop {
        tokio::select! {
            _ = signals.int.recv() => return Stop::Signal("SIGINT"),
            _ = signals.term.recv() => return Stop::Signal("SIGTERM"),
            _ = signals.hup.recv() => tracing::info!(
                "SIGHUP ignored: logs go to stderr, there is nothing to reopen \
                 (stop with SIGTERM)"
            ),
            why = &mut pipeline_failed => return Stop::Pipeline(why),
        }
    }
}

/// The systemd `STATUS=` line.
fn status_line(hub: &Hub, clients: &ClientCounts, budget: &Budget) -> String {
    let c = hub.counts();
    let state = serde_json::to_value(hub.source_state()).unwrap_or_default();
    format!(
        "source {}; {} frames analysed, {} dropped, {} skipped; {} of {} clients; \
         descriptor limit {}",
        state["state"].as_str().unwrap_or("?"),
        c.analysed,
        c.dropped,
        c.skipped,
        clients.connected.load(Ordering::Relaxed),
        budget.tcp,
        budget.limit,
    )
}

/// Feeds the systemd watchdog while both pipeline threads show life, and
/// keeps the STATUS line current. A hung analysis stops the pings, and
/// systemd restarts the service.
fn spawn_supervisor(
    hub: Arc<Hub>,
    clients: Arc<ClientCounts>,
    budget: Budget,
    notifier: Arc<Notifier>,
) {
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
            let mut msg = format!("STATUS={}", status_line(&hub, &clients, &budget));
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

/// The listeners, bound before the source is opened.
struct Listeners {
    /// The TCP server's.
    tcp: tokio::net::TcpListener,
    /// The page's, when it is enabled.
    web: Option<tokio::net::TcpListener>,
    /// `/metrics` alone, when `[metrics] listen` is set.
    metrics: Option<tokio::net::TcpListener>,
}

/// Binds every configured listener (on the runtime this is called in), each
/// error naming its key and address.
async fn bind(addrs: ListenAddrs) -> anyhow::Result<Listeners> {
    let tcp = tokio::net::TcpListener::bind(addrs.tcp)
        .await
        .with_context(|| format!("server.listen: cannot listen on {}", addrs.tcp))?;
    let web = match addrs.web {
        Some(addr) => Some(
            tokio::net::TcpListener::bind(addr)
                .await
                .with_context(|| format!("web.listen: cannot listen on {addr}"))?,
        ),
        None => None,
    };
    let metrics = match addrs.metrics {
        Some(addr) => Some(
            tokio::net::TcpListener::bind(addr)
                .await
                .with_context(|| format!("metrics.listen: cannot listen on {addr}"))?,
        ),
        None => None,
    };
    Ok(Listeners { tcp, web, metrics })
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    let cfg = load_config(&args).map_err(Failure::usage)?;
    super::logging::init(&cfg.log.level, cfg.log.format);
    let limit = fd_budget::raise_limit().context("reading the descriptor limit")?;
    let runtime = server_runtime().context("starting the server runtime")?;
    // Signals first, so that none arriving once a port is bound takes the
    // default action; then the ports, so that one in use fails now, before
    // the camera (or the replay's files) is touched.
    let (mut signals, listeners) = runtime.block_on(async {
        let signals = Signals::register().context("installing the signal handlers")?;
        anyhow::Ok((signals, bind(ListenAddrs::of(&cfg)).await?))
    })?;
    let service = Service::builder(&cfg)
        .descriptor_limit(limit)
        .build()
        .map_err(failure)?;
    let budget = service
        .descriptor_budget()
        .expect("sized to the descriptor limit");
    tracing::info!(
        source = %service.source_description(),
        descriptor_limit = budget.limit,
        max_clients = budget.tcp,
        "source open"
    );
    let running = service.start().map_err(failure)?;
    let notifier = Arc::new(Notifier::from_env().context("NOTIFY_SOCKET")?);
    let (stop, served, stopping_at) = runtime.block_on(async {
        let Listeners { tcp, web, metrics } = listeners;
        let bound = tcp.local_addr()?;
        tracing::info!(%bound, "listening");
        println!("listening on {bound}");
        let _ = notifier.notify(&format!("READY=1\nSTATUS=listening on {bound}"));
        spawn_supervisor(
            running.hub().clone(),
            running.clients().clone(),
            budget,
            notifier.clone(),
        );
        if let Some(web) = &web {
            let bound = web.local_addr()?;
            tracing::info!(%bound, "live view");
            println!("live view on http://{bound}/");
        }
        if let Some(metrics) = &metrics {
            let bound = metrics.local_addr()?;
            tracing::info!(%bound, "metrics");
            println!("metrics on http://{bound}/metrics");
        }
        let stop = std::sync::Mutex::new(None);
        let served = running
            .serve(tcp, web, metrics, async {
                let why = stop_wanted(&mut signals, &running).await;
                match &why {
                    Stop::Signal(name) => tracing::info!("{name}: stopping"),
                    Stop::Pipeline(why) => tracing::error!(%why, "stopping"),
                }
                *stop.lock().unwrap() = Some((why, Instant::now()));
                let _ = notifier.notify("STOPPING=1");
                // Stop acquisition first; the worker finishes the frame in hand.
                running.request_stop();
            })
            .await;
        let (stop, at) = match stop.into_inner().unwrap() {
            Some((why, at)) => (Some(why), at),
            None => (None, Instant::now()),
        };
        anyhow::Ok((stop, served, at))
    })?;
    runtime.shutdown_timeout(Duration::from_millis(100));
    let end = ending(stop.as_ref(), served);
    if let Ending::Failed(why) = &end {
        tracing::error!(%why, "the service cannot go on; exiting with an error");
        let _ = notifier.notify(&format!("STOPPING=1\nSTATUS=failed: {why}"));
    }
    let left = STOP_BUDGET.saturating_sub(stopping_at.elapsed());
    if !running.stop(left) {
        tracing::warn!("the analysis did not finish its frame in time; exiting anyway");
    }
    match end {
        Ending::Requested => {
            tracing::info!("stopped");
            Ok(())
        }
        Ending::Failed(why) => Err(Failure::Failed(anyhow::anyhow!("{why}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_signal_ends_the_service_well() {
        let term = Stop::Signal("SIGTERM");
        assert_eq!(ending(Some(&term), ServeEnd::Requested), Ending::Requested);
        let int = Stop::Signal("SIGINT");
        assert_eq!(ending(Some(&int), ServeEnd::Requested), Ending::Requested);
    }

    #[test]
    fn a_server_or_page_ending_on_its_own_is_a_failure_naming_why() {
        let accept = ServeEnd::Failed("the TCP server stopped accepting connections".into());
        assert_eq!(
            ending(None, accept.clone()),
            Ending::Failed("the TCP server stopped accepting connections".into())
        );
        // Even when a signal came while it was ending.
        let term = Stop::Signal("SIGTERM");
        assert!(matches!(ending(Some(&term), accept), Ending::Failed(_)));
        let page = ServeEnd::Failed("the web page failed: too many open files".into());
        assert_eq!(
            ending(None, page),
            Ending::Failed("the web page failed: too many open files".into())
        );
        let Ending::Failed(why) = ending(None, ServeEnd::Requested) else {
            panic!("a shutdown nobody asked for ended well");
        };
        assert!(why.contains("without being asked"), "{why}");
    }

    #[test]
    fn a_pipeline_thread_that_died_is_a_failure_naming_it() {
        let died = Stop::Pipeline("the analysis worker ended unexpectedly (it panicked)".into());
        assert_eq!(
            ending(Some(&died), ServeEnd::Requested),
            Ending::Failed("the analysis worker ended unexpectedly (it panicked)".into())
        );
    }
}
