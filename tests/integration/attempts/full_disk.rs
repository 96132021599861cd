//! A disk that does not take the attempts' log, over TCP against the
//! binary: the log's path is a link to `/dev/full`, whose every write fails
//! as on a full disk (`ENOSPC`). The answers say their line is not logged,
//! `status` counts the lines waiting, and once the path takes lines again
//! (the link replaced by nothing: the log is created anew) they are written,
//! in order, without another attempt to push them.

use std::path::Path;
use std::time::Duration;

use serde_json::{json, Value};

use crate::helpers::{wait_until_every, Client, Serve};

/// A drifting scene of a few fibres; attempts logged to `log`.
fn config(log: &Path) -> String {
    format!(
        "[source]\nkind = \"sim\"\n\
         [source.sim]\nmode = \"drift\"\nseed = 9\nfps = 20.0\nturn_every_s = 0.0\n\
         churn_every_s = 0.0\n\
         [source.sim.spec]\nwidth = 1024\nheight = 800\nring = false\nfibres_min = 7\n\
         fibres_max = 9\nfines = false\nhard_cases = false\n\
         [analysis]\nring = false\n\
         [attempts]\nlog = {:?}\n",
        log.display().to_string()
    )
}

/// Begins an attempt on the fibre of the latest result longest in its
/// status (again on a newer result if it went unseen in between).
fn begin(c: &mut Client) -> Value {
    wait_until_every(
        Duration::from_secs(30),
        Duration::from_millis(50),
        "an attempt begun",
        || {
            let r = c.ask(json!({"cmd": "latest"}));
            let steadiest = r["objects"].as_array().and_then(|o| {
                o.iter()
                    .max_by_key(|o| o["stable_frames"].as_u64())
                    .and_then(|o| o["track_id"].as_u64())
            });
            let Some(t) = steadiest else {
                return Err(r);
            };
            let b = c.ask(json!({"cmd": "attempt_begin", "track_id": t}));
            match b["ok"] == true {
                true => Ok(b),
                false => Err(b),
            }
        },
    )
}

/// The log's lines.
fn lines(log: &Path) -> Vec<Value> {
    std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn attempt_lines_a_full_disk_refuses_are_said_so_and_written_once_it_takes_them() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("attempts.jsonl");
    std::os::unix::fs::symlink("/dev/full", &log).unwrap();
    let serve = Serve::builder()
        .config(config(&log))
        .env("RUST_LOG", "warn")
        .start();
    let mut c = serve.client();
    let no_space = |v: &Value, ptr: &str| {
        v.pointer(ptr)
            .and_then(Value::as_str)
            .is_some_and(|m| m.contains("No space left on device"))
    };

    let b = begin(&mut c);
    assert_eq!(b["logged"], false, "{b}");
    assert!(no_space(&b, "/log_error"), "{b}");
    let t = b["track_id"].as_u64().unwrap();
    let e = c.ask(json!({"cmd": "attempt_end", "track_id": t}));
    assert_eq!(e["ok"], true, "{e}");
    assert_eq!(e["logged"], false, "{e}");
    assert!(no_space(&e, "/log_error"), "{e}");
    let s = serve.status();
    let a = &s["attempts"];
    assert_eq!(
        (&a["log_waiting"], &a["log_lost"]),
        (&json!(2), &json!(0)),
        "{s}"
    );
    assert!(no_space(a, "/log_error"), "{s}");
    assert_eq!(a["log_errors"], 2, "{s}");

    // The disk takes lines again: within a few frames both are written,
    // the begin before the end, and the end is the answer's attempt.
    std::fs::remove_file(&log).unwrap();
    let s = serve.wait_status(Duration::from_secs(10), "the lines written", |s| {
        s["attempts"]["log_waiting"] == 0
    });
    assert_eq!(s["attempts"]["log_error"], Value::Null, "{s}");
    let got = lines(&log);
    let events: Vec<(&Value, &Value)> = got.iter().map(|l| (&l["event"], &l["attempt"])).collect();
    assert_eq!(
        events,
        [
            (&json!("begin"), &b["attempt"]),
            (&json!("end"), &b["attempt"])
        ],
        "{got:?}"
    );
    for key in ["outcome", "before", "seqs", "unix_ms", "disturbed"] {
        assert_eq!(got[1][key], e[key], "{key}: {got:?}");
    }

    // From now on each line is on the disk when its answer goes out.
    let b = begin(&mut c);
    assert_eq!(b["logged"], true, "{b}");
    assert!(b.get("log_error").is_none(), "{b}");
    assert_eq!(lines(&log).len(), 3);
}
