//! The `fibregrasp serve` process under a hostile or buggy neighbour: a
//! hang-up signal, a low descriptor limit, replay files swapped for a FIFO
//! or deleted. Each test runs the service as a child process (so its limits
//! and signals are its own) on 127.0.0.1, with its log captured.

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, TcpStream};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::helpers::{scenes, Client};

/// `fibregrasp serve --listen 127.0.0.1:0 ARGS...` with its log in a file
/// and, when given, its descriptor limit (soft and hard) lowered to `nofile`
/// in the child only; killed when dropped.
struct ServeChild {
    child: Child,
    addr: SocketAddr,
    /// What it prints after the address (kept open: a closed pipe would
    /// fail its next line).
    out: BufReader<ChildStdout>,
    log: PathBuf,
    _dir: tempfile::TempDir,
}

impl ServeChild {
    fn start(args: &[&str], nofile: Option<u64>) -> ServeChild {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("serve.log");
        let mut cmd = crate::fibregrasp();
        cmd.args(["serve", "--listen", "127.0.0.1:0"])
            .args(args)
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&log).unwrap());
        if let Some(n) = nofile {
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
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        let addr = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| {
                panic!(
                    "serve printed {line:?}; log: {}",
                    std::fs::read_to_string(&log).unwrap_or_default()
                )
            })
            .parse()
            .unwrap();
        ServeChild {
            child,
            addr,
            out,
            log,
            _dir: dir,
        }
    }

    fn client(&self) -> Client {
        Client::connect(self.addr)
    }

    /// The page's address, from the line serve prints after the TCP one.
    fn web_addr(&mut self) -> SocketAddr {
        let mut line = String::new();
        self.out.read_line(&mut line).unwrap();
        line.trim()
            .strip_prefix("live view on http://")
            .and_then(|a| a.strip_suffix('/'))
            .unwrap_or_else(|| panic!("serve printed {line:?}; log: {}", self.log()))
            .parse()
            .unwrap()
    }

    fn status(&self) -> Value {
        let s = self.client().ask(json!({"cmd": "status"}));
        assert_eq!(s["ok"], true, "{s}");
        s
    }

    fn signal(&self, sig: libc::c_int) {
        // SAFETY: a signal to our own child.
        assert_eq!(
            unsafe { libc::kill(self.child.id() as libc::pid_t, sig) },
            0
        );
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap()
    }

    fn wait_exit(&mut self, limit: Duration) -> ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s;
            }
            assert!(start.elapsed() < limit, "still running after {limit:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Asks `status` until `pred` holds (at most `limit`); returns the last one.
    fn wait_status(&self, limit: Duration, what: &str, pred: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + limit;
        loop {
            let s = self.status();
            if pred(&s) {
                return s;
            }
            assert!(Instant::now() < deadline, "{what}: {s}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for ServeChild {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn analysed(s: &Value) -> u64 {
    s["frames"]["analysed"].as_u64().unwrap()
}

fn skipped(s: &Value) -> u64 {
    s["frames"]["skipped"].as_u64().unwrap()
}

fn state(s: &Value) -> &str {
    s["source"]["state"].as_str().unwrap()
}

/// Reads a subscriber's lines until a result after frame `after` (any
/// result when `None`); returns its frame number.
fn next_result(sub: &mut Client, after: Option<u64>) -> u64 {
    loop {
        let line = sub.read();
        assert_eq!(line["ok"], true, "{line}");
        if let Some(seq) = line["frame"]["seq"].as_u64() {
            if after.is_none_or(|a| seq > a) {
                return seq;
            }
        }
    }
}

/// A configuration replaying `dir` at 20 fps with a watchdog of `watchdog_ms`.
fn replay_config(dir: &Path, watchdog_ms: u32) -> PathBuf {
    let path = dir.join("fibregrasp.toml");
    std::fs::write(
        &path,
        format!(
            "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\nwatchdog_ms = {watchdog_ms}\n",
            dir.join("frames")
        ),
    )
    .unwrap();
    path
}

/// `n` small scenes in `dir/frames`.
fn frames(dir: &Path, n: u64) -> Vec<PathBuf> {
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    scenes(&frames, n, (160, 120))
}

#[test]
fn sighup_is_logged_and_ignored_and_sigterm_still_ends_with_0_and_the_shutdown_line() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2);
    let mut serve = ServeChild::start(
        &[
            "--replay",
            dir.path().join("frames").to_str().unwrap(),
            "--fps",
            "20",
        ],
        None,
    );
    let mut sub = serve.client();
    let ack = sub.ask(json!({"cmd": "subscribe"}));
    assert_eq!(ack["subscribed"], true, "{ack}");
    let seq = next_result(&mut sub, None);

    serve.signal(libc::SIGHUP);
    serve.signal(libc::SIGHUP);
    // Still there: answering, and the subscriber still receiving.
    let deadline = Instant::now() + Duration::from_secs(10);
    while !serve.log().contains("SIGHUP ignored") {
        assert!(Instant::now() < deadline, "{}", serve.log());
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(serve.child.try_wait().unwrap().is_none(), "SIGHUP ended it");
    assert_eq!(state(&serve.status()), "running");
    let later = next_result(&mut sub, Some(seq));
    next_result(&mut sub, Some(later));

    serve.signal(libc::SIGTERM);
    loop {
        let line = sub.read();
        if line["event"] == "shutdown" {
            break;
        }
        assert!(line["frame"].is_object(), "{line}");
    }
    let status = serve.wait_exit(Duration::from_secs(10));
    assert_eq!(status.code(), Some(0), "{status:?}: {}", serve.log());
}

#[test]
fn a_replay_played_once_leaves_the_service_up_and_sigterm_ends_it_with_0() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2);
    let mut serve = ServeChild::start(
        &[
            "--replay",
            dir.path().join("frames").to_str().unwrap(),
            "--fps",
            "50",
            "--once",
        ],
        None,
    );
    serve.wait_status(Duration::from_secs(20), "the replay to finish", |s| {
        state(s) == "stopped" && analysed(s) + skipped(s) >= 2
    });
    // Finished on purpose: the process stays up and answers.
    std::thread::sleep(Duration::from_millis(600));
    assert!(serve.child.try_wait().unwrap().is_none(), "{}", serve.log());
    assert_eq!(state(&serve.status()), "stopped");
    serve.signal(libc::SIGTERM);
    let status = serve.wait_exit(Duration::from_secs(10));
    assert_eq!(status.code(), Some(0), "{status:?}: {}", serve.log());
}

#[test]
fn under_a_low_descriptor_limit_max_clients_is_lowered_and_the_replay_keeps_its_files() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 3);
    let cfg = dir.path().join("fibregrasp.toml");
    std::fs::write(
        &cfg,
        format!(
            "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\n[server]\nmax_clients = 256\n",
            dir.path().join("frames")
        ),
    )
    .unwrap();
    // 200 descriptors, soft and hard: 256 clients would exhaust them.
    let mut serve = ServeChild::start(&["--config", cfg.to_str().unwrap()], Some(200));
    let log = serve.log();
    assert!(
        log.contains("server.max_clients lowered from 256 to 136")
            && log.contains("descriptor limit (RLIMIT_NOFILE) is 200"),
        "{log}"
    );
    let first = serve.wait_status(Duration::from_secs(20), "a first result", |s| {
        analysed(s) >= 1
    });
    // Every place taken by an idle client.
    let idle: Vec<TcpStream> = (0..136)
        .map(|_| TcpStream::connect(serve.addr).unwrap())
        .collect();
    let connected = |s: &serde_json::Value| s["clients"]["connected"].as_u64().unwrap_or(0);
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let s = serve.client().ask(json!({"cmd": "status"}));
        if connected(&s) >= 136 {
            break;
        }
        assert!(Instant::now() < deadline, "{s}");
        std::thread::sleep(Duration::from_millis(50));
    }
    // Then more than the descriptors could hold were they all kept: each
    // newcomer is served, the longest idle making room (one after the
    // other: an evicted connection holds its descriptor until its line is
    // written), and the service never holds more than its limit.
    let mut served: Vec<Client> = Vec::new();
    for _ in 0..114 {
        let mut c = serve.client();
        let answer = c.ask(json!({"cmd": "status"}));
        assert_eq!(answer["ok"], true, "{answer}");
        assert!(connected(&answer) <= 137, "{answer}");
        served.push(c);
    }
    let after = serve.client().ask(json!({"cmd": "status"}));
    assert!(
        after["clients"]["evicted"].as_u64().unwrap() >= 100,
        "{after}"
    );
    assert_eq!(after["clients"]["refused"], 0, "{after}");
    // Meanwhile the replay opens its files as ever: frames keep coming, none
    // skipped for want of a descriptor.
    let before = serve.client().ask(json!({"cmd": "status"}));
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let s = serve.client().ask(json!({"cmd": "status"}));
        assert_eq!(skipped(&s), 0, "{s}");
        if analysed(&s) >= analysed(&before) + 10 {
            break;
        }
        assert!(Instant::now() < deadline, "{s}");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        !serve.log().contains("Too many open files"),
        "{}",
        serve.log()
    );
    assert!(analysed(&first) >= 1);
    drop((idle, served));
    serve.signal(libc::SIGTERM);
    let status = serve.wait_exit(Duration::from_secs(10));
    assert_eq!(status.code(), Some(0), "{status:?}");
}

#[test]
fn a_replay_file_swapped_for_a_fifo_is_skipped_by_name_and_frames_keep_coming() {
    let dir = tempfile::tempdir().unwrap();
    let files = frames(dir.path(), 3);
    let cfg = replay_config(dir.path(), 3000);
    let serve = ServeChild::start(&["--config", cfg.to_str().unwrap()], None);
    serve.wait_status(Duration::from_secs(20), "a first result", |s| {
        analysed(s) >= 1
    });
    // Listed as a file at start; a FIFO nobody writes to from now on.
    std::fs::remove_file(&files[1]).unwrap();
    let c = std::ffi::CString::new(files[1].to_str().unwrap()).unwrap();
    // SAFETY: a plain system call with a valid path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let swapped = serve.status();
    let s = serve.wait_status(Duration::from_secs(20), "the FIFO skipped twice", |s| {
        skipped(s) >= skipped(&swapped) + 2 && analysed(s) >= analysed(&swapped) + 4
    });
    assert_eq!(state(&s), "running", "{s}");
    let last = s["source"]["stats"]["last_skipped"].as_str().unwrap();
    assert!(
        last.contains("scene0001.png") && last.contains("FIFO"),
        "{s}"
    );
    let log = serve.log();
    assert!(
        log.lines().any(|l| l.contains("frame skipped")
            && l.contains("scene0001.png")
            && l.contains("FIFO")),
        "{log}"
    );
}

#[test]
fn a_replay_with_every_file_deleted_is_stalled_within_its_watchdog_and_runs_again_when_they_are_back(
) {
    let dir = tempfile::tempdir().unwrap();
    let files = frames(dir.path(), 3);
    let saved: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let cfg = replay_config(dir.path(), 1000);
    let serve = ServeChild::start(&["--config", cfg.to_str().unwrap()], None);
    serve.wait_status(Duration::from_secs(20), "a first result", |s| {
        analysed(s) >= 1 && state(s) == "running"
    });
    for f in &files {
        std::fs::remove_file(f).unwrap();
    }
    let deleted = Instant::now();
    let s = serve.wait_status(Duration::from_secs(20), "stalled", |s| {
        state(s) == "stalled"
    });
    let took = deleted.elapsed();
    assert!(
        took <= Duration::from_millis(2000),
        "stalled after {took:?}"
    );
    let why = s["source"]["message"].as_str().unwrap();
    assert!(
        why.contains("watchdog_ms") && why.contains("No such file"),
        "{s}"
    );
    let latest = serve.client().ask(json!({"cmd": "latest"}));
    assert_eq!(latest["fresh"], false, "{latest}");
    assert_eq!(latest["source_state"], "stalled", "{latest}");

    // Stalled for a while: the skips are counted, but not each logged.
    let before = serve.status();
    let s = serve.wait_status(Duration::from_secs(20), "more skips", |s| {
        skipped(s) >= skipped(&before) + 20
    });
    assert_eq!(state(&s), "stalled");
    let skip_lines = serve
        .log()
        .lines()
        .filter(|l| l.contains("frame skipped"))
        .count();
    assert!(
        skip_lines <= 3 && skipped(&s) >= 20,
        "{skip_lines} lines for {} skips:\n{}",
        skipped(&s),
        serve.log()
    );

    for (f, bytes) in files.iter().zip(&saved) {
        std::fs::write(f, bytes).unwrap();
    }
    serve.wait_status(Duration::from_secs(20), "running again", |s| {
        state(s) == "running" && analysed(s) > analysed(&before)
    });
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let latest = serve.client().ask(json!({"cmd": "latest"}));
        if latest["fresh"] == true {
            assert_eq!(latest["source_state"], "running", "{latest}");
            break;
        }
        assert!(Instant::now() < deadline, "{latest}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn two_instances_of_one_configuration_serve_side_by_side_on_ports_of_their_own() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2);
    // A configuration with the page on 8080, as the demo's: each instance
    // is given another address for it (never 8080 itself, which may be taken).
    let config = replay_config(dir.path(), 0);
    let mut text = std::fs::read_to_string(&config).unwrap();
    text.push_str("[web]\nenabled = true\nlisten = \"127.0.0.1:8080\"\n");
    std::fs::write(&config, text).unwrap();
    let config = config.to_str().unwrap();
    // `--web` is the flag's short name.
    let mut serves: Vec<ServeChild> = ["--web-listen", "--web"]
        .into_iter()
        .map(|flag| ServeChild::start(&["--config", config, flag, "127.0.0.1:0"], None))
        .collect();
    let webs: Vec<SocketAddr> = serves.iter_mut().map(|s| s.web_addr()).collect();
    assert_ne!(serves[0].addr, serves[1].addr);
    assert_ne!(webs[0], webs[1]);
    for (serve, web) in serves.iter().zip(&webs) {
        assert!(web.ip().is_loopback() && web.port() != 8080, "{web}");
        serve.wait_status(Duration::from_secs(20), "frames analysed", |s| {
            analysed(s) > 0
        });
        let (code, _, body) = crate::server::snapshot::http_get(*web, "/status.json");
        assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
        let page: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(page["source"]["kind"], "replay", "{page}");
        // The replay's configured rate, as the page's counters show it.
        assert_eq!(page["source"]["stats"]["fps"], 20.0, "{page}");
    }
}

#[test]
fn a_port_in_use_fails_at_once_naming_it_without_opening_the_source() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2);
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let taken_addr = taken.local_addr().unwrap().to_string();
    let replay = replay_config(dir.path(), 0);
    let mut configs = vec![("replay", replay.clone())];
    if cfg!(feature = "gige") {
        // A camera by address on loopback: with the port refused first,
        // nothing is ever sent to it.
        let gige = dir.path().join("gige.toml");
        std::fs::write(
            &gige,
            "[source]\nkind = \"gige\"\n\n[source.gige]\naddress = \"127.0.0.1\"\n",
        )
        .unwrap();
        configs.push(("gige", gige));
    }
    let mut cases: Vec<(&str, PathBuf, Vec<&str>, &str)> = configs
        .into_iter()
        .map(|(kind, config)| (kind, config, vec!["--listen", &taken_addr], "server.listen"))
        .collect();
    // The page's port in use, the TCP port free.
    cases.push((
        "replay",
        replay,
        vec!["--listen", "127.0.0.1:0", "--web-listen", &taken_addr],
        "web.listen",
    ));
    for (kind, config, flags, key) in cases {
        let t0 = Instant::now();
        let out = crate::fibregrasp()
            .args(["serve", "--config", config.to_str().unwrap()])
            .args(&flags)
            .env("RUST_LOG", "debug")
            .output()
            .unwrap();
        let took = t0.elapsed();
        let log = crate::stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{kind} {flags:?}: {log}");
        assert!(
            log.contains(&format!("{key}: cannot listen on {taken_addr}")),
            "{kind} {flags:?}: the error does not name {key} and {taken_addr}: {log}"
        );
        assert!(
            !log.contains("source open") && !log.contains("camera"),
            "{kind} {flags:?}: the source was opened before the port was refused: {log}"
        );
        assert!(
            crate::stdout(&out).is_empty(),
            "{kind}: {}",
            crate::stdout(&out)
        );
        // At once: no camera timeout or replay scan before the refusal
        // (generous for a loaded machine).
        assert!(
            took < Duration::from_secs(10),
            "{kind} {flags:?}: took {took:?}"
        );
    }
    drop(taken);
}
