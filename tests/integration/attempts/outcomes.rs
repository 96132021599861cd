//! Grasp attempts over TCP against the binary, on the simulated camera's
//! drifting scene playing simulated grasps (`sim_grasp`): lifted, not
//! lifted, pushed 200 µm, turned 20°, a neighbour pushed, the jaws hiding
//! the target and its neighbours for 20 frames; the errors (an unknown or
//! lost track, an end without a begin); the live page told of the fibre
//! under the attempt and of the outcomes; and the log surviving a `kill -9`
//! in the middle of an attempt, every begin and end a whole line, the
//! attempt left open ended as `interrupted` when the service starts again
//! on the log, and the ids going on from the log's.

use std::path::Path;
use std::time::Duration;

use serde_json::{json, Value};

use crate::helpers::{code, wait_until_every, Client, Serve};

/// The service's configuration: a drifting scene of a few fibres (its
/// seed's first frames have a graspable fibre with a neighbour 47 px away),
/// no ring, no turns, nothing coming or going; attempts logged to `log`.
fn config(log: &Path) -> String {
    format!(
        "[source]\nkind = \"sim\"\n\
         [source.sim]\nmode = \"drift\"\nseed = 9\nfps = 20.0\nturn_every_s = 0.0\n\
         churn_every_s = 0.0\n\
         [source.sim.spec]\nwidth = 1024\nheight = 800\nring = false\nfibres_min = 7\n\
         fibres_max = 9\nfines = false\nhard_cases = false\n\
         [analysis]\nring = false\n\
         [pipeline]\nchannel_capacity = 16\n\
         [attempts]\nlog = {:?}\n",
        log.display().to_string()
    )
}

/// The latest result after frame `after` (any when `None`).
fn latest(c: &mut Client, after: Option<u64>) -> Value {
    wait_until_every(Duration::from_secs(30), Duration::ZERO, "a result", || {
        let mut req = json!({"cmd": "latest"});
        if let Some(a) = after {
            req["min_seq"] = a.into();
        }
        let r = c.ask(req);
        match r["ok"] == true {
            true => Ok(r),
            false => Err(r),
        }
    })
}

/// The first frame after `after` that the live page's event stream announces.
fn page_frame(web: std::net::SocketAddr, after: u64) -> Value {
    use std::io::{BufRead, BufReader, Write};
    let mut s = std::net::TcpStream::connect(web).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(s, "GET /events HTTP/1.1\r\nHost: {web}\r\n\r\n").unwrap();
    let mut r = BufReader::new(s);
    let (mut line, mut event) = (String::new(), String::new());
    loop {
        line.clear();
        assert!(
            r.read_line(&mut line).unwrap() > 0,
            "the event stream ended"
        );
        let l = line.trim_end();
        if let Some(e) = l.strip_prefix("event: ") {
            event = e.to_string();
        } else if let Some(d) = l.strip_prefix("data: ") {
            if event == "frame" {
                let frame: Value = serde_json::from_str(d).unwrap();
                if frame["seq"].as_u64().unwrap() > after {
                    return frame;
                }
            }
        }
    }
}

/// Skeleton pixels of an object.
fn skeleton(o: &Value) -> Vec<[f64; 2]> {
    o["skeleton_px"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect()
}

/// Closest approach of two objects' skeletons (px).
fn gap(a: &Value, b: &Value) -> f64 {
    let (a, b) = (skeleton(a), skeleton(b));
    let mut best = f64::INFINITY;
    for p in a.iter().step_by(3) {
        for q in b.iter().step_by(3) {
            best = best.min((p[0] - q[0]).hypot(p[1] - q[1]));
        }
    }
    best
}

/// Plays a grasp on `track`: its first frame with the jaws, and the first clear of them.
fn play(c: &mut Client, track: u64, options: Value) -> (u64, u64) {
    let mut req = json!({"cmd": "sim_grasp", "track_id": track});
    for (k, v) in options.as_object().unwrap() {
        req[k] = v.clone();
    }
    let r = c.ask(req);
    assert_eq!(r["ok"], true, "{r}");
    let (from, clear) = (
        r["shown_from_seq"].as_u64().unwrap(),
        r["clear_from_seq"].as_u64().unwrap(),
    );
    (from, clear)
}

/// Begins an attempt from the command line on a fibre seen now: the one of
/// the latest result longest in its status. A fibre can go unseen for a
/// frame between the result read and the begin (`track_lost`); then it is
/// tried again on a newer result.
fn begin_on_any(c: &mut Client, addr: &str) -> Value {
    wait_until_every(
        Duration::from_secs(30),
        Duration::ZERO,
        "an attempt begun",
        || {
            let r = latest(c, None);
            let steadiest = r["objects"]
                .as_array()
                .unwrap()
                .iter()
                .max_by_key(|o| o["stable_frames"].as_u64())
                .and_then(|o| o["track_id"].as_u64())
                .unwrap_or_else(|| panic!("no object: {r}"));
            let out = crate::run([
                "query",
                "--addr",
                addr,
                "attempt-begin",
                &steadiest.to_string(),
            ]);
            let answer: Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
            match out.status.success() {
                true => Ok(answer),
                false => Err(answer),
            }
        },
    )
}

/// The log's lines, each a whole JSON object.
fn log_lines(log: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(log).unwrap();
    assert!(text.ends_with('\n'));
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// The attempt ids of the log's lines of `event`.
fn logged(lines: &[Value], event: &str) -> Vec<u64> {
    lines
        .iter()
        .filter(|l| l["event"] == event)
        .map(|l| l["attempt"].as_u64().unwrap())
        .collect()
}

/// Waits for frame `seq` to be analysed.
fn wait_for(c: &mut Client, seq: u64) {
    let mut at = 0;
    while at < seq {
        at = f(&latest(c, Some(at.max(seq - 1))), "/frame/seq") as u64;
    }
}

/// A whole attempt: begin, the play, end; the finished attempt.
fn attempt(c: &mut Client, track: u64, options: Value) -> Value {
    let b = c.ask(json!({"cmd": "attempt_begin", "track_id": track}));
    assert_eq!(b["ok"], true, "{b}");
    let (_, clear) = play(c, track, options);
    wait_for(c, clear);
    let e = c.ask(json!({"cmd": "attempt_end", "track_id": track}));
    assert_eq!(e["ok"], true, "{e}");
    assert_eq!(e["attempt"], b["attempt"]);
    e
}

fn f(v: &Value, ptr: &str) -> f64 {
    v.pointer(ptr)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no {ptr} in {v}"))
}

#[test]
fn grasp_attempts_over_tcp_from_begin_to_outcome_and_the_log_survives_kill_9() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("attempts.jsonl");
    let mut serve = Serve::builder()
        .config(config(&log))
        .args(["--web-listen", "127.0.0.1:0"])
        .env("RUST_LOG", "warn")
        .start();
    let web = serve.web_addr();
    let mut c = serve.client();
    // Let the tracker see the scene for a few frames.
    let first = latest(&mut c, None);
    let r = latest(&mut c, Some(f(&first, "/frame/seq") as u64 + 5));
    let objects = r["objects"].as_array().unwrap().clone();
    // The target: a graspable fibre with a neighbour within 900 µm.
    let (target, neighbour) = objects
        .iter()
        .filter(|o| o["status"] == "graspable")
        .find_map(|o| {
            objects
                .iter()
                .filter(|n| n["track_id"] != o["track_id"] && gap(o, n) < 82.0)
                .map(|n| (o.clone(), n.clone()))
                .next()
        })
        .unwrap_or_else(|| panic!("no graspable fibre with a neighbour: {r}"));
    let mut t = target["track_id"].as_u64().unwrap();
    let n = neighbour["track_id"].as_u64().unwrap();

    // Errors: an unknown track, an end without a begin.
    assert_eq!(
        code(&c.ask(json!({"cmd": "attempt_begin", "track_id": 99_999}))),
        "unknown_track"
    );
    let e = c.ask(json!({"cmd": "attempt_end", "track_id": t}));
    assert_eq!(code(&e), "no_attempt");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("attempt_begin"),
        "{e}"
    );

    // Not lifted, its neighbour pushed 150 µm; the jaws hide both for 20
    // frames, and both come back under their ids.
    let b = c.ask(json!({"cmd": "attempt_begin", "track_id": t}));
    assert_eq!(b["ok"], true, "{b}");
    assert_eq!(b["pose"]["status"], "graspable");
    assert!(b["pose"]["grasp"]["points_px"].is_array(), "{b}");
    assert!(b.get("warning").is_none(), "{b}");
    let held: Vec<u64> = b["neighbours"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert!(held.contains(&n), "{b}");
    assert_eq!(
        code(&c.ask(json!({"cmd": "attempt_begin", "track_id": t}))),
        "attempt_open"
    );
    // The live page is told which fibre is under the attempt, to mark it.
    let shown = page_frame(web, f(&b, "/pose/seq") as u64 + 1);
    assert_eq!(shown["attempt_track_ids"], json!([t]), "{shown}");
    let (from, clear) = play(
        &mut c,
        t,
        json!({"action": "leave", "nudge_um": 150.0, "jaw_frames": 20}),
    );
    assert_eq!(clear - from, 20);
    let hidden = latest(&mut c, Some(from + 9));
    assert!(
        f(&hidden, "/frame/seq") < clear as f64,
        "the test fell behind: {hidden}"
    );
    assert_eq!(hidden["attempt_open"], true, "{hidden}");
    assert_eq!(hidden["attempt_track_ids"], json!([t]));
    let ids = |r: &Value| -> Vec<u64> {
        r["objects"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|o| o["track_id"].as_u64())
            .collect()
    };
    assert!(
        !ids(&hidden).contains(&t) && !ids(&hidden).contains(&n),
        "{hidden}"
    );
    wait_for(&mut c, clear);
    let e = c.ask(json!({"cmd": "attempt_end", "track_id": t}));
    assert_eq!(e["ok"], true, "{e}");
    assert_eq!(e["outcome"], "not_lifted", "{e}");
    assert!(f(&e, "/found/displacement_um") < 50.0, "{e}");
    assert_eq!(e["found"]["track_id"], t);
    let pushed = e["disturbed"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["track_id"] == n)
        .unwrap_or_else(|| panic!("neighbour {n} not disturbed: {e}"));
    assert!(
        (f(pushed, "/displacement_um") - 150.0).abs() < 30.0,
        "{pushed}"
    );
    let seqs = e["seqs"].as_array().unwrap();
    let judged = seqs[1].as_u64().unwrap();
    assert!(judged >= clear, "{e}");
    // The verdict is sent while its frame is tracked, before that frame is
    // published: the latest result may still be the one before it, tracked
    // while the attempt was open. From the judged frame on, none is open.
    let after = latest(&mut c, Some(judged - 1));
    assert!(after.get("attempt_open").is_none(), "{after}");
    let shown = page_frame(web, f(&after, "/frame/seq") as u64);
    assert_eq!(shown["attempt_track_ids"], json!([]), "{shown}");
    assert!(
        ids(&after).contains(&t) && ids(&after).contains(&n),
        "{after}"
    );

    // Pushed 200 µm: moved, by about that much.
    let e = attempt(&mut c, t, json!({"action": "push", "push_um": 200.0}));
    assert_eq!(e["outcome"], "moved", "{e}");
    assert!(
        (f(&e, "/found/displacement_um") - 200.0).abs() < 30.0,
        "{e}"
    );
    // Whether it is still graspable, with its new grasp points if so.
    let found = &e["found"];
    assert_eq!(
        found["graspable"] == true,
        found["pose"]["status"] == "graspable",
        "{e}"
    );
    assert_eq!(
        found["graspable"] == true,
        found["pose"]["grasp"]["points_px"].is_array(),
        "{e}"
    );
    assert!(
        f(found, "/pose/seq") > f(&e, "/before/seq"),
        "the pose after is of a settle frame: {e}"
    );
    t = e["found"]["track_id"].as_u64().unwrap();

    // Turned 20°: moved, by about that angle.
    let e = attempt(&mut c, t, json!({"action": "turn", "turn_deg": 20.0}));
    assert_eq!(e["outcome"], "moved", "{e}");
    assert!((f(&e, "/found/turn_deg") - 20.0).abs() < 4.0, "{e}");
    assert!(f(&e, "/found/displacement_um") < 100.0, "{e}");
    t = e["found"]["track_id"].as_u64().unwrap();

    // Lifted: gone. Ended by the attempt's id this time.
    let b = c.ask(json!({"cmd": "attempt_begin", "track_id": t}));
    assert_eq!(b["ok"], true, "{b}");
    let id = b["attempt"].as_u64().unwrap();
    let (_, clear) = play(&mut c, t, json!({"action": "lift"}));
    wait_for(&mut c, clear);
    let e = c.ask(json!({"cmd": "attempt_end", "attempt": id + 1}));
    assert_eq!(code(&e), "no_attempt", "{e}");
    let e = c.ask(json!({"cmd": "attempt_end", "attempt": id}));
    assert_eq!((&e["ok"], &e["attempt"]), (&json!(true), &json!(id)), "{e}");
    assert_eq!(e["track_id"], t, "{e}");
    assert_eq!(e["outcome"], "lifted", "{e}");
    assert!(e["found"].is_null(), "{e}");
    // Judged on the 3 settle frames, all analysed after the request.
    let settle: Vec<u64> = e["settle_seqs"]
        .as_array()
        .unwrap_or_else(|| panic!("no settle_seqs: {e}"))
        .iter()
        .map(|s| s.as_u64().unwrap())
        .collect();
    assert!(
        settle[0] > clear && settle[1] >= settle[0] + 2,
        "settle frames {settle:?}, clear from {clear}: {e}"
    );
    assert_eq!(e["seqs"][1], settle[1], "{e}");
    let again = c.ask(json!({"cmd": "attempt_end", "attempt": id}));
    assert_eq!(code(&again), "no_attempt", "{again}");
    assert!(
        again["error"]["message"]
            .as_str()
            .unwrap()
            .contains("`lifted`"),
        "{again}"
    );
    // Its track is lost now: no attempt on it.
    let e = c.ask(json!({"cmd": "attempt_begin", "track_id": t}));
    assert_eq!(code(&e), "track_lost");

    // The tally and the list.
    let s = c.ask(json!({"cmd": "status"}));
    let a = &s["attempts"];
    assert_eq!(
        (&a["lifted"], &a["not_lifted"], &a["moved"], &a["open"]),
        (&json!(1), &json!(1), &json!(2), &json!(0)),
        "{s}"
    );
    assert_eq!(a["success_rate"], 0.25);
    // The latest outcomes, newest first, which the live page lists.
    let listed: Vec<&Value> = a["recent"].as_array().unwrap().iter().collect();
    assert_eq!(listed.len(), 4, "{s}");
    assert_eq!(
        (
            &listed[0]["outcome"],
            &listed[0]["attempt"],
            &listed[3]["outcome"]
        ),
        (&json!("lifted"), &json!(4), &json!("not_lifted")),
        "{s}"
    );
    let l = c.ask(json!({"cmd": "attempts", "limit": 2}));
    let recent = l["recent"].as_array().unwrap();
    assert_eq!(recent.len(), 2);
    assert_eq!(recent[0]["outcome"], "lifted");

    // The same from the command line.
    let addr = serve.addr.to_string();
    let out = crate::run(["query", "--addr", &addr, "attempts"]);
    assert!(out.status.success(), "{out:?}");
    let listed: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(listed["counts"]["lifted"], 1, "{listed}");
    let out = crate::run(["query", "--addr", &addr, "attempt-end", &t.to_string()]);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let answer: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(code(&answer), "no_attempt");
    let out = crate::run(["query", "--addr", &addr, "attempt-begin"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("TRACK_ID"),
        "{out:?}"
    );

    // Killed (SIGKILL) in the middle of an attempt: the log holds every
    // begin and every end, each a whole JSON line, each begin before its
    // end; the open attempt's begin is there, on the disk before its answer.
    let begun = begin_on_any(&mut c, &addr);
    assert_eq!(begun["attempt"], 5, "{begun}");
    assert_eq!(begun["logged"], true, "{begun}");
    serve.child.kill().unwrap();
    serve.child.wait().unwrap();
    let lines = log_lines(&log);
    let ends: Vec<&Value> = lines.iter().filter(|l| l["event"] == "end").collect();
    let outcomes: Vec<&str> = ends
        .iter()
        .map(|l| l["outcome"].as_str().unwrap())
        .collect();
    assert_eq!(outcomes, ["not_lifted", "moved", "moved", "lifted"]);
    assert_eq!(logged(&lines, "end"), [1, 2, 3, 4]);
    assert_eq!(logged(&lines, "begin"), [1, 2, 3, 4, 5]);
    for id in 1..=4u64 {
        let at = |event: &str| {
            lines
                .iter()
                .position(|l| l["event"] == event && l["attempt"] == id)
                .unwrap()
        };
        assert!(at("begin") < at("end"), "attempt {id}: {lines:?}");
    }
    let open = lines.iter().find(|l| l["attempt"] == 5).unwrap();
    assert_eq!(open["track_id"], begun["track_id"], "{open}");
    assert_eq!(open["before"], begun["pose"], "{open}");

    // Started again on the log: the attempt left open is ended as
    // `interrupted`, in the log and in `attempts`, and ids go on from 6.
    let serve = Serve::builder()
        .config(config(&log))
        .env("RUST_LOG", "warn")
        .start();
    let mut c = serve.client();
    let l = c.ask(json!({"cmd": "attempts"}));
    assert_eq!(l["open"], json!([]), "{l}");
    let recent = l["recent"].as_array().unwrap();
    assert_eq!(recent.len(), 1, "{l}");
    assert_eq!(
        (
            &recent[0]["attempt"],
            &recent[0]["outcome"],
            &recent[0]["track_id"]
        ),
        (&json!(5), &json!("interrupted"), &begun["track_id"]),
        "{l}"
    );
    assert_eq!(recent[0]["before"], begun["pose"], "{l}");
    assert_eq!(l["counts"]["interrupted"], 1, "{l}");
    assert_eq!(l["counts"]["success_rate"], Value::Null, "{l}");
    let e = c.ask(json!({"cmd": "attempt_end", "attempt": 5}));
    assert_eq!(code(&e), "no_attempt", "{e}");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("`interrupted`"),
        "{e}"
    );
    let lines = log_lines(&log);
    let last = lines.last().unwrap();
    assert_eq!(
        (&last["event"], &last["attempt"]),
        (&json!("end"), &json!(5)),
        "{last}"
    );
    assert_eq!(last["outcome"], "interrupted", "{last}");
    assert!(f(last, "/unix_ms/1") >= f(last, "/unix_ms/0"), "{last}");
    let addr = serve.addr.to_string();
    let begun = begin_on_any(&mut c, &addr);
    assert_eq!(begun["attempt"], 6, "{begun}");
    let lines = log_lines(&log);
    assert_eq!(logged(&lines, "begin"), [1, 2, 3, 4, 5, 6]);
    assert_eq!(logged(&lines, "end"), [1, 2, 3, 4, 5]);
}
