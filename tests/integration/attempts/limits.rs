//! The limits of a grasp attempt, over TCP against the binary: an
//! `attempt_end` whose settle frames do not come within `[attempts]
//! end_timeout_s` answers `timeout`, and an attempt left open longer than
//! `max_open_s` ends as `timed_out` — counted, listed, logged, and its
//! fibre free for the next attempt. Also: with a bench calibration the pose
//! an attempt begins with has its grasp points in stage coordinates, and an
//! attempt on a fibre that is not graspable is begun with a warning. The camera here is slow (2 frames a
//! second) so that three settle frames take a second, twice the wait.

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::helpers::{code, wait_until_every, Client, Serve};

/// A slow drifting scene; attempts time out after 1 s, `attempt_end` waits
/// 0.5 s for its 3 settle frames; logged to `log`.
fn config(log: &Path) -> String {
    format!(
        "[source]\nkind = \"sim\"\n\
         [source.sim]\nmode = \"drift\"\nseed = 9\nfps = 2.0\nturn_every_s = 0.0\n\
         churn_every_s = 0.0\n\
         [source.sim.spec]\nwidth = 1024\nheight = 800\nring = false\nfibres_min = 7\n\
         fibres_max = 9\nfines = false\nhard_cases = false\n\
         [analysis]\nring = false\n\
         [calibration]\npx_to_stage_um = [[11.0, 0.0, 500.0], [0.0, -11.0, 9000.0]]\n\
         [attempts]\nsettle_frames = 3\nend_timeout_s = 0.5\nmax_open_s = 1.0\nlog = {:?}\n",
        log.display().to_string()
    )
}

/// Asks `request` until `done` holds of the answer (30 s at most).
fn until(c: &mut Client, request: Value, done: impl Fn(&Value) -> bool) -> Value {
    wait_until_every(
        Duration::from_secs(30),
        Duration::from_millis(100),
        &format!("an answer to {request}"),
        || {
            let r = c.ask(request.clone());
            match done(&r) {
                true => Ok(r),
                false => Err(r),
            }
        },
    )
}

#[test]
fn an_end_without_its_settle_frames_is_a_timeout_and_an_attempt_left_open_times_out() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("attempts.jsonl");
    let serve = Serve::builder()
        .config(config(&log))
        .env("RUST_LOG", "warn")
        .start();
    let mut c = serve.client();
    let graspable = |r: &Value| {
        r["objects"].as_array().and_then(|o| {
            o.iter()
                .filter(|o| o["status"] == "graspable")
                .find_map(|o| o["track_id"].as_u64())
        })
    };
    let r = until(&mut c, json!({"cmd": "latest"}), |r| graspable(r).is_some());
    let t = graspable(&r).unwrap();

    // The pose answered carries the grasp points in stage coordinates too.
    let b = c.ask(json!({"cmd": "attempt_begin", "track_id": t}));
    assert_eq!(b["ok"], true, "{b}");
    let grasp = &b["pose"]["grasp"];
    for k in 0..2 {
        let px = &grasp["points_px"][k];
        let stage = &grasp["points_stage_um"][k];
        let (x, y) = (px[0].as_f64().unwrap(), px[1].as_f64().unwrap());
        let (sx, sy) = (stage[0].as_f64(), stage[1].as_f64());
        let close = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() < 1e-6);
        assert!(
            close(sx, 11.0 * x + 500.0) && close(sy, -11.0 * y + 9000.0),
            "{b}"
        );
    }

    // The end's settle frames take a second; it waits half of one.
    let asked = Instant::now();
    let e = c.ask(json!({"cmd": "attempt_end", "track_id": t}));
    let waited = asked.elapsed();
    assert_eq!(code(&e), "timeout", "{e}");
    let message = e["error"]["message"].as_str().unwrap();
    assert!(message.contains("end_timeout_s"), "{e}");
    assert!(
        waited >= Duration::from_millis(450) && waited < Duration::from_secs(5),
        "answered after {waited:?}"
    );
    // Still open (the wait is over, not the attempt), unless it has just
    // timed out as well.
    let l = c.ask(json!({"cmd": "attempts"}));
    let open = l["open"].as_array().unwrap();
    let recent = l["recent"].as_array().unwrap();
    assert!(
        open.iter()
            .any(|o| o["attempt"] == b["attempt"] && o["ending"] == true)
            || recent.iter().any(|f| f["attempt"] == b["attempt"]),
        "{l}"
    );

    // Open longer than max_open_s (1 s): timed out, nothing judged.
    let l = until(&mut c, json!({"cmd": "attempts"}), |l| {
        l["recent"].as_array().is_some_and(|r| !r.is_empty())
    });
    let f = &l["recent"][0];
    assert_eq!(
        (&f["attempt"], &f["track_id"], &f["outcome"]),
        (&b["attempt"], &json!(t), &json!("timed_out")),
        "{l}"
    );
    assert!(f["seqs"][1].is_null() && f["found"].is_null(), "{f}");
    assert!(l["open"].as_array().unwrap().is_empty(), "{l}");

    // The fibre is free again; an attempt begun and never ended times out too.
    let b2 = c.ask(json!({"cmd": "attempt_begin", "track_id": t}));
    assert_eq!(b2["ok"], true, "{b2}");
    assert_eq!(b2["attempt"], 2, "{b2}");
    let s = until(&mut c, json!({"cmd": "status"}), |s| {
        s["attempts"]["timed_out"] == 2
    });
    let a = &s["attempts"];
    assert_eq!(
        (&a["open"], &a["lifted"], &a["not_lifted"], &a["moved"]),
        (&json!(0), &json!(0), &json!(0), &json!(0)),
        "{s}"
    );
    assert!(a["success_rate"].is_null(), "none judged: {s}");
    until(&mut c, json!({"cmd": "latest"}), |r| {
        r["ok"] == true && r.get("attempt_open").is_none()
    });

    // Ending it now, by its id: it is no longer open, and the answer says how it ended.
    let e = c.ask(json!({"cmd": "attempt_end", "attempt": 2}));
    assert_eq!(code(&e), "no_attempt", "{e}");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("timed_out"),
        "{e}"
    );

    // Both are in the log, each begin before its end.
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    let events: Vec<(&str, u64)> = lines
        .iter()
        .map(|l| (l["event"].as_str().unwrap(), l["attempt"].as_u64().unwrap()))
        .collect();
    assert_eq!(events, [("begin", 1), ("end", 1), ("begin", 2), ("end", 2)]);
    let logged: Vec<(u64, &str)> = lines
        .iter()
        .filter(|l| l["event"] == "end")
        .map(|l| {
            (
                l["attempt"].as_u64().unwrap(),
                l["outcome"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(logged, [(1, "timed_out"), (2, "timed_out")]);

    // A fibre that is not graspable can be tried, with a warning saying so.
    let other = |r: &Value| {
        r["objects"].as_array().and_then(|o| {
            o.iter()
                .filter(|o| o["status"] != "graspable" && o["track_id"].is_u64())
                .map(|o| (o["track_id"].as_u64().unwrap(), o["status"].clone()))
                .next()
        })
    };
    let r = until(&mut c, json!({"cmd": "latest"}), |r| other(r).is_some());
    let (n, status) = other(&r).unwrap();
    let b3 = c.ask(json!({"cmd": "attempt_begin", "track_id": n}));
    assert_eq!(
        (&b3["ok"], &b3["pose"]["status"]),
        (&json!(true), &status),
        "{b3}"
    );
    let warning = b3["warning"].as_str().unwrap_or_else(|| panic!("{b3}"));
    assert!(warning.contains(status.as_str().unwrap()), "{b3}");
}
