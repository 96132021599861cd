//! The log as the person who installs the service reads it: no colour codes
//! in a pipe or the journal, no second timestamp under systemd, and the
//! offline tools' warnings shown.

use std::io::{BufRead, BufReader};
use std::os::fd::{FromRawFd, OwnedFd};
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::helpers::{scenes, Serve};

/// `serve` on a replay of `dir`, its standard error into `stderr`, with
/// `envs`; the caller reads the log.
fn serve(dir: &std::path::Path, stderr: Stdio, envs: &[(&str, String)]) -> Serve {
    let mut serve = Serve::builder()
        .args(["--fps", "20", "--replay"])
        .arg(dir)
        .env("RUST_LOG", "info")
        .env_remove("JOURNAL_STREAM")
        .stderr(stderr);
    for (key, value) in envs {
        serve = serve.env(key, value);
    }
    serve.start()
}

/// The lines `from` gives within `limit`, or until it has given `enough`.
fn lines(from: impl std::io::Read + Send + 'static, enough: usize, limit: Duration) -> Vec<String> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(from).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let deadline = Instant::now() + limit;
    let mut got = Vec::new();
    while got.len() < enough {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(l) => got.push(l),
            Err(_) => break,
        }
    }
    got
}

/// Whether a log line starts with a timestamp (`2026-12-17T08:39:39...`).
fn stamped(line: &str) -> bool {
    let b = line.as_bytes();
    b.len() > 10 && b[..4].iter().all(u8::is_ascii_digit) && b[4] == b'-' && b[10] == b'T'
}

#[test]
fn the_services_log_through_a_pipe_has_no_colour_codes() {
    let dir = tempfile::tempdir().unwrap();
    scenes(dir.path(), 1, (320, 240));
    let mut serve = serve(dir.path(), Stdio::piped(), &[]);
    let log = lines(
        serve.child.stderr.take().unwrap(),
        3,
        Duration::from_secs(20),
    );
    drop(serve);
    assert!(log.len() >= 3, "too few lines: {log:?}");
    for line in &log {
        assert!(!line.contains('\u{1b}'), "a colour code in {line:?}");
    }
    assert!(log.iter().any(|l| l.contains("INFO")), "{log:?}");
    assert!(
        stamped(&log[0]),
        "a pipe's lines keep their timestamp: {log:?}"
    );
}

#[test]
fn under_systemd_without_a_journal_the_lines_have_no_second_timestamp() {
    if std::path::Path::new("/run/systemd/journal/socket").exists() {
        eprintln!("skipped: this machine has a journal, which would take the log");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    scenes(dir.path(), 1, (320, 240));
    // A pipe whose identity we know, as systemd knows the stream it connects.
    let mut fds = [0; 2];
    // SAFETY: pipe writes two new descriptors into `fds`.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    // SAFETY: both descriptors are new and owned here alone.
    let (read, write) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    // SAFETY: `stat` is plain data; fstat fills it for a descriptor we own.
    let mut st: libc::stat = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { libc::fstat(fds[1], &mut st) }, 0);
    let stream = format!("{}:{}", st.st_dev, st.st_ino);
    let serve = serve(
        dir.path(),
        Stdio::from(write),
        &[("JOURNAL_STREAM", stream)],
    );
    let log = lines(std::fs::File::from(read), 3, Duration::from_secs(20));
    drop(serve);
    assert!(log.len() >= 3, "too few lines: {log:?}");
    for line in &log {
        assert!(!line.contains('\u{1b}'), "a colour code in {line:?}");
        assert!(!stamped(line), "the journal stamps lines itself: {line:?}");
    }
    assert!(
        log.iter()
            .any(|l| l.starts_with(" INFO") || l.starts_with("INFO")),
        "{log:?}"
    );
}

#[test]
fn evals_warning_about_other_parameters_reaches_the_user() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    let out = crate::run(
        [
            "synth", "--seed", "3", "--count", "1", "--fibres", "2..3", "--size", "320x240",
            "--out",
        ]
        .iter()
        .map(std::ffi::OsStr::new)
        .chain([set.as_os_str()]),
    );
    assert!(out.status.success(), "{}", crate::stderr(&out));
    // Parameters other than those the scenes were drawn for.
    let config = dir.path().join("other.toml");
    std::fs::write(&config, "[analysis]\nthreshold = 200\n").unwrap();
    let out = crate::fibregrasp()
        .args(["eval", "--json", "--config"])
        .arg(&config)
        .arg("--scenes")
        .arg(&set)
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    let err = crate::stderr(&out);
    assert!(
        err.contains("the analysis parameters differ from the oracle's"),
        "{err}"
    );
    assert!(!err.contains('\u{1b}'), "{err}");
}
