//! Subscriptions over real TCP on 127.0.0.1: consecutive frames in order,
//! a stalled subscriber that delays no other, a subscriber that stops
//! reading (closed as lagging, and never reading old results as fresh),
//! requests sent on a subscription, and the example Python client.

use std::io::{BufRead, Read};
use std::net::TcpStream;
use std::os::fd::AsRawFd;
use std::path::Path;
use std::process::Stdio;
use std::sync::atomic::Ordering;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::config::ServerConfig;
use fibregrasp::contract::{AnalysisResult, FibreObject, Status};
use image::GrayImage;
use serde_json::{json, Value};

use crate::helpers::{code, scenes, wait_until, Client, Service, Setup};

/// A looping replay of two small scenes at 20 fps with `server` and
/// `[pipeline] stale_after_ms`.
fn service_stale_after(dir: &Path, server: ServerConfig, stale_after_ms: u64) -> Service {
    let mut setup = Setup {
        analyze: None,
        ..Setup::server(server)
    };
    setup.config.pipeline.stale_after_ms = stale_after_ms;
    Service::replay(scenes(dir, 2, (320, 256)), 20.0, false, setup)
}

#[test]
fn subscribe_receives_consecutive_frames_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 4, (320, 256));
    let svc = Service::replay(files, 30.0, false, Setup::default());
    let mut c = svc.client();
    let ack = c.ask(json!({"cmd": "subscribe"}));
    assert_eq!(ack["subscribed"], true, "{ack}");
    let mut seqs = Vec::new();
    for _ in 0..15 {
        let r = c.read();
        assert_eq!(r["ok"], true);
        assert_eq!(r["skipped"], 0, "{}", r["skipped"]);
        seqs.push(r["frame"]["seq"].as_u64().unwrap());
    }
    let first = seqs[0];
    assert_eq!(seqs, (first..first + 15).collect::<Vec<_>>());
}

/// A stand-in analysis with a fat result (long lines), to fill socket buffers fast.
fn fat(img: &GrayImage, p: &AnalysisParams) -> AnalysisResult {
    let mut r = fibregrasp::analysis::analyze(img, p);
    let skeleton = (0..20_000).map(|i| [i, i]).collect();
    r.objects.push(FibreObject::new(
        0,
        Status::TooLong,
        [0, 0, 1, 1],
        1,
        skeleton,
    ));
    r
}

#[test]
fn a_stalled_subscriber_does_not_delay_another() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 2, (320, 256));
    let svc = Service::replay(files, 30.0, false, {
        let mut setup = Setup::server(ServerConfig {
            subscriber_queue: 16,
            ..Default::default()
        });
        setup.analyze = Some(fat);
        setup.config.pipeline.channel_capacity = 8;
        setup
    });
    // Stalled: subscribes, then reads nothing; its socket buffers fill up.
    let mut stalled = svc.client();
    stalled.ask(json!({"cmd": "subscribe"}));
    let mut healthy = svc.client();
    healthy.ask(json!({"cmd": "subscribe"}));
    let (mut last, mut gaps) = (None, 0);
    for _ in 0..100 {
        let r = healthy.read();
        let seq = r["frame"]["seq"].as_u64().unwrap();
        if let Some(prev) = last {
            assert!(seq > prev, "{seq} after {prev}");
            gaps += seq - prev - 1;
        }
        last = Some(seq);
        // It never missed a result by its own queue ...
        assert_eq!(r["skipped"], 0, "{}", r["skipped"]);
        // ... and was not held back by the stalled one (whose queue would
        // make it ever later); the bound leaves room for a loaded machine.
        assert!(
            r["age_ms"].as_f64().unwrap() < 5000.0,
            "late: {}",
            r["age_ms"]
        );
    }
    // 100 fat results (about 0.25 MB each) did not all fit into the stalled
    // client's buffers: once it reads again it learns it skipped frames, or
    // (stalled beyond `server.subscriber_lag_ms`) that it was closed as
    // lagging.
    let (mut skipped, mut lagging) = (0, false);
    for _ in 0..200 {
        let r = stalled.read();
        if r["ok"] == false {
            assert_eq!(code(&r), "lagging");
            lagging = true;
            break;
        }
        skipped += r["skipped"].as_u64().unwrap_or(0);
        if skipped > 0 {
            break;
        }
    }
    assert!(
        skipped > 0 || lagging,
        "the stalled subscriber never skipped"
    );
    // Every frame the healthy subscriber did not see was one the pipeline
    // dropped (the analysis behind on a busy machine), none was its queue's.
    let counts = svc.hub.counts();
    assert!(gaps <= counts.dropped, "{gaps} missed, {counts:?}");
}

fn now_unix_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        * 1e3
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

fn pause_subscriber(svc: &Service, stale_after_ms: u64) -> Pause {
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
    let svc = Service::replay(
        scenes(dir.path(), 2, (320, 256)),
        20.0,
        false,
        Setup::default(),
    );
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
    let svc = Service::replay(
        scenes(dir.path(), 2, (320, 256)),
        20.0,
        false,
        Setup::default(),
    );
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
    let status = wait_until(Duration::from_secs(30), "client.py to end", || {
        child.try_wait().unwrap().ok_or("client.py hung")
    });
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
