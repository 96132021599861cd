//! Pictures under attack: cheap requests for expensive work (a one-pixel
//! crop enlarged four times), pipelined and concurrent floods of pictures
//! from one client, pictures beyond the queue's bounds, and highlights of
//! objects the frame does not have — over TCP `snapshot` and
//! `GET /snapshot.png`, against the real pipeline and server.

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use fibregrasp::config::{PipelineConfig, RawConfig, SourceKind, WebConfig};
use fibregrasp::imageio::ImageLimits;
use fibregrasp::params::AnalysisParams;
use fibregrasp::pictures::{MAX_WAITING, MAX_WAITING_PER_CLIENT};
use fibregrasp::service::{LocalService, Service};
use fibregrasp::source::replay::ReplaySource;
use serde_json::{json, Value};

use crate::helpers::{code, Client, Serve};
use crate::live::{http_get, Scenes};

/// One replayed frame served with the page, pictures capped at `rate` a second.
struct Pictured {
    service: LocalService,
    web: SocketAddr,
    /// The frame's size.
    size: (u32, u32),
    _dir: tempfile::TempDir,
}

impl Pictured {
    fn start(width: u32, height: u32, rate: f64) -> Pictured {
        let dir = tempfile::tempdir().unwrap();
        let scenes = Scenes::write(dir.path(), 1, width, height);
        let service = start(scenes.files.clone(), scenes.params.clone(), rate);
        let deadline = Instant::now() + Duration::from_secs(60);
        while service.hub.latest().is_none() {
            assert!(Instant::now() < deadline, "no frame analysed");
            std::thread::sleep(Duration::from_millis(10));
        }
        Pictured {
            web: service.web_addr.unwrap(),
            service,
            size: (width, height),
            _dir: dir,
        }
    }

    /// A snapshot request for a picture of nearly the whole frame that no
    /// other request `n` shares (so it is drawn, not found in the cache).
    fn big(&self, n: u32) -> Value {
        let (w, h) = self.size;
        json!({"cmd": "snapshot", "crop": [n % 64, n / 64, w - 64, h - 64]})
    }

    /// The same as a page's address.
    fn big_path(&self, n: u32) -> String {
        let (w, h) = self.size;
        format!(
            "/snapshot.png?crop={},{},{},{}",
            n % 64,
            n / 64,
            w - 64,
            h - 64
        )
    }
}

fn start(files: Vec<PathBuf>, params: AnalysisParams, rate: f64) -> LocalService {
    let source = ReplaySource::from_files(files, 5.0, true, ImageLimits::default()).unwrap();
    let cfg = RawConfig {
        analysis: params,
        pipeline: PipelineConfig {
            stale_after_ms: 60_000,
            ..PipelineConfig::default()
        },
        web: WebConfig {
            enabled: true,
            max_render_rate: rate,
            ..WebConfig::default()
        },
        ..RawConfig::default()
    };
    Service::builder(&cfg.validate().unwrap())
        .source(SourceKind::Replay, Box::new(source))
        .without_tracking()
        .build()
        .unwrap()
        .start_local()
        .unwrap()
}

/// The time one answer to `request` takes on a fresh connection.
fn timed(addr: SocketAddr, request: &Value) -> (Duration, Value) {
    let mut c = Client::connect(addr);
    let t = Instant::now();
    let v = c.ask(request.clone());
    (t.elapsed(), v)
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// Peak resident memory (kB) of process `pid`.
fn peak_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/PID/status")
}

#[test]
fn pipelined_enlarged_one_pixel_crops_are_cheap_in_time_and_memory() {
    // A frame of the camera's size, as `fibregrasp serve` runs it.
    let dir = tempfile::tempdir().unwrap();
    let spec = fibregrasp::synth::SceneSpec::default();
    let (w, h) = (spec.width, spec.height);
    let frame = dir.path().join("frame.png");
    fibregrasp::synth::render(&spec, 3)
        .image
        .save(&frame)
        .unwrap();
    let serve = Serve::start(
        &[
            "--replay".as_ref(),
            frame.as_os_str(),
            "--once".as_ref(),
            "--fps".as_ref(),
            "5".as_ref(),
        ],
        &[],
    );
    let mut c = serve.client();
    let deadline = Instant::now() + Duration::from_secs(60);
    while c.ask(json!({"cmd": "latest"}))["ok"] != true {
        assert!(Instant::now() < deadline, "no frame analysed");
        std::thread::sleep(Duration::from_millis(50));
    }
    // Whatever a first picture allocates, before the measurement.
    assert_eq!(c.ask(json!({"cmd": "snapshot", "scale": 0.25}))["ok"], true);
    let before = peak_kb(serve.child.id());

    // Eight pixels, each enlarged 4 times, sent at once: the whole frame at
    // 4x would be 16 times its pixels (3 bytes each), for a 4x4 answer.
    let mut lines = String::new();
    for i in 0..8 {
        let crop = [w / 2 + i, h / 2, 1, 1];
        lines.push_str(&format!(
            "{}\n",
            json!({"cmd": "snapshot", "scale": 4, "crop": crop})
        ));
    }
    c.send_raw(lines.as_bytes());
    let mut last = Instant::now();
    for i in 0..8 {
        let v = c.read();
        let gap = last.elapsed();
        last = Instant::now();
        assert_eq!(v["ok"], true, "{v}");
        assert_eq!(
            (v["width"].as_u64(), v["height"].as_u64()),
            (Some(4), Some(4))
        );
        // The rate cap (10 a second) spaces them; the drawing adds little.
        assert!(gap < Duration::from_secs(1), "answer {i} took {gap:?}");
    }
    let after = peak_kb(serve.child.id());
    eprintln!("peak resident memory: {before} kB before, {after} kB after");
    let whole_at_4x_kb = u64::from(w) * u64::from(h) * 16 * 3 / 1024;
    assert!(
        after.saturating_sub(before) < 32 * 1024,
        "peak memory grew from {before} kB to {after} kB (the whole picture at 4x \
         would be {whole_at_4x_kb} kB)"
    );
    // The whole frame at 4x is refused before any drawing, naming the limit.
    let v = c.ask(json!({"cmd": "snapshot", "scale": 4}));
    assert_eq!(code(&v), "bad_request");
    let message = v["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("`scale`") && message.contains(&format!("{w}x{h} frame")),
        "{message}"
    );
}

#[test]
fn one_clients_flood_delays_anothers_picture_by_about_one_render() {
    let svc = Pictured::start(1600, 1200, 100.0);
    let addr = svc.service.addr;
    // One picture's time when nobody else asks.
    let alone = median(
        (0..3)
            .map(|n| {
                let (t, v) = timed(addr, &svc.big(n));
                assert_eq!(v["ok"], true, "{v}");
                t
            })
            .collect(),
    );

    // A TCP client pipelines 50 distinct pictures.
    let mut flood = Client::connect(addr);
    let mut lines = String::new();
    for n in 100..150 {
        lines.push_str(&format!("{}\n", svc.big(n)));
    }
    flood.send_raw(lines.as_bytes());
    assert_eq!(flood.read()["ok"], true);
    let (during_pipeline, v) = timed(addr, &svc.big(10));
    assert_eq!(v["ok"], true, "{v}");

    // The page's address asks for pictures from eight connections at once,
    // again and again, while the pipeline goes on.
    let stop = Arc::new(AtomicBool::new(false));
    let (served, refused) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let web = svc.web;
    let paths: Vec<String> = (0..400).map(|n| svc.big_path(200 + n)).collect();
    let paths = Arc::new(paths);
    let next = Arc::new(AtomicU64::new(0));
    let threads: Vec<_> = (0..8)
        .map(|_| {
            let (stop, served, refused) = (stop.clone(), served.clone(), refused.clone());
            let (paths, next) = (paths.clone(), next.clone());
            std::thread::spawn(move || {
                let mut busy_seen = None;
                while !stop.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed) as usize % paths.len();
                    let (status, headers, body) = http_get(web, &paths[i]);
                    match status {
                        200 => served.fetch_add(1, Ordering::Relaxed),
                        503 => {
                            busy_seen = Some((headers, body));
                            // Pacing, so the refusals do not take the CPU.
                            std::thread::sleep(Duration::from_millis(5));
                            refused.fetch_add(1, Ordering::Relaxed)
                        }
                        other => panic!("{other}: {}", String::from_utf8_lossy(&body)),
                    };
                }
                busy_seen
            })
        })
        .collect();
    let deadline = Instant::now() + Duration::from_secs(20);
    while served.load(Ordering::Relaxed) < 2 || refused.load(Ordering::Relaxed) < 2 {
        assert!(Instant::now() < deadline, "the page's flood did not start");
        std::thread::sleep(Duration::from_millis(10));
    }
    let during_both = median(
        (0..3)
            .map(|n| {
                let (t, v) = timed(addr, &svc.big(20 + n));
                assert_eq!(v["ok"], true, "{v}");
                t
            })
            .collect(),
    );
    stop.store(true, Ordering::Relaxed);
    let refusals: Vec<_> = threads
        .into_iter()
        .filter_map(|t| t.join().unwrap())
        .collect();
    for _ in 1..50 {
        assert_eq!(flood.read()["ok"], true);
    }

    // At most the render in progress, then its own (and the rate cap's
    // 10 ms): about one render more than alone, with room for a loaded
    // machine, not one render per flooding request.
    let bound = alone * 3 + Duration::from_millis(100);
    eprintln!(
        "alone {alone:?}, beside the pipeline {during_pipeline:?}, beside both {during_both:?}"
    );
    assert!(
        during_pipeline <= bound && during_both <= bound,
        "alone {alone:?}; beside a pipelined flood {during_pipeline:?}; beside it and the \
         page's {during_both:?} (bound {bound:?})"
    );
    // The page's flood met its bound: 503 with a hint when to come back.
    assert!(!refusals.is_empty());
    for (headers, body) in refusals {
        assert!(
            headers.iter().any(|(k, v)| k == "retry-after" && v == "1"),
            "{headers:?}"
        );
        let v: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(v["error"]["code"], "busy", "{v}");
        let message = v["error"]["message"].as_str().unwrap();
        assert!(
            message.contains(&format!("maximum of {MAX_WAITING_PER_CLIENT} pictures")),
            "{message}"
        );
    }
}

#[test]
fn pictures_beyond_the_queues_bound_are_busy() {
    let svc = Pictured::start(1600, 1200, 10.0);
    let addr = svc.service.addr;
    // More clients than the queue holds, each asking for a picture at once.
    let mut clients: Vec<TcpStream> = (0..MAX_WAITING + 8)
        .map(|_| {
            let s = TcpStream::connect(addr).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
            s
        })
        .collect();
    for (n, s) in clients.iter_mut().enumerate() {
        writeln!(s, "{}", svc.big(n as u32)).unwrap();
    }
    let answers: Vec<Value> = clients
        .into_iter()
        .map(|s| {
            let mut line = String::new();
            BufReader::new(s).read_line(&mut line).unwrap();
            serde_json::from_str(&line).unwrap()
        })
        .collect();
    let busy: Vec<&Value> = answers.iter().filter(|v| v["ok"] == false).collect();
    assert!(!busy.is_empty(), "none refused");
    for v in &busy {
        assert_eq!(code(v), "busy");
        let message = v["error"]["message"].as_str().unwrap();
        assert!(
            message.contains(&format!("maximum of {MAX_WAITING} pictures")),
            "{message}"
        );
    }
    // The others are pictures.
    for v in answers.iter().filter(|v| v["ok"] != false) {
        assert_eq!(v["format"], "png", "{v}");
    }
    // The service is still there for the next asker.
    assert_eq!(timed(addr, &svc.big(99)).1["ok"], true);
}

#[test]
fn a_highlight_of_an_object_the_frame_lacks_is_a_bad_request() {
    let svc = Pictured::start(400, 300, 100.0);
    let ids: Vec<u64> = svc
        .service
        .hub
        .latest()
        .unwrap()
        .result
        .objects
        .iter()
        .map(|o| u64::from(o.id))
        .collect();
    assert!(!ids.is_empty());
    let mut c = Client::connect(svc.service.addr);
    let v = c.ask(json!({"cmd": "snapshot", "highlight": ids[0]}));
    assert_eq!(v["ok"], true, "{v}");
    let v = c.ask(json!({"cmd": "snapshot", "highlight": 4000}));
    assert_eq!(code(&v), "bad_request");
    let message = v["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("`highlight`") && message.contains("4000"),
        "{message}"
    );
    assert!(
        message.contains(&format!("its ids: {}", ids[0])),
        "{message}"
    );
    // Not tracked: no object has a track id.
    let v = c.ask(json!({"cmd": "snapshot", "highlight_track": 7}));
    assert_eq!(code(&v), "bad_request");
    let message = v["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("`highlight_track`") && message.contains("its tracks: none"),
        "{message}"
    );
    // The page's address says the same, as a 400.
    for (path, option) in [
        ("/snapshot.png?highlight=4000", "`highlight`"),
        ("/snapshot.png?highlight_track=7", "`highlight_track`"),
    ] {
        let (status, _, body) = http_get(svc.web, path);
        assert_eq!(status, 400, "{path}");
        let v: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(v["error"]["code"], "bad_request");
        assert!(
            v["error"]["message"].as_str().unwrap().contains(option),
            "{v}"
        );
    }
    let (status, _, _) = http_get(svc.web, &format!("/snapshot.png?highlight={}", ids[0]));
    assert_eq!(status, 200);
}
