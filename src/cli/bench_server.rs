//! `fibregrasp bench-server`: measures the service and prints figures.
//!
//! Everything runs in this process on 127.0.0.1: a replay source of generated
//! full-size scenes through the real pipeline and analysis, the real server,
//! and clients on their own threads. Figures, not pass/fail: the machine may be
//! shared and noisy, so run it on an idle machine and quote medians.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;

use fibregrasp::config::{PipelineConfig, RawConfig, ServerConfig, SourceKind};
use fibregrasp::hub::TimingWindow;
use fibregrasp::imageio::ImageLimits;
use fibregrasp::protocol::client::Client;
use fibregrasp::service::{LocalService, Service};
use fibregrasp::source::replay::ReplaySource;
use fibregrasp::synth::{self, SceneSpec};

use super::{CliResult, Failure};

/// Arguments of `fibregrasp bench-server`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Distinct scenes replayed (generated, full size unless --width/--height).
    #[arg(long, default_value_t = 9)]
    pub scenes: u64,
    /// Scene width (px).
    #[arg(long, default_value_t = 2452)]
    pub width: u32,
    /// Scene height (px).
    #[arg(long, default_value_t = 2056)]
    pub height: u32,
    /// Replay frame rate.
    #[arg(long, default_value_t = 9.0)]
    pub fps: f64,
    /// Seconds of the latency run.
    #[arg(long, default_value_t = 30)]
    pub latency_s: u64,
    /// Clients of the `latest` throughput run.
    #[arg(long, default_value_t = 50)]
    pub clients: usize,
    /// Seconds of the throughput run.
    #[arg(long, default_value_t = 10)]
    pub throughput_s: u64,
    /// Subscribers of the fan-out run.
    #[arg(long, default_value_t = 200)]
    pub subscribers: usize,
    /// Seconds of the fan-out run.
    #[arg(long, default_value_t = 15)]
    pub subscribe_s: u64,
    /// Frames received by the memory run (the replay runs as fast as it can).
    #[arg(long, default_value_t = 10_000)]
    pub rss_frames: u64,
    /// Run only these parts (latency, latest, subscribers, rss); default all.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Instead, load the service already running at this address: --clients
    /// asking `latest` and --subscribers subscribed, for --seconds.
    #[arg(long)]
    pub addr: Option<std::net::SocketAddr>,
    /// Seconds of the run against --addr.
    #[arg(long, default_value_t = 10.0, requires = "addr")]
    pub seconds: f64,
    /// The token of the service at --addr, if it has one.
    #[arg(long, requires = "addr")]
    pub token: Option<String>,
    /// Print the figures of the run against --addr as one JSON object.
    #[arg(long, requires = "addr")]
    pub json: bool,
}

/// A scratch directory for the generated scenes, removed when done.
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn new() -> anyhow::Result<Scratch> {
        let p = std::env::temp_dir().join(format!("fibregrasp-bench-{}", std::process::id()));
        std::fs::create_dir_all(&p).with_context(|| format!("creating {}", p.display()))?;
        Ok(Scratch(p))
    }
    fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The resident set size of this process (kB), from /proc.
fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// The service on 127.0.0.1 as `serve` wires it (tracked, the default
/// configuration): a replay of `files` at `fps`, with the `[server]`
/// section `server_cfg`, and timing percentiles over the whole run.
fn start_service(
    files: Vec<std::path::PathBuf>,
    fps: f64,
    server_cfg: ServerConfig,
) -> anyhow::Result<LocalService> {
    let source = ReplaySource::from_files(files, fps, false, ImageLimits::default())?;
    let cfg = RawConfig {
        server: server_cfg,
        pipeline: PipelineConfig {
            timing_window: 100_000,
            ..PipelineConfig::default()
        },
        ..RawConfig::default()
    }
    .validate()?;
    Ok(Service::builder(&cfg)
        .source(SourceKind::Replay, Box::new(source))
        .build()?
        .start_local()?)
}

fn wait_analysed(svc: &LocalService, n: u64) {
    while svc.hub.counts().analysed < n {
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The request of a subscription.
fn subscribe_request() -> serde_json::Value {
    serde_json::json!({"cmd": "subscribe"})
}

fn pct(w: &TimingWindow) -> String {
    let p = w.percentiles();
    format!(
        "p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms (n = {})",
        p.p50.unwrap_or(f64::NAN),
        p.p99.unwrap_or(f64::NAN),
        p.max.unwrap_or(f64::NAN),
        p.samples
    )
}

fn wants(args: &Args, part: &str) -> bool {
    args.only.is_empty() || args.only.iter().any(|p| p == part)
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    if let Some(addr) = args.addr {
        return super::bench_remote::run(super::bench_remote::Remote {
            addr,
            latest: args.clients,
            subscribe: args.subscribers,
            seconds: args.seconds,
            token: args.token,
            json: args.json,
        });
    }
    let dir = Scratch::new()?;
    let spec = SceneSpec {
        width: args.width,
        height: args.height,
        ..SceneSpec::default()
    };
    spec.validate().map_err(Failure::usage)?;
    let files: Vec<_> = (0..args.scenes)
        .map(|i| {
            let p = dir.path().join(format!("scene{i:04}.png"));
            synth::render(&spec, i).image.save(&p).map(|_| p)
        })
        .collect::<Result<_, _>>()?;
    println!(
        "bench-server: {} scenes of {}x{} px, {} cores",
        files.len(),
        args.width,
        args.height,
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );

    if wants(&args, "latency") {
        let svc = start_service(files.clone(), args.fps, ServerConfig::default())?;
        wait_analysed(&svc, 2);
        let mut results = Client::connect(svc.addr)?.subscribe(&subscribe_request())?;
        // The acknowledgement.
        results.client().read()?;
        let (mut latency, mut analysis, mut overhead) = (
            TimingWindow::new(1 << 20),
            TimingWindow::new(1 << 20),
            TimingWindow::new(1 << 20),
        );
        let mut bytes = 0usize;
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(args.latency_s) {
            let answer = results.client().read()?;
            bytes = answer.line.len();
            let f = &answer.doc["frame"];
            let (l, a) = (
                f["latency_ms"].as_f64().unwrap_or(0.0),
                f["analysis_ms"].as_f64().unwrap_or(0.0),
            );
            latency.push(l);
            analysis.push(a);
            overhead.push(l - a);
        }
        let c = svc.hub.counts();
        println!(
            "\n[latency] replay at {} fps for {} s:",
            args.fps, args.latency_s
        );
        println!("  analysis time           {}", pct(&analysis));
        println!("  capture -> result       {}", pct(&latency));
        println!("  (capture -> result) - analysis: {}", pct(&overhead));
        println!(
            "  frames: received {}, analysed {}, dropped {}; result line {} kB",
            c.received,
            c.analysed,
            c.dropped,
            bytes / 1024
        );
    }

    if wants(&args, "latest") {
        let svc = start_service(
            files.clone(),
            args.fps,
            ServerConfig {
                max_clients: args.clients + 8,
                ..ServerConfig::default()
            },
        )?;
        wait_analysed(&svc, 1);
        for graspable_only in [false, true] {
            let count = Arc::new(AtomicU64::new(0));
            let bytes = Arc::new(AtomicU64::new(0));
            let go = Arc::new(AtomicBool::new(true));
            let request = if graspable_only {
                "{\"cmd\":\"latest\",\"graspable_only\":true}\n"
            } else {
                "{\"cmd\":\"latest\"}\n"
            };
            let threads: Vec<_> = (0..args.clients)
                .map(|_| {
                    let (count, bytes, go) = (count.clone(), bytes.clone(), go.clone());
                    let addr = svc.addr;
                    std::thread::spawn(move || -> anyhow::Result<()> {
                        let mut c = Client::connect(addr)?;
                        // Bytes, not a String: the clients share the machine
                        // with the server, so they do no more than count
                        // lines (no UTF-8 check, no parse).
                        let mut line = Vec::with_capacity(128 * 1024);
                        while go.load(Ordering::Relaxed) {
                            c.send_raw(request.as_bytes())?;
                            c.read_raw(&mut line)?;
                            anyhow::ensure!(
                                line.starts_with(b"{\"ok\":true") && line.ends_with(b"\n"),
                                "error: {}",
                                String::from_utf8_lossy(&line)
                            );
                            count.fetch_add(1, Ordering::Relaxed);
                            bytes.fetch_add(line.len() as u64, Ordering::Relaxed);
                        }
                        Ok(())
                    })
                })
                .collect();
            let start = Instant::now();
            std::thread::sleep(Duration::from_secs(args.throughput_s));
            go.store(false, Ordering::Relaxed);
            for t in threads {
                t.join().expect("client thread")?;
            }
            let secs = start.elapsed().as_secs_f64();
            let n = count.load(Ordering::Relaxed);
            println!(
                "\n[latest{}] {} clients for {:.1} s: {:.0} requests/s, {:.0} MB/s, {:.1} kB per response",
                if graspable_only { " graspable_only" } else { "" },
                args.clients,
                secs,
                n as f64 / secs,
                bytes.load(Ordering::Relaxed) as f64 / secs / 1e6,
                bytes.load(Ordering::Relaxed) as f64 / n.max(1) as f64 / 1024.0
            );
        }
    }

    if wants(&args, "subscribers") {
        let svc = start_service(
            files.clone(),
            args.fps,
            ServerConfig {
                max_clients: args.subscribers + 8,
                ..ServerConfig::default()
            },
        )?;
        wait_analysed(&svc, 1);
        let go = Arc::new(AtomicBool::new(true));
        let threads: Vec<_> = (0..args.subscribers)
            .map(|_| {
                let go = go.clone();
                let addr = svc.addr;
                std::thread::Builder::new()
                    .stack_size(256 * 1024)
                    .spawn(move || -> anyhow::Result<(u64, u64, u64)> {
                        let mut c = Client::connect(addr)?;
                        c.set_read_timeout(Some(Duration::from_millis(500)))?;
                        c.send(&subscribe_request())?;
                        let mut bytes = Vec::with_capacity(128 * 1024);
                        let (mut results, mut skipped, mut gaps) = (0u64, 0u64, 0u64);
                        let mut last_seq: Option<u64> = None;
                        while go.load(Ordering::Relaxed) {
                            match c.read_raw(&mut bytes) {
                                Ok(false) => break,
                                Ok(true) => {}
                                Err(_) => continue,
                            }
                            let line = String::from_utf8_lossy(&bytes);
                            // Only the head of the line is looked at: a client that keeps up.
                            if let Some(i) = line.find("\"skipped\":") {
                                let n: String = line[i + 10..]
                                    .chars()
                                    .take_while(|c| c.is_ascii_digit())
                                    .collect();
                                skipped += n.parse::<u64>().unwrap_or(0);
                            }
                            if let Some(i) = line.find("\"frame\":{\"seq\":") {
                                let n: String = line[i + 15..]
                                    .chars()
                                    .take_while(|c| c.is_ascii_digit())
                                    .collect();
                                let seq: u64 = n.parse().unwrap_or(0);
                                if let Some(prev) = last_seq {
                                    gaps += seq.saturating_sub(prev + 1);
                                }
                                last_seq = Some(seq);
                                results += 1;
                            }
                        }
                        Ok((results, skipped, gaps))
                    })
                    .expect("thread")
            })
            .collect();
        std::thread::sleep(Duration::from_secs(args.subscribe_s));
        go.store(false, Ordering::Relaxed);
        let mut per: Vec<(u64, u64, u64)> = Vec::new();
        for t in threads {
            per.push(t.join().expect("subscriber thread")?);
        }
        let c = svc.hub.counts();
        let results: Vec<u64> = per.iter().map(|p| p.0).collect();
        println!(
            "\n[subscribers] {} subscribers for {} s: results each min {} max {}; \
             subscribers that skipped: {}; frames dropped by the pipeline: {} (of {} received)",
            args.subscribers,
            args.subscribe_s,
            results.iter().min().unwrap_or(&0),
            results.iter().max().unwrap_or(&0),
            per.iter().filter(|p| p.1 > 0).count(),
            c.dropped,
            c.received
        );
        println!(
            "  seq gaps seen by subscribers (pipeline drops included): {}",
            per.iter().map(|p| p.2).sum::<u64>()
        );
    }

    if wants(&args, "rss") {
        let svc = start_service(files.clone(), 1000.0, ServerConfig::default())?;
        let mut results = Client::connect(svc.addr)?.subscribe(&subscribe_request())?;
        let reader = std::thread::spawn(move || {
            let mut line = Vec::new();
            while results.client().read_raw(&mut line).unwrap_or(false) {}
        });
        println!("\n[rss] replay as fast as it goes, one subscriber:");
        let step = (args.rss_frames / 10).max(1);
        let mut next = step;
        let start = Instant::now();
        while next <= args.rss_frames {
            let c = svc.hub.counts();
            if c.received >= next {
                println!(
                    "  {:>6} frames received, {:>5} analysed: RSS {:.1} MB ({:.0} s)",
                    c.received,
                    c.analysed,
                    rss_kb() as f64 / 1024.0,
                    start.elapsed().as_secs_f64()
                );
                next += step;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        drop(svc);
        let _ = reader.join();
    }
    Ok(())
}
