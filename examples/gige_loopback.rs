//! Benchmark of the `gige` source: full Manta frames (2452×2056 Mono8) at
//! 9 fps from Aravis' GigE Vision simulator on 127.0.0.1, over real GVCP and
//! GVSP. Prints frames received per second, damaged frames, and the CPU
//! share of the acquisition thread and of the other threads of the process
//! (from /proc/self/task/<tid>/stat).
//!
//! ```sh
//! cargo run --profile test --example gige_loopback -- --seconds 300
//! ```
//!
//! Add `--analyze` to run the analysis on every frame on a worker thread
//! behind a bounded channel, as the service does, and count the frames it
//! could not keep up with.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use crossbeam_channel::{bounded, TrySendError};
use fibregrasp::source::gige::loopback::{self, LoopbackCamera};
use fibregrasp::source::gige::GigeSource;
use fibregrasp::source::gige_config::GigeConfig;
use fibregrasp::source::{FrameSource, Next};
use image::GrayImage;

/// /proc reports CPU times in USER_HZ, 100 on Linux.
const USER_HZ: f64 = 100.0;

struct Opts {
    seconds: u64,
    fps: f64,
    width: u32,
    height: u32,
    packet_size: u32,
    socket_buffer: Option<u32>,
    analyze: bool,
}

fn opts() -> Result<Opts, String> {
    let mut o = Opts {
        seconds: 60,
        fps: 9.0,
        width: 2452,
        height: 2056,
        packet_size: 8192,
        socket_buffer: None,
        analyze: false,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--seconds" => o.seconds = value()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            "--fps" => o.fps = value()?.parse().map_err(|e| format!("--fps: {e}"))?,
            "--width" => o.width = value()?.parse().map_err(|e| format!("--width: {e}"))?,
            "--height" => o.height = value()?.parse().map_err(|e| format!("--height: {e}"))?,
            "--packet-size" => {
                o.packet_size = value()?
                    .parse()
                    .map_err(|e| format!("--packet-size: {e}"))?
            }
            "--socket-buffer" => {
                o.socket_buffer = Some(
                    value()?
                        .parse()
                        .map_err(|e| format!("--socket-buffer: {e}"))?,
                )
            }
            "--analyze" => o.analyze = true,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(o)
}

/// Thread id → (name, utime + stime in seconds).
type ThreadTimes = BTreeMap<u32, (String, f64)>;

/// (utime + stime) in seconds and the name of every thread of this process.
fn thread_times() -> ThreadTimes {
    let mut out = BTreeMap::new();
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return out;
    };
    for e in dir.flatten() {
        let Ok(tid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if let Some(t) = cpu_seconds(tid) {
            out.insert(tid, t);
        }
    }
    out
}

fn cpu_seconds(tid: u32) -> Option<(String, f64)> {
    let stat = std::fs::read_to_string(format!("/proc/self/task/{tid}/stat")).ok()?;
    // The name is in parentheses and may contain spaces.
    let (open, close) = (stat.find('(')?, stat.rfind(')')?);
    let name = stat[open + 1..close].to_string();
    let fields: Vec<&str> = stat[close + 2..].split(' ').collect();
    // Fields 14 and 15 of stat (utime, stime) are 11 and 12 after the name.
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((name, (utime + stime) / USER_HZ))
}

/// The kernel's count of UDP datagrams dropped because a socket's receive
/// buffer was full (system-wide, from /proc/net/snmp).
fn udp_rcvbuf_errors() -> Option<u64> {
    let snmp = std::fs::read_to_string("/proc/net/snmp").ok()?;
    let mut udp = snmp.lines().filter(|l| l.starts_with("Udp:"));
    let (names, values) = (udp.next()?, udp.next()?);
    let i = names.split_whitespace().position(|n| n == "RcvbufErrors")?;
    values.split_whitespace().nth(i)?.parse().ok()
}

fn own_tid() -> u32 {
    std::fs::read_link("/proc/thread-self")
        .ok()
        .and_then(|p| p.file_name()?.to_str()?.parse().ok())
        .unwrap_or(0)
}

/// Synthetic fibre scenes of the bench's kind (with ground truth we ignore).
fn scenes(n: u64, w: u32, h: u32) -> Vec<GrayImage> {
    let spec = fibregrasp::synth::SceneSpec {
        width: w,
        height: h,
        ..Default::default()
    };
    (0..n)
        .map(|seed| fibregrasp::synth::render(&spec, seed).image)
        .collect()
}

fn main() {
    let o = match opts() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("gige_loopback: {e}");
            std::process::exit(2);
        }
    };
    let scenes = scenes(3, o.width, o.height);
    let camera = match LoopbackCamera::start("FG-BENCH", scenes.clone()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("gige_loopback: {e}");
            std::process::exit(1);
        }
    };
    let cfg = GigeConfig {
        width: Some(o.width),
        height: Some(o.height),
        frame_rate_hz: Some(o.fps),
        packet_size: Some(o.packet_size),
        socket_buffer_bytes: o.socket_buffer,
        ..GigeConfig::at_address(loopback::ADDRESS)
    };
    let rmem_max = std::fs::read_to_string("/proc/sys/net/core/rmem_max").unwrap_or_default();
    println!(
        "gige_loopback: {}×{} Mono8 at {} fps for {} s, packet size {}, socket buffer {} (net.core.rmem_max {}), {} cores",
        o.width,
        o.height,
        o.fps,
        o.seconds,
        o.packet_size,
        o.socket_buffer
            .map(|b| b.to_string())
            .unwrap_or_else(|| format!("2 frames = {}", 2 * o.width * o.height)),
        rmem_max.trim(),
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0),
    );

    let rcvbuf0 = udp_rcvbuf_errors();
    let (tx, rx) = bounded::<fibregrasp::source::Frame>(2);
    let (tid_tx, tid_rx) = bounded(1);
    let run_for = Duration::from_secs(o.seconds);
    let acquisition = std::thread::Builder::new()
        .name("acquisition".into())
        .spawn(move || {
            tid_tx.send(own_tid()).ok();
            let mut source = GigeSource::new(cfg).expect("valid configuration");
            let mut first: Option<(Instant, ThreadTimes)> = None;
            let mut frames = 0u64;
            let mut dropped = 0u64;
            let mut last_report = Instant::now();
            loop {
                if let Next::Frame(f) = source.next() {
                    // Measure from the first frame: opening is not streaming.
                    let (t0, _) = first.get_or_insert_with(|| (Instant::now(), thread_times()));
                    let t0 = *t0;
                    frames += 1;
                    if let Err(TrySendError::Full(_)) = tx.try_send(f) {
                        dropped += 1;
                    }
                    if t0.elapsed() >= run_for {
                        // Read before the source (and its stream thread) goes.
                        let after = thread_times();
                        let secs = t0.elapsed().as_secs_f64();
                        let before = first.take().map(|f| f.1).unwrap_or_default();
                        return (frames, secs, dropped, source.stats(), before, after);
                    }
                }
                if last_report.elapsed() > Duration::from_secs(30) {
                    last_report = Instant::now();
                    eprintln!("  … {frames} frames, {}", source.stats());
                }
            }
        })
        .expect("thread");
    let acq_tid = tid_rx.recv().unwrap_or(0);
    let analyze = o.analyze;
    let checker = std::thread::Builder::new()
        .name("analysis".into())
        .spawn(move || {
            let params = fibregrasp::analysis::params::AnalysisParams::default();
            let (mut checked, mut mismatched) = (0u64, 0u64);
            for f in rx {
                checked += 1;
                if !scenes.iter().any(|s| s.as_raw() == f.image.as_raw()) {
                    mismatched += 1;
                }
                if analyze {
                    let _ = fibregrasp::analysis::analyze(&f.image, &params);
                }
            }
            (checked, mismatched)
        })
        .expect("thread");

    let (frames, secs, dropped, stats, before, after) =
        acquisition.join().expect("acquisition thread");
    let wall = secs;
    let (checked, mismatched) = checker.join().expect("checker thread");

    let failed = stats["failed_total"].as_u64().unwrap_or(0);
    println!(
        "frames received: {frames} in {secs:.1} s = {:.3} fps (camera sent {})",
        frames as f64 / secs,
        camera.frames_sent()
    );
    println!(
        "damaged frames: {failed} ({}), underruns: {}, missing packets: {}, resent: {}",
        stats["failed"],
        stats["stream"]["underruns"],
        stats["stream"]["missing_packets"],
        stats["stream"]["resent_packets"]
    );
    if let (Some(a), Some(b)) = (rcvbuf0, udp_rcvbuf_errors()) {
        println!(
            "UDP datagrams dropped by full receive buffers (whole machine): {}",
            b - a
        );
    }
    println!(
        "frames checked byte-identical: {checked}, mismatched: {mismatched}, not taken by the {} worker: {dropped}",
        if o.analyze { "analysis" } else { "checking" }
    );
    println!("CPU share of one core over {wall:.1} s, by thread:");
    for (tid, (name, t1)) in &after {
        let t0 = before.get(tid).map(|b| b.1).unwrap_or(0.0);
        let share = 100.0 * (t1 - t0) / wall;
        if share >= 0.05 || *tid == acq_tid {
            let mark = if *tid == acq_tid {
                "  <- acquisition thread"
            } else {
                ""
            };
            println!("  {name:<16} {share:6.2} %{mark}");
        }
    }
    let total: f64 = after
        .iter()
        .map(|(tid, (_, t1))| t1 - before.get(tid).map(|b| b.1).unwrap_or(0.0))
        .sum();
    println!("  process total    {:6.2} %", 100.0 * total / wall);
}
