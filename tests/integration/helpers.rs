//! What the tests share: the service under test and its clients, on
//! 127.0.0.1 only — the real pipeline and server in this process
//! ([`Service`], made from a [`Setup`]), `fibregrasp serve` as a user runs
//! it ([`Serve`], made by a [`ServeBuilder`]), a newline-delimited JSON
//! client ([`Client`]) — the generated scenes they play, and
//! [`wait_until`], the one way a test waits for something to happen.

use std::ffi::{OsStr, OsString};
use std::fmt::Display;
use std::io::{BufRead, BufReader, Read};
use std::net::{SocketAddr, TcpStream};
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Stdio};
use std::time::{Duration, Instant};

use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::config::{Config, RawConfig, ServerConfig, SimConfig, SourceKind, WebConfig};
use fibregrasp::contract::AnalysisResult;
use fibregrasp::imageio::ImageLimits;
use fibregrasp::pipeline::AnalyzeFn;
use fibregrasp::protocol::{self, client::ClientError};
use fibregrasp::service::{LocalService, Service as Wired};
use fibregrasp::source::sim::SimSource;
use fibregrasp::source::{replay::ReplaySource, FrameSource};
use fibregrasp::synth::SceneSpec;
use image::GrayImage;
use serde_json::{json, Value};

/// How long a client waits for a line before the test fails: generous, for
/// a loaded machine.
pub const READ_TIMEOUT: Duration = Duration::from_secs(30);

// ----- waiting -----

/// How often [`wait_until`] looks again.
const POLL: Duration = Duration::from_millis(20);

/// What a condition polled by [`wait_until`] gives: `true` or `Ok(value)`
/// when it holds; `false` or `Err(what was seen)` while it does not yet.
pub trait Polled {
    /// What the condition found once it held.
    type Value;
    /// The value, or what was seen instead (empty when nothing to say).
    fn outcome(self) -> Result<Self::Value, String>;
}

impl Polled for bool {
    type Value = ();
    fn outcome(self) -> Result<(), String> {
        if self {
            Ok(())
        } else {
            Err(String::new())
        }
    }
}

impl<T, E: Display> Polled for Result<T, E> {
    type Value = T;
    fn outcome(self) -> Result<T, String> {
        self.map_err(|seen| seen.to_string())
    }
}

/// Polls `condition` every 20 ms until it holds and returns what it found;
/// after `limit` the test fails, saying it timed out waiting for `what`
/// (and what the condition saw last).
#[track_caller]
pub fn wait_until<P: Polled>(
    limit: Duration,
    what: &str,
    condition: impl FnMut() -> P,
) -> P::Value {
    wait_until_every(limit, POLL, what, condition)
}

/// [`wait_until`], polling every `every`: longer for a condition that
/// costs the service something each time it is asked, `Duration::ZERO` for
/// one that blocks by itself (a read, a `latest` that waits).
#[track_caller]
pub fn wait_until_every<P: Polled>(
    limit: Duration,
    every: Duration,
    what: &str,
    mut condition: impl FnMut() -> P,
) -> P::Value {
    let deadline = Instant::now() + limit;
    loop {
        match condition().outcome() {
            Ok(v) => return v,
            Err(seen) if Instant::now() >= deadline => {
                if seen.is_empty() {
                    panic!("timed out after {limit:?} waiting for {what}");
                }
                panic!("timed out after {limit:?} waiting for {what}; last seen: {seen}");
            }
            Err(_) => std::thread::sleep(every),
        }
    }
}

// ----- scenes -----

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

/// Generated scenes with a ring written as PNG files, with what they are:
/// the live page's and the pictures' tests compare what is served with them.
pub struct Scenes {
    /// The files, in playing order (frame `seq` shows `files[seq % n]`).
    pub files: Vec<PathBuf>,
    /// Their pixels.
    pub images: Vec<GrayImage>,
    /// The parameters they are analysed with.
    pub params: AnalysisParams,
}

impl Scenes {
    /// `n` scenes of `width`x`height` px at 22 µm/px (so that the 16 mm ring fits).
    pub fn write(dir: &Path, n: u64, width: u32, height: u32) -> Scenes {
        let spec = SceneSpec {
            width,
            height,
            um_per_px: 22.0,
            fibres_min: 5,
            fibres_max: 9,
            ..SceneSpec::default()
        };
        let mut files = Vec::new();
        let mut images = Vec::new();
        for i in 0..n {
            let scene = fibregrasp::synth::render(&spec, 40 + i);
            let p = dir.join(format!("scene{i:02}.png"));
            scene.image.save(&p).unwrap();
            files.push(p);
            images.push(scene.image);
        }
        Scenes {
            files,
            images,
            params: spec.oracle_params(),
        }
    }

    /// What the service finds in scene `i`.
    pub fn analysis(&self, i: usize) -> AnalysisResult {
        fibregrasp::analysis::analyze(&self.images[i], &self.params)
    }

    /// The service replaying them at `fps` (looping unless `once`), with
    /// the page on (20 pictures a second, 8 viewers) and results fresh for
    /// 5 s: the live page as the pictures' and the browser's tests see it.
    pub fn service(&self, fps: f64, once: bool) -> Service {
        let mut setup = self.setup(WebConfig {
            max_render_rate: 20.0,
            max_viewers: 8,
            ..WebConfig::default()
        });
        setup.config.pipeline.stale_after_ms = 5000;
        Service::replay(self.files.clone(), fps, once, setup)
    }

    /// A [`Setup`] analysing them with their parameters, the page on with
    /// `web`.
    pub fn setup(&self, web: WebConfig) -> Setup {
        let mut setup = Setup::web(web);
        setup.config.analysis = self.params.clone();
        setup
    }
}

// ----- the service in this process -----

/// How to build a [`Service`].
pub struct Setup {
    /// The configuration: its `[server]`, `[pipeline]`, `[web]`,
    /// `[analysis]` and so on (and its `[source]` for
    /// [`Service::configured`]), as written: validated when the service is
    /// built, as `serve` validates a file.
    pub config: RawConfig,
    /// The analysis: by default the bare [`fibregrasp::analysis::analyze`]
    /// on the pipeline's thread (what served results are compared with), a
    /// stand-in to inject faults or slowness, or `None` for the service's
    /// own (on `[pipeline] analysis_threads` threads, as `serve` runs it).
    pub analyze: Option<AnalyzeFn>,
    /// Whether results get track ids (off: they compare with the bare
    /// analysis).
    pub tracking: bool,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            config: RawConfig::default(),
            analyze: Some(fibregrasp::analysis::analyze),
            tracking: false,
        }
    }
}

impl Setup {
    /// The configuration validated, as the service takes it (a test's
    /// configuration is meant to be valid: a bad one fails the test here).
    pub fn validated(&self) -> Config {
        self.config
            .clone()
            .validate()
            .expect("the test's configuration is valid")
    }

    /// The defaults with `server` as the `[server]` section.
    pub fn server(server: ServerConfig) -> Setup {
        let mut setup = Setup::default();
        setup.config.server = server;
        setup
    }

    /// The service's own analysis with the page on, with `web`'s settings.
    pub fn web(web: WebConfig) -> Setup {
        let mut setup = Setup {
            analyze: None,
            ..Setup::default()
        };
        setup.config.web = WebConfig {
            enabled: true,
            ..web
        };
        setup
    }
}

/// The real pipeline and server in this process, on ephemeral loopback
/// ports; stopped when dropped.
pub struct Service(LocalService);

impl std::ops::Deref for Service {
    type Target = LocalService;
    fn deref(&self) -> &LocalService {
        &self.0
    }
}

impl Service {
    /// Starts the pipeline on `source` (reported as of `kind`) and the
    /// server (and the page, when enabled) on 127.0.0.1:0.
    pub fn start(kind: SourceKind, source: Box<dyn FrameSource>, setup: Setup) -> Service {
        Service::build(
            Wired::builder(&setup.validated()).source(kind, source),
            setup,
        )
    }

    /// Starts the source the configuration names, as `serve` opens it (the
    /// simulated camera with its stage, say).
    pub fn configured(setup: Setup) -> Service {
        Service::build(Wired::builder(&setup.validated()), setup)
    }

    /// A replay of `files` at `fps`, once or looping.
    pub fn replay(files: Vec<PathBuf>, fps: f64, once: bool, setup: Setup) -> Service {
        let source = ReplaySource::from_files(files, fps, once, ImageLimits::default()).unwrap();
        Service::start(SourceKind::Replay, Box::new(source), setup)
    }

    /// The simulated camera of `sim`.
    pub fn sim(sim: SimConfig, setup: Setup) -> Service {
        Service::start(SourceKind::Sim, Box::new(SimSource::new(sim)), setup)
    }

    fn build(builder: fibregrasp::service::ServiceBuilder, setup: Setup) -> Service {
        let builder = match setup.analyze {
            Some(analyze) => builder.analyze(analyze),
            None => builder,
        };
        let builder = match setup.tracking {
            true => builder,
            false => builder.without_tracking(),
        };
        Service(builder.build().unwrap().start_local().unwrap())
    }

    /// The page's address (the setup enabled it).
    pub fn web(&self) -> SocketAddr {
        self.web_addr.expect("the page is on")
    }

    /// A new client.
    pub fn client(&self) -> Client {
        Client::connect(self.addr)
    }

    /// `status`, over a connection of its own.
    pub fn status(&self) -> Value {
        let s = self.client().ask(json!({"cmd": "status"}));
        assert_eq!(s["ok"], true, "{s}");
        s
    }

    /// Waits (up to `limit`) until `n` frames were analysed.
    pub fn wait_for_analysed(&self, n: u64, limit: Duration) {
        wait_until(limit, &format!("{n} frames analysed"), || {
            let c = self.hub.counts();
            match c.analysed >= n {
                true => Ok(()),
                false => Err(format!("{c:?}")),
            }
        });
    }

    /// Waits (generously) until `n` frames were analysed.
    pub fn wait_for_results(&self, n: u64) {
        self.wait_for_analysed(n, Duration::from_secs(60));
    }

    /// Waits until a `once` replay of `n` frames has played and analysed
    /// everything.
    pub fn wait_until_played(&self, n: u64) {
        wait_until(Duration::from_secs(60), "the replay played", || {
            let c = self.hub.counts();
            match c.received >= n && c.in_flight == 0 {
                true => Ok(()),
                false => Err(format!("{c:?}")),
            }
        });
    }
}

// ----- the binary -----

/// How to start `fibregrasp serve`: `--listen 127.0.0.1:0`, then a
/// configuration, arguments and environment of the test's choosing.
#[derive(Default)]
pub struct ServeBuilder {
    /// The configuration's text, written to a file of the service's own.
    config: Option<String>,
    /// The arguments after `serve --listen 127.0.0.1:0` (and `--config`).
    args: Vec<OsString>,
    /// Variables set in its environment (`None`: taken out), in order.
    envs: Vec<(String, Option<OsString>)>,
    /// Its descriptor limit, soft and hard, when lowered.
    nofile: Option<u64>,
    /// Where its log goes instead of the file [`Serve::log`] reads.
    stderr: Option<Stdio>,
}

impl ServeBuilder {
    /// Serves the configuration `text` (`--config FILE`).
    pub fn config(mut self, text: impl Into<String>) -> Self {
        self.config = Some(text.into());
        self
    }

    /// One more argument.
    pub fn arg(mut self, arg: impl AsRef<OsStr>) -> Self {
        self.args.push(arg.as_ref().to_owned());
        self
    }

    /// More arguments.
    pub fn args<I, S>(mut self, args: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.args
            .extend(args.into_iter().map(|a| a.as_ref().to_owned()));
        self
    }

    /// Sets `key` in its environment.
    pub fn env(mut self, key: &str, value: impl AsRef<OsStr>) -> Self {
        self.envs
            .push((key.into(), Some(value.as_ref().to_owned())));
        self
    }

    /// Takes `key` out of its environment.
    pub fn env_remove(mut self, key: &str) -> Self {
        self.envs.push((key.into(), None));
        self
    }

    /// Lowers its descriptor limit (soft and hard) to `n`, in the child only.
    pub fn nofile(mut self, n: u64) -> Self {
        self.nofile = Some(n);
        self
    }

    /// Sends its log to `stderr` (a pipe the test reads, say) instead of
    /// the file [`Serve::log`] reads.
    pub fn stderr(mut self, stderr: impl Into<Stdio>) -> Self {
        self.stderr = Some(stderr.into());
        self
    }

    /// Starts it and waits for the address it listens on.
    pub fn start(self) -> Serve {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("serve.log");
        let mut cmd = crate::fibregrasp();
        cmd.args(["serve", "--listen", "127.0.0.1:0"]);
        if let Some(text) = &self.config {
            let path = dir.path().join("fibregrasp.toml");
            std::fs::write(&path, text).unwrap();
            cmd.arg("--config").arg(path);
        }
        cmd.args(&self.args).stdout(Stdio::piped());
        for (key, value) in &self.envs {
            match value {
                Some(value) => cmd.env(key, value),
                None => cmd.env_remove(key),
            };
        }
        let logged = self.stderr.is_none();
        cmd.stderr(match self.stderr {
            Some(s) => s,
            None => std::fs::File::create(&log).unwrap().into(),
        });
        if let Some(n) = self.nofile {
            // SAFETY: only setrlimit, async-signal-safe, between fork and exec.
            unsafe {
                cmd.pre_exec(move || {
                    let lim = libc::rlimit {
                        rlim_cur: n as libc::rlim_t,
                        rlim_max: n as libc::rlim_t,
                    };
                    if libc::setrlimit(libc::RLIMIT_NOFILE, &lim) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    Ok(())
                });
            }
        }
        let mut child = cmd.spawn().unwrap();
        let out = BufReader::new(child.stdout.take().unwrap());
        let mut serve = Serve {
            child,
            addr: SocketAddr::from(([127, 0, 0, 1], 0)),
            out,
            log: logged.then_some(log),
            _dir: dir,
        };
        serve.addr = serve.printed("listening on ", "");
        serve
    }
}

/// `fibregrasp serve` running, its log in a file of its own unless sent
/// elsewhere; killed when dropped.
pub struct Serve {
    /// The process.
    pub child: Child,
    /// Where its TCP server listens.
    pub addr: SocketAddr,
    /// What it prints after the TCP address (kept open: a closed pipe would
    /// fail its next line).
    out: BufReader<ChildStdout>,
    /// Its log, unless sent elsewhere.
    log: Option<PathBuf>,
    /// Its configuration and log.
    _dir: tempfile::TempDir,
}

impl Serve {
    /// A builder of `fibregrasp serve --listen 127.0.0.1:0`.
    pub fn builder() -> ServeBuilder {
        ServeBuilder::default()
    }

    /// The address of the next line it prints, between `prefix` and `suffix`.
    fn printed(&mut self, prefix: &str, suffix: &str) -> SocketAddr {
        let mut line = String::new();
        self.out.read_line(&mut line).unwrap();
        line.trim()
            .strip_prefix(prefix)
            .and_then(|a| a.strip_suffix(suffix))
            .unwrap_or_else(|| panic!("serve printed {line:?}; log: {}", self.log()))
            .parse()
            .unwrap()
    }

    /// The live page's address, from the line it prints next (with the
    /// page on).
    pub fn web_addr(&mut self) -> SocketAddr {
        self.printed("live view on http://", "/")
    }

    /// The metrics listener's address, from the line it prints after the
    /// page's (with `[metrics] listen` set).
    pub fn metrics_addr(&mut self) -> SocketAddr {
        self.printed("metrics on http://", "/metrics")
    }

    /// A new client.
    pub fn client(&self) -> Client {
        Client::connect(self.addr)
    }

    /// `status`, over a connection of its own.
    pub fn status(&self) -> Value {
        let s = self.client().ask(json!({"cmd": "status"}));
        assert_eq!(s["ok"], true, "{s}");
        s
    }

    /// Asks `status` every 50 ms until `pred` holds (at most `limit`);
    /// returns that one.
    #[track_caller]
    pub fn wait_status(&self, limit: Duration, what: &str, pred: impl Fn(&Value) -> bool) -> Value {
        wait_until_every(limit, Duration::from_millis(50), what, || {
            let s = self.status();
            match pred(&s) {
                true => Ok(s),
                false => Err(s),
            }
        })
    }

    /// What it has logged so far (empty when its log went elsewhere).
    pub fn log(&self) -> String {
        self.log
            .as_ref()
            .map(|p| std::fs::read_to_string(p).unwrap_or_default())
            .unwrap_or_default()
    }

    /// Sends it signal `sig`.
    pub fn signal(&self, sig: libc::c_int) {
        // SAFETY: a signal to our own child.
        assert_eq!(
            unsafe { libc::kill(self.child.id() as libc::pid_t, sig) },
            0
        );
    }

    /// Sends SIGTERM.
    pub fn terminate(&self) {
        self.signal(libc::SIGTERM);
    }

    /// Whether it still runs.
    pub fn running(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    /// Waits (up to `limit`) for the process to exit.
    #[track_caller]
    pub fn wait_exit(&mut self, limit: Duration) -> std::process::ExitStatus {
        let child = &mut self.child;
        wait_until(limit, "the process to exit", || {
            child.try_wait().unwrap().ok_or("still running")
        })
    }
}

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A newline-delimited JSON client: the protocol's [`protocol::Client`]
/// with a read timeout of [`READ_TIMEOUT`], failing the test where the
/// library returns an error. Its `reader` and `writer` are the library
/// client's, for tests of the framing.
pub struct Client(protocol::Client);

impl std::ops::Deref for Client {
    type Target = protocol::Client;
    fn deref(&self) -> &protocol::Client {
        &self.0
    }
}

impl std::ops::DerefMut for Client {
    fn deref_mut(&mut self) -> &mut protocol::Client {
        &mut self.0
    }
}

impl Client {
    /// Connects to `addr`, waiting at most [`READ_TIMEOUT`] for each line.
    pub fn connect(addr: SocketAddr) -> Client {
        Client::from_stream(TcpStream::connect(addr).unwrap())
    }

    /// A client over an open connection.
    pub fn from_stream(s: TcpStream) -> Client {
        let c = protocol::Client::from_stream(s).unwrap();
        c.set_read_timeout(Some(READ_TIMEOUT)).unwrap();
        Client(c)
    }

    /// Sends bytes as they are.
    pub fn send_raw(&mut self, bytes: &[u8]) {
        self.0.send_raw(bytes).unwrap();
    }

    /// The next line, as JSON.
    pub fn read(&mut self) -> Value {
        match self.0.read() {
            Ok(answer) => answer.doc,
            Err(ClientError::Closed) => panic!("connection closed"),
            Err(e) => panic!("{e} ({e:?})"),
        }
    }

    /// One request and its answer.
    pub fn ask(&mut self, request: Value) -> Value {
        self.0.send(&request).unwrap();
        self.read()
    }

    /// Whether the server closed the connection (reads to the end first).
    pub fn closed(&mut self) -> bool {
        let mut rest = Vec::new();
        self.0.reader.read_to_end(&mut rest).is_ok()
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
