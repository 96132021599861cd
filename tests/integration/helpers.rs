//! The service under test and its clients, shared by the modules that talk
//! to it over TCP on 127.0.0.1: the real pipeline and server in this process
//! ([`Service`]), `fibregrasp serve` as a user runs it ([`Serve`]), and a
//! newline-delimited JSON client ([`Client`]).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Stdio};
use std::time::{Duration, Instant};

use fibregrasp::config::{PipelineConfig, RawConfig, ServerConfig, SourceKind};
use fibregrasp::imageio::ImageLimits;
use fibregrasp::pipeline::AnalyzeFn;
use fibregrasp::service::{LocalService, Service as Wired};
use fibregrasp::source::{replay::ReplaySource, FrameSource};
use fibregrasp::synth::SceneSpec;
use serde_json::Value;

/// How long a client waits for a line before the test fails: generous, for
/// a loaded machine.
pub const READ_TIMEOUT: Duration = Duration::from_secs(30);

/// Generated scenes of `size` with 3 to 6 fibres and no ring: small and
/// quick to analyse, with room around most fibres.
pub fn few_fibres(size: (u32, u32)) -> SceneSpec {
    SceneSpec {
        width: size.0,
        height: size.1,
        ring: false,
        fibres_min: 3,
        fibres_max: 6,
        ..SceneSpec::default()
    }
}

/// Writes `n` generated scenes (3 to 6 fibres, no ring) of `size` as PNG
/// files named in playing order.
pub fn scenes(dir: &Path, n: u64, size: (u32, u32)) -> Vec<PathBuf> {
    let spec = few_fibres(size);
    (0..n)
        .map(|i| {
            let p = dir.join(format!("scene{i:04}.png"));
            fibregrasp::synth::render(&spec, i).image.save(&p).unwrap();
            p
        })
        .collect()
}

/// How to build a [`Service`].
pub struct Setup {
    /// The `[server]` section.
    pub server: ServerConfig,
    /// The analysis (a stand-in to inject faults or slowness).
    pub analyze: AnalyzeFn,
    /// Frames the channel between acquisition and analysis holds.
    pub channel_capacity: usize,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            server: ServerConfig::default(),
            analyze: fibregrasp::analysis::analyze,
            channel_capacity: 2,
        }
    }
}

/// The real pipeline and server in this process, on an ephemeral loopback
/// port; stopped when dropped.
pub struct Service(LocalService);

impl std::ops::Deref for Service {
    type Target = LocalService;
    fn deref(&self) -> &LocalService {
        &self.0
    }
}

impl Service {
    /// Starts the pipeline on `source` and the server on 127.0.0.1:0,
    /// serving the bare analysis (no track ids, so results compare with it).
    pub fn start(source: Box<dyn FrameSource>, setup: Setup) -> Service {
        let cfg = RawConfig {
            server: setup.server,
            pipeline: PipelineConfig {
                channel_capacity: setup.channel_capacity,
                ..PipelineConfig::default()
            },
            ..RawConfig::default()
        };
        let service = Wired::builder(&cfg.validate().unwrap())
            .source(SourceKind::Replay, source)
            .analyze(setup.analyze)
            .without_tracking()
            .build()
            .unwrap();
        Service(service.start_local().unwrap())
    }

    /// A replay of `files` at `fps`, once or looping.
    pub fn replay(files: Vec<PathBuf>, fps: f64, once: bool, setup: Setup) -> Service {
        let source = ReplaySource::from_files(files, fps, once, ImageLimits::default()).unwrap();
        Service::start(Box::new(source), setup)
    }

    /// A new client.
    pub fn client(&self) -> Client {
        Client::connect(self.addr)
    }

    /// Waits (generously) until `n` frames were analysed.
    pub fn wait_for_results(&self, n: u64) {
        let deadline = Instant::now() + Duration::from_secs(60);
        while self.hub.counts().analysed < n {
            assert!(
                Instant::now() < deadline,
                "no results: {:?}",
                self.hub.counts()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// `fibregrasp serve --listen 127.0.0.1:0 ARGS...`, as a user runs it;
/// killed when dropped.
pub struct Serve {
    pub child: Child,
    pub addr: SocketAddr,
    /// What it prints after the TCP address (the page's, with `--web-listen`).
    out: BufReader<ChildStdout>,
}

impl Serve {
    /// Starts the binary with `args` (after `serve --listen 127.0.0.1:0`)
    /// and `envs`, and waits for the address it listens on.
    pub fn start(args: &[&std::ffi::OsStr], envs: &[(&str, &std::ffi::OsStr)]) -> Serve {
        let mut child = crate::fibregrasp()
            .args(["serve", "--listen", "127.0.0.1:0"])
            .args(args)
            .envs(envs.iter().copied())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        let addr = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("serve printed {line:?}"))
            .parse()
            .unwrap();
        Serve { child, addr, out }
    }

    /// The live page's address, from the line it prints next (started with
    /// `--web-listen 127.0.0.1:0`).
    pub fn web_addr(&mut self) -> SocketAddr {
        let mut line = String::new();
        self.out.read_line(&mut line).unwrap();
        line.trim()
            .strip_prefix("live view on http://")
            .and_then(|a| a.strip_suffix('/'))
            .unwrap_or_else(|| panic!("serve printed {line:?}"))
            .parse()
            .unwrap()
    }

    /// A new client.
    pub fn client(&self) -> Client {
        Client::connect(self.addr)
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        let status = std::process::Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// Waits (up to `limit`) for the process to exit.
    pub fn wait_exit(&mut self, limit: Duration) -> std::process::ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            assert!(start.elapsed() < limit, "still running after {limit:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A newline-delimited JSON client.
pub struct Client {
    pub reader: BufReader<TcpStream>,
    pub writer: TcpStream,
}

impl Client {
    /// Connects to `addr`, waiting at most [`READ_TIMEOUT`] for each line.
    pub fn connect(addr: SocketAddr) -> Client {
        Client::from_stream(TcpStream::connect(addr).unwrap())
    }

    /// A client over an open connection.
    pub fn from_stream(s: TcpStream) -> Client {
        s.set_read_timeout(Some(READ_TIMEOUT)).unwrap();
        Client {
            writer: s.try_clone().unwrap(),
            reader: BufReader::new(s),
        }
    }

    /// Sends bytes as they are.
    pub fn send_raw(&mut self, bytes: &[u8]) {
        self.writer.write_all(bytes).unwrap();
    }

    /// The next line, as JSON.
    pub fn read(&mut self) -> Value {
        let mut line = String::new();
        let n = self.reader.read_line(&mut line).unwrap();
        assert!(n > 0, "connection closed");
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
    }

    /// One request and its answer.
    pub fn ask(&mut self, request: Value) -> Value {
        self.send_raw(format!("{request}\n").as_bytes());
        self.read()
    }

    /// Whether the server closed the connection (reads to the end first).
    pub fn closed(&mut self) -> bool {
        let mut rest = Vec::new();
        self.reader.read_to_end(&mut rest).is_ok()
    }
}

/// The error code of an error response.
pub fn code(v: &Value) -> &str {
    assert_eq!(v["ok"], false, "{v}");
    v["error"]["code"].as_str().unwrap()
}

/// Asserts that `status`'s frame counters add up.
pub fn assert_counters_add_up(status: &Value) {
    let f = &status["frames"];
    let n = |k: &str| {
        f[k].as_u64()
            .unwrap_or_else(|| panic!("no counter {k}: {f}"))
    };
    assert_eq!(
        n("received"),
        n("analysed") + n("failed") + n("dropped") + n("skipped") + n("in_flight"),
        "{f}"
    );
}

/// Descriptors process `pid` has open now (Linux: `/proc/PID/fd`).
pub fn open_descriptors(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd"))
        .map(|d| d.count())
        .unwrap_or(0)
}

/// Lowers the descriptor limit of the running child `pid` to what it holds
/// now plus `spare`: as if something else (the camera, files) had taken the
/// rest after the service sized its limits at start-up. Never the test
/// process' own limit.
pub fn leave_spare_descriptors(pid: u32, spare: u64) -> u64 {
    let limit = open_descriptors(pid) as u64 + spare;
    let lim = libc::rlimit {
        rlim_cur: limit as libc::rlim_t,
        rlim_max: limit as libc::rlim_t,
    };
    // SAFETY: prlimit reads `lim` and writes nothing (no old-limit pointer).
    let r = unsafe {
        libc::prlimit(
            pid as libc::pid_t,
            libc::RLIMIT_NOFILE,
            &lim,
            std::ptr::null_mut(),
        )
    };
    assert_eq!(r, 0, "prlimit: {}", std::io::Error::last_os_error());
    limit
}

/// Raises this test process' own soft limit of open files to `want` (at
/// most its hard limit), for tests that hold many connections.
pub fn raise_open_file_limit(want: u64) {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: plain system calls on a local struct.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) == 0 && lim.rlim_cur < want {
            lim.rlim_cur = want.min(lim.rlim_max);
            libc::setrlimit(libc::RLIMIT_NOFILE, &lim);
        }
    }
}
