//! The `gige` source against real GigE Vision peers on 127.0.0.1: Aravis'
//! simulator in this process (frames we choose) and the external
//! `arv-fake-gv-camera-0.8` (killed and restarted). Never discovery: every
//! camera is opened by address.

use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use fibregrasp::source::gige::loopback::{self, LoopbackCamera};
use fibregrasp::source::gige::GigeSource;
use fibregrasp::source::gige_config::{GigeConfig, PixelFormatName};
use fibregrasp::source::{Frame, FrameSource, Next, SourceState};
use image::GrayImage;

/// Only one camera can listen on 127.0.0.1:3956: these tests take turns.
static PORT_3956: Mutex<()> = Mutex::new(());

fn take_port() -> MutexGuard<'static, ()> {
    let guard = PORT_3956.lock().unwrap_or_else(|p| p.into_inner());
    // Another process (or a camera a failed test left) may hold it.
    let t0 = Instant::now();
    while !loopback::port_is_free() {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "127.0.0.1:3956 stays in use by another process"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    guard
}

/// Distinct, recognisable test scenes: dark fibres (curved bands) on a
/// bright backlight, different in every scene.
fn scenes(n: usize, w: u32, h: u32) -> Vec<GrayImage> {
    (0..n)
        .map(|k| {
            let k = k as f64;
            GrayImage::from_fn(w, h, |x, y| {
                let (x, y) = (x as f64, y as f64);
                let band = ((y - h as f64 / 2.0) - 0.3 * (x - 40.0 * k)).abs()
                    + 30.0 * ((x + 97.0 * k) / 150.0).sin();
                let fibre = (band.rem_euclid(90.0 + 13.0 * k) < 6.0) as u8;
                let noise = ((x as u32 * 31 + y as u32 * 17 + k as u32 * 7) % 9) as u8;
                image::Luma([if fibre == 1 { 40 + noise } else { 200 + noise }])
            })
        })
        .collect()
}

fn config(pixel_format: PixelFormatName) -> GigeConfig {
    GigeConfig {
        pixel_format,
        packet_size: Some(8192),
        ..GigeConfig::at_address(loopback::ADDRESS)
    }
}

/// Polls `source` until `n` frames arrived or `limit` passed; returns them
/// with the states seen.
fn collect(source: &mut GigeSource, n: usize, limit: Duration) -> (Vec<Frame>, Vec<SourceState>) {
    let mut frames = Vec::new();
    let mut states = vec![source.state()];
    let t0 = Instant::now();
    while frames.len() < n && t0.elapsed() < limit {
        if let Next::Frame(f) = source.next() {
            frames.push(f);
        }
        let s = source.state();
        if states.last() != Some(&s) {
            states.push(s);
        }
    }
    (frames, states)
}

/// Asserts every frame is one of the scenes, byte for byte, and that
/// frames without a gap between them carry consecutive scenes.
fn assert_frames_are_scenes(frames: &[Frame], scenes: &[GrayImage]) {
    let mut previous: Option<(u64, usize)> = None;
    for f in frames {
        let k = scenes
            .iter()
            .position(|s| s.dimensions() == f.image.dimensions() && s.as_raw() == f.image.as_raw())
            .unwrap_or_else(|| panic!("frame {} is not byte-identical to any scene", f.seq));
        if let Some((seq, pk)) = previous {
            assert!(f.seq > seq, "sequence numbers must grow");
            // The simulator cycles the scenes; a frame lost on the way is a
            // gap in the sequence numbers and skips its scene.
            let gap = (f.seq - seq) as usize;
            assert_eq!(k, (pk + gap) % scenes.len(), "frame {} after {seq}", f.seq);
        }
        previous = Some((f.seq, k));
    }
}

#[test]
fn full_manta_frames_arrive_byte_identical_over_gvsp() {
    let _port = take_port();
    let (w, h) = (2452, 2056);
    // Synthetic fibre scenes of the bench's size.
    let spec = fibregrasp::synth::SceneSpec {
        width: w,
        height: h,
        ..Default::default()
    };
    let scenes: Vec<GrayImage> = (0..3)
        .map(|seed| fibregrasp::synth::render(&spec, seed).image)
        .collect();
    let cam = LoopbackCamera::start("FG-FULL", scenes.clone()).unwrap();
    let mut cfg = config(PixelFormatName::Mono8);
    cfg.width = Some(w);
    cfg.height = Some(h);
    cfg.frame_rate_hz = Some(9.0);
    // The kernel charges each datagram's buffer overhead to the socket's
    // receive buffer; on loopback, large packets keep a full frame within
    // this machine's net.core.rmem_max (see the gige_loopback benchmark).
    cfg.packet_size = Some(60_000);
    let mut source = GigeSource::new(cfg).unwrap();
    let (frames, states) = collect(&mut source, 6, Duration::from_secs(30));
    let stats = source.stats();
    assert_eq!(frames.len(), 6, "states {states:?}, stats {stats}");
    let id = source.identity().unwrap();
    assert_eq!(
        (id.serial.as_str(), id.width, id.height),
        (cam.serial(), w, h)
    );
    assert_frames_are_scenes(&frames, &scenes);
    // Every scene went over the wire and came back.
    for s in &scenes {
        assert!(frames.iter().any(|f| f.image.as_raw() == s.as_raw()));
    }
    assert_eq!(source.state(), SourceState::Running);
    assert_eq!(stats["frames"], 6);
    assert_eq!(
        stats["stream"]["completed"].as_u64().unwrap() >= 6,
        true,
        "{stats}"
    );
    eprintln!("full frames: {stats}");
}

#[test]
fn mono16_frames_are_reduced_to_eight_bits_by_the_shift() {
    let _port = take_port();
    let scenes = scenes(2, 320, 240);
    let cam = LoopbackCamera::start("FG-MONO16", scenes.clone()).unwrap();
    let mut cfg = config(PixelFormatName::Mono16);
    cfg.frame_rate_hz = Some(20.0);
    // The simulator puts the scene in the high byte and 0x5a in the low
    // byte: shifting by 8 must give the scene exactly.
    cfg.shift = Some(8);
    let mut source = GigeSource::new(cfg).unwrap();
    let (frames, states) = collect(&mut source, 4, Duration::from_secs(15));
    assert_eq!(
        frames.len(),
        4,
        "states {states:?}, stats {}",
        source.stats()
    );
    assert_eq!(source.identity().unwrap().serial, cam.serial());
    assert_eq!(source.identity().unwrap().pixel_format, "Mono16");
    assert_frames_are_scenes(&frames, &scenes);
}

#[test]
fn features_the_camera_lacks_or_rejects_are_errors_naming_them() {
    let _port = take_port();
    let _cam = LoopbackCamera::start("FG-FEAT", scenes(1, 320, 240)).unwrap();
    let cases: Vec<(GigeConfig, &str, &str)> = vec![
        (
            GigeConfig {
                features: [("NoSuchFeature".to_string(), toml::Value::Integer(1))].into(),
                ..config(PixelFormatName::Mono8)
            },
            "NoSuchFeature",
            "features.NoSuchFeature",
        ),
        (
            GigeConfig {
                width: Some(5000),
                ..config(PixelFormatName::Mono8)
            },
            "Width",
            "source.gige.width",
        ),
        (
            GigeConfig {
                pixel_format: PixelFormatName::Mono12Packed,
                ..config(PixelFormatName::Mono8)
            },
            "PixelFormat",
            "source.gige.pixel_format",
        ),
    ];
    for (cfg, feature, key) in cases {
        let mut source = GigeSource::new(cfg).unwrap();
        let t0 = Instant::now();
        while !matches!(source.state(), SourceState::Error(_))
            && t0.elapsed() < Duration::from_secs(10)
        {
            assert!(
                !matches!(source.next(), Next::Frame(_)),
                "{feature}: a frame despite the error"
            );
        }
        let SourceState::Error(msg) = source.state() else {
            panic!("{feature}: no error, state {:?}", source.state());
        };
        assert!(
            msg.contains(&format!("`{feature}`")) && msg.contains(key),
            "{msg}"
        );
    }
    // A good configuration on the same camera streams: the errors were the
    // configuration's, not the camera's.
    let mut source = GigeSource::new(config(PixelFormatName::Mono8)).unwrap();
    let (frames, _) = collect(&mut source, 1, Duration::from_secs(10));
    assert_eq!(frames.len(), 1);
}

/// The external simulator, `arv-fake-gv-camera-0.8`, on 127.0.0.1.
struct External {
    child: Child,
}

impl External {
    fn start(serial: &str, extra: &[&str]) -> External {
        assert!(loopback::port_is_free(), "127.0.0.1:3956 is in use");
        let child = Command::new("arv-fake-gv-camera-0.8")
            .args(["-i", loopback::ADDRESS, "-s", serial])
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("arv-fake-gv-camera-0.8 (Debian package aravis-tools; `make deps`)");
        let t0 = Instant::now();
        while loopback::port_is_free() {
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "the simulator does not listen"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        External { child }
    }

    fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for External {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

static SERIALS: AtomicU32 = AtomicU32::new(0);

fn serial(prefix: &str) -> String {
    format!(
        "{prefix}{}-{}",
        std::process::id() % 10000,
        SERIALS.fetch_add(1, Ordering::Relaxed)
    )
}

#[test]
fn a_killed_and_restarted_camera_is_reconnected_within_five_seconds() {
    let _port = take_port();
    let mut cfg = config(PixelFormatName::Mono8);
    cfg.watchdog_ms = 1000;
    cfg.reconnect_max_ms = 1000;
    let mut source = GigeSource::new(cfg).unwrap();
    let mut states = vec![source.state()];
    let record = |source: &GigeSource, states: &mut Vec<SourceState>| {
        let s = source.state();
        if states.last() != Some(&s) {
            states.push(s);
        }
    };
    let mut camera = External::start(&serial("K"), &[]);
    let mut expected_serial = String::new();
    for round in 0..4 {
        // Streaming from this camera (the one we started, by its serial).
        let t0 = Instant::now();
        let mut frames = 0;
        while frames < 3 {
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "round {round}: no frames within 5 s of the camera's start; states {states:?}, stats {}",
                source.stats()
            );
            if let Next::Frame(_) = source.next() {
                if frames == 0 {
                    eprintln!(
                        "round {round}: first frame {:?} after the camera started",
                        t0.elapsed()
                    );
                }
                frames += 1;
            }
            record(&source, &mut states);
        }
        assert_eq!(source.state(), SourceState::Running);
        let serial_now = source.identity().unwrap().serial.clone();
        assert_ne!(
            serial_now, expected_serial,
            "round {round}: still the old camera"
        );
        expected_serial = serial_now;
        if round == 3 {
            break;
        }
        // Kill it: the watchdog notices, the state says so.
        let killed = std::time::SystemTime::now();
        camera.kill();
        let t0 = Instant::now();
        while !matches!(source.state(), SourceState::Reconnecting(_)) {
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "round {round}: loss not noticed"
            );
            // Frames already received may still be queued; none is newer.
            if let Next::Frame(f) = source.next() {
                assert!(f.captured <= killed, "a frame from a dead camera");
            }
            record(&source, &mut states);
        }
        // Away for a while (the source keeps retrying), then back, with a
        // new serial so that we know which one answers.
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(1500) {
            assert!(
                !matches!(source.next(), Next::Frame(_)),
                "a frame from no camera"
            );
            record(&source, &mut states);
        }
        assert!(
            matches!(source.state(), SourceState::Reconnecting(_)),
            "{states:?}"
        );
        camera = External::start(&serial("K"), &[]);
    }
    assert_eq!(source.stats()["losses"], 3, "{}", source.stats());
    assert_eq!(source.stats()["connects"], 4, "{}", source.stats());
    let seen = |p: fn(&SourceState) -> bool| states.iter().any(p);
    assert!(seen(|s| *s == SourceState::Starting), "{states:?}");
    assert!(seen(|s| *s == SourceState::Running), "{states:?}");
    assert!(
        seen(|s| matches!(s, SourceState::Reconnecting(_))),
        "{states:?}"
    );
    drop(camera);
}

#[test]
fn damaged_frames_are_counted_and_never_delivered() {
    let _port = take_port();
    // 3 % of the packets lost and never resent: about two frames in three
    // (at 33 packets each) are damaged.
    let camera = External::start(&serial("L"), &["--gvsp-lost-ratio", "30"]);
    let mut cfg = config(PixelFormatName::Mono8);
    cfg.packet_resend = false;
    let mut source = GigeSource::new(cfg).unwrap();
    let (frames, states) = collect(&mut source, 15, Duration::from_secs(30));
    let stats = source.stats();
    assert_eq!(frames.len(), 15, "states {states:?}, stats {stats}");
    assert!(stats["failed_total"].as_u64().unwrap() > 0, "{stats}");
    assert!(
        stats["stream"]["missing_packets"].as_u64().unwrap() > 0,
        "{stats}"
    );
    // The simulator's picture is a diagonal ramp (a pixel depends on x + y
    // only); a frame patched from two frames, or with a hole, is not.
    for f in &frames {
        let img = &f.image;
        let (w, h) = img.dimensions();
        for y in 0..h - 1 {
            for x in 0..w - 1 {
                assert_eq!(
                    img.get_pixel(x + 1, y),
                    img.get_pixel(x, y + 1),
                    "frame {} damaged at ({x}, {y})",
                    f.seq
                );
            }
        }
    }
    drop(camera);
    eprintln!("lossy: {stats}");
}

/// `fibregrasp serve` with `kind = "gige"`, as a user runs it.
struct Serve {
    child: Child,
    addr: String,
}

impl Serve {
    fn start(config: &std::path::Path) -> Serve {
        use std::io::BufRead;
        let mut child = Command::new(env!("CARGO_BIN_EXE_fibregrasp"))
            .args(["serve", "--listen", "127.0.0.1:0", "--config"])
            .arg(config)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        let addr = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("serve printed {line:?}"))
            .to_string();
        Serve { child, addr }
    }
}

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One newline-delimited JSON request and its answer.
fn ask(stream: &mut std::io::BufReader<std::net::TcpStream>, request: &str) -> serde_json::Value {
    use std::io::Write;
    stream
        .get_mut()
        .write_all(format!("{request}\n").as_bytes())
        .unwrap();
    read_line(stream)
}

fn read_line(stream: &mut std::io::BufReader<std::net::TcpStream>) -> serde_json::Value {
    use std::io::BufRead;
    let mut line = String::new();
    assert!(
        stream.read_line(&mut line).unwrap() > 0,
        "connection closed"
    );
    serde_json::from_str(&line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
}

#[test]
fn serve_streams_from_the_camera_and_serves_the_scenes_results() {
    let _port = take_port();
    let spec = fibregrasp::synth::SceneSpec {
        width: 1200,
        height: 1000,
        ..Default::default()
    };
    let scenes: Vec<GrayImage> = (0..3)
        .map(|seed| fibregrasp::synth::render(&spec, 10 + seed).image)
        .collect();
    // What the analysis says about each scene, computed here directly.
    let params = fibregrasp::params::AnalysisParams::default();
    let expected: Vec<serde_json::Value> = scenes
        .iter()
        .map(|s| serde_json::to_value(fibregrasp::analysis::analyze(s, &params).objects).unwrap())
        .collect();
    assert!(
        expected.iter().any(|o| !o.as_array().unwrap().is_empty()),
        "the scenes should contain objects"
    );
    let cam = LoopbackCamera::start("FG-SERVE", scenes.clone()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fibregrasp.toml");
    std::fs::write(
        &config,
        "[source]\nkind = \"gige\"\n\n[source.gige]\naddress = \"127.0.0.1\"\n\
         frame_rate_hz = 5.0\npacket_size = 60000\n",
    )
    .unwrap();
    let serve = Serve::start(&config);
    let tcp = std::net::TcpStream::connect(&serve.addr).unwrap();
    tcp.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut conn = std::io::BufReader::new(tcp);

    let ack = ask(&mut conn, r#"{"cmd": "subscribe"}"#);
    assert_eq!(ack["ok"], true, "{ack}");
    let mut matched = vec![false; scenes.len()];
    for _ in 0..6 {
        let r = read_line(&mut conn);
        assert_eq!(r["ok"], true, "{r}");
        assert_eq!(r["source_state"], "running", "{r}");
        // The service's tracker adds `track_id` and `stable_frames`; the
        // analysis of one image has neither.
        let mut objects = r["objects"].clone();
        for o in objects.as_array_mut().unwrap() {
            let o = o.as_object_mut().unwrap();
            o.remove("track_id");
            o.remove("stable_frames");
        }
        let k = expected
            .iter()
            .position(|e| *e == objects)
            .unwrap_or_else(|| panic!("frame {}: objects of no scene", r["frame"]["seq"]));
        matched[k] = true;
    }
    assert!(
        matched.iter().all(|m| *m),
        "not every scene came through: {matched:?}"
    );

    // `status` names the camera we started and carries the stream counters.
    let tcp = std::net::TcpStream::connect(&serve.addr).unwrap();
    tcp.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut conn = std::io::BufReader::new(tcp);
    let status = ask(&mut conn, r#"{"cmd": "status"}"#);
    let stats = &status["source"]["stats"];
    assert_eq!(status["source"]["state"], "running", "{status}");
    assert_eq!(stats["camera"]["serial"], cam.serial(), "{status}");
    assert!(
        stats["stream"]["completed"].as_u64().unwrap() >= 6,
        "{status}"
    );
    drop(serve);
}
