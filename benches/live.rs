//! The live view under load: five pages watching a 9 fps stream of full-size
//! frames. Prints figures (not a pass/fail test): frames received, analysed
//! and dropped, and the CPU time of each of the service's threads read from
//! `/proc/self/task`, so that "the analysis keeps up with every frame" and
//! "the rest of the service stays within one core" can be read off.
//!
//! `cargo bench --bench live` (optionally `-- SECONDS VIEWERS FPS`).
//!
//! The frames are generated scenes of the camera's full size held in memory
//! and handed out at the frame rate, as the camera's driver hands out
//! buffers; the viewers behave like the page: they follow the event stream
//! and fetch the latest picture whenever a newer frame was announced and
//! their previous picture has arrived. Their own threads ("viewer") are
//! counted apart from the service's.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use fibregrasp::config::{PipelineConfig, RawConfig, SourceKind, WebConfig};
use fibregrasp::service::Service;
use fibregrasp::source::{Frame, FrameSource, Next, SourceState};
use fibregrasp::synth::SceneSpec;
use image::GrayImage;

/// Pre-rendered frames at a fixed rate, like a camera's buffers.
struct Camera {
    frames: Vec<GrayImage>,
    interval: Duration,
    due: Instant,
    seq: u64,
}

impl FrameSource for Camera {
    fn describe(&self) -> String {
        format!("{} generated full-size frames", self.frames.len())
    }
    fn next(&mut self) -> Next {
        let now = Instant::now();
        if self.due > now {
            std::thread::sleep(self.due - now);
        }
        self.due += self.interval;
        let seq = self.seq;
        self.seq += 1;
        Next::Frame(Frame {
            seq,
            captured: SystemTime::now(),
            image: self.frames[(seq as usize) % self.frames.len()].clone(),
        })
    }
    fn state(&self) -> SourceState {
        SourceState::Running
    }
}

/// CPU seconds per thread name, from `/proc/self/task/*/stat`.
fn cpu_by_thread() -> BTreeMap<String, f64> {
    let tick = 100.0; // USER_HZ on Linux
    let mut out = BTreeMap::new();
    for task in std::fs::read_dir("/proc/self/task").unwrap().flatten() {
        let Ok(stat) = std::fs::read_to_string(task.path().join("stat")) else {
            continue;
        };
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let name = stat[open + 1..close].to_string();
        let fields: Vec<&str> = stat[close + 2..].split(' ').collect();
        let (utime, stime): (f64, f64) = (fields[11].parse().unwrap(), fields[12].parse().unwrap());
        *out.entry(name).or_insert(0.0) += (utime + stime) / tick;
    }
    out
}

fn http_get(addr: SocketAddr, path: &str) -> Option<(u64, usize)> {
    let mut s = TcpStream::connect(addr).ok()?;
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).ok()?;
    let head = String::from_utf8_lossy(&raw[..raw.len().min(1024)]).to_string();
    let seq = head
        .lines()
        .find_map(|l| l.strip_prefix("x-frame-seq: "))?
        .trim()
        .parse()
        .ok()?;
    Some((seq, raw.len()))
}

/// A page: one thread follows the events, one fetches pictures.
fn viewer(addr: SocketAddr, stop: Arc<AtomicBool>, pictures: Arc<AtomicU64>) {
    let announced = Arc::new(AtomicU64::new(0));
    let a = announced.clone();
    let s2 = stop.clone();
    std::thread::Builder::new()
        .name("viewer".into())
        .spawn(move || {
            let mut s = TcpStream::connect(addr).unwrap();
            s.set_read_timeout(Some(Duration::from_millis(500)))
                .unwrap();
            write!(s, "GET /events HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
            let mut r = BufReader::new(s);
            let mut line = String::new();
            while !s2.load(Ordering::Relaxed) {
                line.clear();
                match r.read_line(&mut line) {
                    Ok(0) => break,
                    Ok(_) => {
                        if let Some(id) = line.strip_prefix("id: ") {
                            if let Ok(seq) = id.trim().parse::<u64>() {
                                a.store(seq + 1, Ordering::Relaxed);
                            }
                        }
                    }
                    Err(_) => continue,
                }
            }
        })
        .unwrap();
    std::thread::Builder::new()
        .name("viewer".into())
        .spawn(move || {
            let mut shown = 0;
            while !stop.load(Ordering::Relaxed) {
                if announced.load(Ordering::Relaxed) > shown {
                    if let Some((seq, _)) = http_get(addr, "/snapshot.png?scale=0.5") {
                        shown = seq + 1;
                        pictures.fetch_add(1, Ordering::Relaxed);
                    }
                } else {
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
        })
        .unwrap();
}

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let seconds = args.first().copied().unwrap_or(30.0);
    let viewers = args.get(1).copied().unwrap_or(5.0) as usize;
    let fps = args.get(2).copied().unwrap_or(9.0);

    let spec = SceneSpec::default();
    eprintln!("rendering scenes of {}x{} px ...", spec.width, spec.height);
    let frames: Vec<GrayImage> = (0..4)
        .map(|i| fibregrasp::synth::render(&spec, i).image)
        .collect();
    let camera = Camera {
        frames,
        interval: Duration::from_secs_f64(1.0 / fps),
        due: Instant::now(),
        seq: 0,
    };
    // The service as `serve` wires it, with the page on.
    let cfg = RawConfig {
        analysis: spec.oracle_params(),
        pipeline: PipelineConfig {
            timing_window: 100_000,
            ..PipelineConfig::default()
        },
        web: WebConfig {
            enabled: true,
            ..WebConfig::default()
        },
        ..RawConfig::default()
    };
    let service = Service::builder(&cfg.validate().unwrap())
        .source(SourceKind::Sim, Box::new(camera))
        .build()
        .unwrap()
        .start_local()
        .unwrap();
    let (hub, pictures) = (service.hub.clone(), service.pictures.clone());
    let addr = service.web_addr.unwrap();

    // Warm up: the first frames and the viewers' connections.
    let stop = Arc::new(AtomicBool::new(false));
    let fetched = Arc::new(AtomicU64::new(0));
    for _ in 0..viewers {
        viewer(addr, stop.clone(), fetched.clone());
    }
    std::thread::sleep(Duration::from_secs(3));

    let (c0, cpu0, r0, f0, t0) = (
        hub.counts(),
        cpu_by_thread(),
        pictures.renders(),
        fetched.load(Ordering::Relaxed),
        Instant::now(),
    );
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let (c1, cpu1, r1, f1) = (
        hub.counts(),
        cpu_by_thread(),
        pictures.renders(),
        fetched.load(Ordering::Relaxed),
    );
    let wall = t0.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);

    let mut per: BTreeMap<String, f64> = BTreeMap::new();
    for (name, s) in &cpu1 {
        let d = s - cpu0.get(name).copied().unwrap_or(0.0);
        *per.entry(name.clone()).or_insert(0.0) += d;
    }
    let share = |n: &str| per.get(n).copied().unwrap_or(0.0) / wall * 100.0;
    let analysis = share("analysis");
    let viewer_cpu = share("viewer");
    let total: f64 = per.values().sum::<f64>() / wall * 100.0;
    let rest = total - analysis - viewer_cpu;
    let received = c1.received - c0.received;
    let analysed = c1.analysed - c0.analysed;
    let p = hub.analysis_percentiles();
    println!(
        "live view under load: {viewers} viewers, {fps} fps of {}x{} px frames, {wall:.1} s",
        spec.width, spec.height
    );
    println!(
        "  frames received {received}, analysed {analysed}, dropped {}, failed {}",
        c1.dropped - c0.dropped,
        c1.failed - c0.failed
    );
    println!(
        "  analysis p50 {:.1} ms, p99 {:.1} ms",
        p.p50.unwrap_or(0.0),
        p.p99.unwrap_or(0.0)
    );
    println!(
        "  pictures rendered {} ({:.1}/s), fetched by viewers {} ({:.1}/s)",
        r1 - r0,
        (r1 - r0) as f64 / wall,
        f1 - f0,
        (f1 - f0) as f64 / wall
    );
    println!("  CPU (% of one core): analysis {analysis:.0}, rest of the service {rest:.0}, viewers {viewer_cpu:.0}");
    for (name, s) in &per {
        println!("    thread {name:<16} {:>5.1} %", s / wall * 100.0);
    }

    drop(service);
}
