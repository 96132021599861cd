//! `fibregrasp annotate`: serves the annotation page for the images of a
//! directory until interrupted (Ctrl-C or SIGTERM).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;

use super::{CliResult, Failure};
use fibregrasp::annotate::{serve, AnnotateSettings, Workspace};
use fibregrasp::config;

/// Arguments of `fibregrasp annotate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory of images (PNG, TIFF, BMP, PGM/PNM, JPEG); each one's
    /// annotation is written beside it as NAME.annotation.json (the shared
    /// format's name); two images of one NAME are refused.
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Configuration whose `[analysis]` parameters make the suggestions
    /// (and whose `[image]` limits and `[web]` connection limits apply).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Address and port of the page: loopback unless deliberately opened.
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8090")]
    listen: SocketAddr,
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    let cfg = config::load(args.config.as_deref()).map_err(Failure::usage)?;
    let (workspace, skipped) = Workspace::open(&args.dir, cfg.analysis.clone(), cfg.image.clone())
        .map_err(Failure::usage)?;
    for why in &skipped {
        eprintln!("fibregrasp: left out: {why}");
    }
    if !args.listen.ip().is_loopback() {
        eprintln!(
            "fibregrasp: the annotation page listens on {}, reachable from other machines",
            args.listen
        );
    }
    let settings = AnnotateSettings {
        max_connections: cfg.web.max_connections,
        header_timeout: Duration::from_millis(cfg.web.header_timeout_ms),
        idle_timeout: Duration::from_secs(cfg.web.idle_timeout_s),
        token: cfg.server.token.clone(),
        allowed_hosts: cfg.web.allowed_hosts.clone(),
    };
    let images = workspace.images().len();
    let workspace = Arc::new(workspace);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the page's threads")?;
    let served = runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(args.listen)
            .await
            .with_context(|| format!("--listen {}", args.listen))
            .map_err(Failure::Usage)?;
        let local = listener.local_addr()?;
        println!(
            "annotating {images} images of {} at http://{local}/ (Ctrl-C to stop)",
            args.dir.display()
        );
        use std::io::Write as _;
        let _ = std::io::stdout().flush();
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
        let shutdown = async move {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
        };
        serve(listener, workspace, settings, shutdown).await?;
        Ok::<(), Failure>(())
    });
    // Work still running on a file (an analysis, a read) does not hold the
    // exit: no read blocks (only regular files are opened, never waiting),
    // and what it would give is no longer asked for.
    runtime.shutdown_timeout(SHUTDOWN_WAIT);
    served
}

/// How long the exit waits for work on files still running.
const SHUTDOWN_WAIT: Duration = Duration::from_millis(500);
