//! Signals to `fibregrasp serve` and what systemd is told: a hang-up is
//! logged and ignored; SIGTERM ends it with 0, quickly, with a last line
//! to every subscriber and to a client waiting in `latest`, after READY and
//! STOPPING for systemd; a replay played once leaves it up until then.

use std::time::{Duration, Instant};

use serde_json::json;

use super::{analysed, frames, serve, skipped, state};
use crate::helpers::{scenes, wait_until, Client, Serve};

#[test]
fn sighup_is_logged_and_ignored_and_sigterm_still_ends_with_0_and_the_shutdown_line() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2);
    let mut serve = serve()
        .arg("--replay")
        .arg(dir.path().join("frames"))
        .args(["--fps", "20"])
        .start();
    let mut sub = serve.client();
    let ack = sub.ask(json!({"cmd": "subscribe"}));
    assert_eq!(ack["subscribed"], true, "{ack}");
    let seq = next_result(&mut sub, None);

    serve.signal(libc::SIGHUP);
    serve.signal(libc::SIGHUP);
    // Still there: answering, and the subscriber still receiving.
    wait_until(
        Duration::from_secs(10),
        "`SIGHUP ignored` in the log",
        || match serve.log() {
            log if log.contains("SIGHUP ignored") => Ok(()),
            log => Err(log),
        },
    );
    assert!(serve.running(), "SIGHUP ended it");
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
    let mut serve = serve()
        .arg("--replay")
        .arg(dir.path().join("frames"))
        .args(["--fps", "50", "--once"])
        .start();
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

#[test]
fn sigterm_stops_the_binary_cleanly_and_quickly() {
    use std::os::unix::net::UnixDatagram;
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    scenes(&frames, 3, (640, 512));
    let notify_path = dir.path().join("notify.sock");
    let manager = UnixDatagram::bind(&notify_path).unwrap();
    manager
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut serve = Serve::builder()
        .args(["--fps", "20", "--replay"])
        .arg(&frames)
        .env("NOTIFY_SOCKET", &notify_path)
        .env("RUST_LOG", "warn")
        .start();
    // READY comes once the port is bound.
    let mut buf = [0u8; 512];
    let n = manager.recv(&mut buf).unwrap();
    let ready = String::from_utf8_lossy(&buf[..n]).to_string();
    assert!(ready.lines().any(|l| l == "READY=1"), "{ready}");
    let mut sub = serve.client();
    sub.ask(json!({"cmd": "subscribe"}));
    let first = sub.read();
    assert_eq!(first["ok"], true);

    let start = Instant::now();
    serve.terminate();
    // The subscriber's last line says the service stops.
    let last = loop {
        let v = sub.read();
        if v.get("event").is_some() {
            break v;
        }
    };
    assert_eq!(last["event"], "shutdown", "{last}");
    assert!(sub.closed());
    let exit = serve.wait_exit(Duration::from_secs(20));
    let took = start.elapsed();
    assert!(exit.success(), "{exit:?}");
    // Within 2 s on an idle machine; the bound is for a loaded one.
    assert!(took < Duration::from_secs(10), "took {took:?}");
    // systemd was told it is stopping.
    let mut said_stopping = false;
    while let Ok(n) = manager.recv(&mut buf) {
        if String::from_utf8_lossy(&buf[..n])
            .lines()
            .any(|l| l == "STOPPING=1")
        {
            said_stopping = true;
            break;
        }
    }
    assert!(said_stopping);
}

#[test]
fn a_client_waiting_in_latest_gets_the_shutdown_line_at_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    scenes(&frames, 2, (320, 256));
    let mut serve = Serve::builder()
        .config(format!(
            "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 2.0\n\
             [server]\nlatest_wait_timeout_ms = 120000\n",
            frames.display().to_string()
        ))
        .start();
    let mut c = serve.client();
    assert_eq!(c.ask(json!({"cmd": "status"}))["ok"], true);
    // No frame will ever be that new: the request waits (120 s at most).
    c.send_raw(format!("{}\n", json!({"cmd": "latest", "min_seq": 1u64 << 60})).as_bytes());
    // Time for the server to read the request (nothing tells a client it waits).
    std::thread::sleep(Duration::from_millis(500));
    let start = Instant::now();
    serve.terminate();
    let last = c.read();
    assert_eq!(last["event"], "shutdown", "{last}");
    assert_eq!(last["ok"], true, "{last}");
    assert!(c.closed());
    assert!(serve.wait_exit(Duration::from_secs(20)).success());
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{:?}",
        start.elapsed()
    );
}
