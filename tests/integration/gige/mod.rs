//! The `gige` source against real GigE Vision peers on 127.0.0.1: Aravis'
//! simulator in this process (frames we choose) and the external
//! `arv-fake-gv-camera-0.8` (killed and restarted). Never discovery: every
//! camera is opened by address.
//!
//! Layout: [`camera`] tests the source alone (frames, pixel formats,
//! features, a camera lost and back, damaged frames), [`service`] the
//! service streaming from the camera (`fibregrasp serve`, the pipeline);
//! here are what both share: the port's turns, the scenes, the
//! configuration and the external simulator.

use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::hub::{Hub, HubSettings};
use fibregrasp::pipeline::{Pipeline, PipelineSettings};

use fibregrasp::source::gige::loopback::{self, LoopbackCamera};
use fibregrasp::source::gige::GigeSource;
use fibregrasp::source::gige_config::{GigeConfig, PixelFormatName};
use fibregrasp::source::{Frame, FrameSource, Next, SourceState};
use image::GrayImage;
use serde_json::json;

use crate::helpers::{wait_until, wait_until_every, Serve};

/// Only one camera can listen on 127.0.0.1:3956: these tests take turns,
/// within this process (the mutex) and with any other process running them
/// on the same machine (an advisory lock on a file in the temporary
/// directory). Without the second, two test runs at once (two checkouts on
/// a shared machine) start cameras on the same port and open each other's.
static PORT_3956: Mutex<()> = Mutex::new(());

/// This test's turn at the port: released when dropped.
struct PortTurn {
    _lock: std::fs::File,
    _guard: MutexGuard<'static, ()>,
}

fn take_port() -> PortTurn {
    use std::os::fd::AsRawFd;
    let guard = PORT_3956.lock().unwrap_or_else(|p| p.into_inner());
    let path = std::env::temp_dir().join("fibregrasp-gvcp-3956.lock");
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    // Another run's GigE Vision tests take a few minutes at most.
    let t0 = Instant::now();
    wait_until_every(
        Duration::from_secs(600),
        Duration::from_millis(200),
        &format!("the lock {} another process holds", path.display()),
        // SAFETY: flock on a descriptor this function owns.
        || unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0,
    );
    // A process that does not take the lock (or a camera a failed test
    // left) may still hold the port.
    wait_until_every(
        Duration::from_secs(660).saturating_sub(t0.elapsed()),
        Duration::from_millis(100),
        "127.0.0.1:3956, in use by another process",
        loopback::port_is_free,
    );
    PortTurn {
        _lock: lock,
        _guard: guard,
    }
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
        // Polled without binding the port: a probe that binds it, even for
        // a moment, can make the simulator's own bind fail.
        wait_until(
            Duration::from_secs(30),
            "the simulator to listen",
            loopback::port_is_listened_on,
        );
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

/// Generous bounds for a loaded machine: how long a restarted camera may take
/// to stream again, and a loss to be noticed. On an idle machine both take
/// one to three seconds (the watchdog, the backoff, one GVCP attempt).
const RECONNECT_LIMIT: Duration = Duration::from_secs(60);
const LOSS_LIMIT: Duration = Duration::from_secs(30);

mod camera;
mod service;
