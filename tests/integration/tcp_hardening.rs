//! The TCP service against a hostile or buggy local program, over real TCP
//! on 127.0.0.1: accepts failing for want of descriptors, a thousand silent
//! connections, hundreds of subscribers that never read, a tight
//! connect–request–close loop, a subscriber that stops reading (and must
//! not read old results as fresh), requests sent on a subscription, and the
//! example Python client.

use std::io::{BufRead, BufReader, Read};
use std::net::{SocketAddr, TcpStream};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use fibregrasp::config::{PipelineConfig, RawConfig, ServerConfig, SourceKind};
use fibregrasp::imageio::ImageLimits;
use fibregrasp::service::{LocalService, Service as Wired};
use fibregrasp::source::replay::ReplaySource;
use serde_json::{json, Value};

use crate::helpers::{self, code, Client, Service, Setup};

fn scenes(dir: &Path, n: u64) -> Vec<PathBuf> {
    helpers::scenes(dir, n, (320, 256))
}

/// A looping replay at 20 fps with `server`.
fn service(dir: &Path, server: ServerConfig) -> Service {
    Service::replay(
        scenes(dir, 2),
        20.0,
        false,
        Setup {
            server,
            ..Setup::default()
        },
    )
}

/// The same with `[pipeline] stale_after_ms` too (the shared helper keeps
/// the default).
fn service_stale_after(dir: &Path, server: ServerConfig, stale_after_ms: u64) -> LocalService {
    let cfg = RawConfig {
        server,
        pipeline: PipelineConfig {
            stale_after_ms,
            ..PipelineConfig::default()
        },
        ..RawConfig::default()
    };
    let source =
        ReplaySource::from_files(scenes(dir, 2), 20.0, false, ImageLimits::default()).unwrap();
    Wired::builder(&cfg.validate().unwrap())
        .source(SourceKind::Replay, Box::new(source))
        .without_tracking()
        .build()
        .unwrap()
        .start_local()
        .unwrap()
}

/// Waits up to `limit` for `cond`, failing with `what`.
fn wait_for(limit: Duration, what: &str, mut cond: impl FnMut() -> bool) {
    let deadline = Instant::now() + limit;
    while !cond() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Connects, asks `status`, and returns how long the answer took.
fn status_takes(addr: SocketAddr) -> Duration {
    let t = Instant::now();
    let r = Client::connect(addr).ask(json!({"cmd": "status"}));
    assert_eq!(r["ok"], true, "{r}");
    t.elapsed()
}

fn now_unix_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        * 1e3
}

#[test]
fn accept_errors_never_end_the_service_and_clients_are_served_once_descriptors_free() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("serve.log");
    let mut cmd = crate::fibregrasp();
    cmd.args(["serve", "--sim", "--listen", "127.0.0.1:0"])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(&log).unwrap());
    let mut child = cmd.spawn().unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let addr: SocketAddr = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap_or_else(|| panic!("serve printed {line:?}"))
        .parse()
        .unwrap();
    struct Kill(std::process::Child);
    impl Drop for Kill {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut child = Kill(child);
    status_takes(addr);
    // The limits were sized at start-up; now all descriptors but 12 are
    // gone, as if taken by something else (the child only).
    crate::helpers::leave_spare_descriptors(child.0.id(), 12);
    // Fill every descriptor: connections the kernel completes but the
    // server cannot accept.
    let held: Vec<Client> = (0..60).map(|_| Client::connect(addr)).collect();
    let mut waiting = Client::connect(addr);
    waiting
        .reader
        .get_ref()
        .set_read_timeout(Some(Duration::from_millis(1500)))
        .unwrap();
    waiting.send_raw(b"{\"cmd\":\"status\"}\n");
    let mut probe = String::new();
    assert!(
        waiting.reader.read_line(&mut probe).is_err(),
        "answered with no descriptor free: {probe:?}"
    );
    wait_for(
        Duration::from_secs(10),
        "`accept failed` in the log",
        || {
            std::fs::read_to_string(&log)
                .unwrap_or_default()
                .contains("accept failed")
        },
    );
    // Free them: the waiting client is answered within about the longest
    // back-off (1 s), and the service never stopped.
    let freed = Instant::now();
    drop(held);
    waiting
        .reader
        .get_ref()
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let r = waiting.read();
    let took = freed.elapsed();
    assert_eq!(r["ok"], true, "{r}");
    eprintln!("answered {took:?} after the descriptors came free");
    assert!(
        took < Duration::from_secs(5),
        "answered only after {took:?}"
    );
    assert!(child.0.try_wait().unwrap().is_none(), "the service exited");
    status_takes(addr);
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(!text.contains("accept loop failed"), "{text}");
    // Rate-limited: not a line per retry.
    let warnings = text.matches("accept failed").count();
    assert!(warnings <= 3, "{warnings} warnings:\n{text}");
}

#[test]
fn a_thousand_silent_connections_do_not_keep_a_new_client_out() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let svc = service(
        dir.path(),
        ServerConfig {
            max_clients: 256,
            ..Default::default()
        },
    );
    let silent: Vec<TcpStream> = (0..1000)
        .map(|_| TcpStream::connect(svc.addr).unwrap())
        .collect();
    // Every one accepted: 744 of them evicted to make room for later ones.
    wait_for(Duration::from_secs(30), "1,000 accepted", || {
        svc.clients.evicted.load(Ordering::Relaxed) >= 744
    });
    let took = status_takes(svc.addr);
    eprintln!("status answered in {took:?} with 1,000 silent connections held");
    assert!(took < Duration::from_secs(3), "status took {took:?}");
    assert_eq!(svc.clients.refused.load(Ordering::Relaxed), 0);
    // The first ones (the longest idle) were told why.
    let mut first = Client::from_stream(silent[0].try_clone().unwrap());
    let e = first.read();
    assert_eq!(code(&e), "evicted");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("256"),
        "{e}"
    );
    assert!(first.closed());
    // And the newest are still served.
    let mut last = Client::from_stream(silent[999].try_clone().unwrap());
    assert_eq!(last.ask(json!({"cmd": "status"}))["ok"], true);
    assert!(svc.clients.connected.load(Ordering::Relaxed) <= 256);
}

#[test]
fn subscribers_that_never_read_do_not_keep_a_new_client_out() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let svc = service(
        dir.path(),
        ServerConfig {
            max_clients: 256,
            ..Default::default()
        },
    );
    svc.wait_for_results(1);
    let subscribers: Vec<Client> = (0..300)
        .map(|_| {
            let mut c = Client::connect(svc.addr);
            c.send_raw(b"{\"cmd\":\"subscribe\"}\n");
            c
        })
        .collect();
    wait_for(Duration::from_secs(30), "300 subscriptions", || {
        let c = &svc.clients;
        c.subscribers.load(Ordering::Relaxed) as u64 + c.evicted.load(Ordering::Relaxed) >= 300
    });
    for _ in 0..5 {
        let took = status_takes(svc.addr);
        eprintln!("status answered in {took:?} with 300 non-reading subscribers");
        assert!(took < Duration::from_secs(3), "status took {took:?}");
        std::thread::sleep(Duration::from_millis(300));
    }
    assert_eq!(svc.clients.refused.load(Ordering::Relaxed), 0);
    // Those that never read are, in the end, closed as lagging (or evicted).
    wait_for(Duration::from_secs(30), "the subscribers closed", || {
        svc.clients.subscribers.load(Ordering::Relaxed) == 0
    });
    assert!(svc.clients.lagging.load(Ordering::Relaxed) > 0);
    drop(subscribers);
}

#[test]
fn a_connect_status_close_loop_is_never_refused() {
    let dir = tempfile::tempdir().unwrap();
    let svc = service(
        dir.path(),
        ServerConfig {
            max_clients: 16,
            ..Default::default()
        },
    );
    let start = Instant::now();
    let n = 3000;
    for i in 0..n {
        let r = Client::connect(svc.addr).ask(json!({"cmd": "status"}));
        assert_eq!(r["ok"], true, "iteration {i}: {r}");
    }
    let rate = n as f64 / start.elapsed().as_secs_f64();
    eprintln!(
        "{n} connect-status-close in {:?} ({rate:.0}/s)",
        start.elapsed()
    );
    assert_eq!(svc.clients.refused.load(Ordering::Relaxed), 0);
}

/// Sets a socket's receive buffer (the kernel doubles it) and reads back
/// what it holds.
fn set_receive_buffer(s: &TcpStream, bytes: libc::c_int) -> usize {
    let fd = s.as_raw_fd();
    let mut got: libc::c_int = 0;
    let mut len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
    // SAFETY: setsockopt/getsockopt on a socket this test owns, with local ints.
    unsafe {
        libc::setsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&bytes as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        );
        libc::getsockopt(
            fd,
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&mut got as *mut libc::c_int).cast(),
            &mut len,
        );
    }
    got as usize
}

/// A subscriber that stops reading for several times `stale_after_ms`,
/// then reads: the lines it reads marked fresh but older than
/// `stale_after_ms` by its clock, at most what its receive buffer held,
/// and what came after them.
struct Pause {
    /// Results read after the pause, marked fresh, but stale when read.
    stale_as_fresh: usize,
    /// The bound: lines of the shortest length that fit the receive buffer, plus one.
    bound: usize,
    /// Results read fresh and young after those.
    fresh_after: usize,
    /// The error code that ended the connection, if one did.
    ended: Option<String>,
}

fn pause_subscriber(svc: &LocalService, stale_after_ms: u64) -> Pause {
    let s = TcpStream::connect(svc.addr).unwrap();
    let rcvbuf = set_receive_buffer(&s, 8 * 1024);
    let mut c = Client::from_stream(s);
    c.send_raw(b"{\"cmd\":\"subscribe\"}\n");
    assert_eq!(c.read()["subscribed"], true);
    let mut shortest = usize::MAX;
    let read_line = |c: &mut Client| -> Option<(Value, usize)> {
        let mut line = String::new();
        match c.reader.read_line(&mut line) {
            Ok(0) | Err(_) => None,
            Ok(n) => Some((serde_json::from_str(&line).unwrap(), n)),
        }
    };
    // Fresh results while it reads.
    let mut fresh = 0;
    while fresh < 5 {
        let (v, n) = read_line(&mut c).expect("results");
        shortest = shortest.min(n);
        fresh += (v["fresh"] == true) as usize;
    }
    // Long enough to fill its receive buffer (20 results a second of a
    // kilobyte or two) and to lag well past `stale_after_ms` after that.
    std::thread::sleep(Duration::from_millis(stale_after_ms * 10));
    let mut p = Pause {
        stale_as_fresh: 0,
        bound: 0,
        fresh_after: 0,
        ended: None,
    };
    while let Some((v, n)) = read_line(&mut c) {
        if v["ok"] == false {
            p.ended = Some(code(&v).to_string());
            assert!(c.closed());
            break;
        }
        shortest = shortest.min(n);
        let age = now_unix_ms() - v["frame"]["captured_unix_ms"].as_f64().unwrap();
        if v["fresh"] == true && age > stale_after_ms as f64 {
            assert_eq!(p.fresh_after, 0, "a stale line after fresh ones: {age} ms");
            p.stale_as_fresh += 1;
        } else if v["fresh"] == true {
            p.fresh_after += 1;
            if p.fresh_after >= 5 {
                break;
            }
        }
    }
    p.bound = rcvbuf / shortest + 1;
    eprintln!(
        "receive buffer {rcvbuf} B, shortest line {shortest} B: {} stale lines marked fresh \
         (bound {}), {} fresh after, ended {:?}",
        p.stale_as_fresh, p.bound, p.fresh_after, p.ended
    );
    p
}

#[test]
fn a_subscriber_that_stops_reading_is_closed_as_lagging_and_reads_no_more_stale_than_it_buffered() {
    let dir = tempfile::tempdir().unwrap();
    let stale = 300;
    let svc = service_stale_after(
        dir.path(),
        ServerConfig {
            subscriber_lag_ms: stale,
            ..Default::default()
        },
        stale,
    );
    let p = pause_subscriber(&svc, stale);
    assert!(
        p.stale_as_fresh <= p.bound,
        "{} > {}",
        p.stale_as_fresh,
        p.bound
    );
    assert_eq!(p.ended.as_deref(), Some("lagging"));
    assert_eq!(svc.clients.lagging.load(Ordering::Relaxed), 1);
}

#[test]
fn a_subscriber_that_stops_reading_then_reads_fresh_results_again() {
    let dir = tempfile::tempdir().unwrap();
    let stale = 300;
    let svc = service_stale_after(
        dir.path(),
        ServerConfig {
            subscriber_lag_ms: 60_000,
            ..Default::default()
        },
        stale,
    );
    let p = pause_subscriber(&svc, stale);
    assert!(
        p.stale_as_fresh <= p.bound,
        "{} > {}",
        p.stale_as_fresh,
        p.bound
    );
    assert_eq!(p.ended, None);
    assert_eq!(p.fresh_after, 5);
}

#[test]
fn requests_on_a_subscription_are_answered_subscribed() {
    let dir = tempfile::tempdir().unwrap();
    let svc = service(dir.path(), ServerConfig::default());
    let mut c = svc.client();
    assert_eq!(c.ask(json!({"cmd": "subscribe"}))["subscribed"], true);
    c.send_raw(b"{\"cmd\":\"status\"}\nnot json\n");
    let mut answers = 0;
    let mut results_after = 0;
    while results_after < 3 {
        let v = c.read();
        if v["ok"] == false {
            assert_eq!(code(&v), "subscribed", "{v}");
            assert!(v["error"]["message"]
                .as_str()
                .unwrap()
                .contains("another connection"));
            answers += 1;
        } else if answers == 2 {
            assert!(v["frame"]["seq"].is_u64(), "{v}");
            results_after += 1;
        }
    }
}

#[test]
fn the_example_python_client_subscribes_and_checks_freshness() {
    let python = std::process::Command::new("python3")
        .arg("--version")
        .output();
    if !matches!(&python, Ok(o) if o.status.success()) {
        eprintln!("python3 is not available: examples/client.py not run");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let svc = service(dir.path(), ServerConfig::default());
    svc.wait_for_results(1);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/client.py");
    let mut child = std::process::Command::new("python3")
        .arg(&script)
        .arg(svc.addr.to_string())
        .args(["--count", "3", "--timeout-s", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "client.py hung");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut out = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(status.success(), "{status}\n{out}\n{err}");
    assert!(out.starts_with("subscribed"), "{out}");
    let results: Vec<&str> = out.lines().filter(|l| l.starts_with("seq ")).collect();
    assert_eq!(results.len(), 3, "{out}");
    assert!(
        results
            .iter()
            .all(|l| l.contains("age ") && l.contains(": ")),
        "{out}"
    );
}
