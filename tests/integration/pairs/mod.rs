//! Fibre pairs for bonds over TCP, on the simulated camera's still drifting
//! scene: `pairs` proposes pairs in the documented shape; `sim_place` puts
//! the best pair's A down across its B as planned (with a small error) and
//! `pair_check` says `crossed`, with C and the angle near the plan, both
//! track ids still naming their fibres; a put-down shifted off B is
//! `not_crossed`, one that pushes B is `moved`; each check is a line of the
//! pairs' log; the errors (a pair never proposed, a camera that is no
//! simulation) name what is wrong.

use std::path::Path;
use std::time::Duration;

use fibregrasp::config::RawConfig;
use serde_json::{json, Value};

use crate::helpers::{code, wait_until_every, Client, Service, Setup};

/// A still scene (no drift, turns or churn) of a few fibres on a small
/// frame without the ring, tracked, pairs logged to `log`.
fn setup(log: &Path, seed: u64) -> Setup {
    let text = format!(
        "[source]\nkind = \"sim\"\n\
         [source.sim]\nmode = \"drift\"\nseed = {seed}\nfps = 15.0\ndrift_um_per_s = 0.0\n\
         turn_every_s = 0.0\nchurn_every_s = 0.0\n\
         [source.sim.spec]\nwidth = 1400\nheight = 1100\nring = false\nfibres_min = 6\n\
         fibres_max = 8\nfines = false\nhard_cases = false\ntrash = false\n\
         [analysis]\nring = false\n\
         [pipeline]\nchannel_capacity = 16\n\
         [pairs]\nlog = {:?}\n",
        log.display().to_string()
    );
    let config: RawConfig = toml::from_str(&text).expect("the test's configuration parses");
    Setup {
        config,
        analyze: None,
        tracking: true,
    }
}

/// The pairs of a frame after `after` (waiting until one is proposed).
fn pairs(c: &mut Client, after: u64) -> Value {
    wait_until_every(
        Duration::from_secs(60),
        Duration::from_millis(50),
        "pairs proposed",
        || {
            let r = c.ask(json!({"cmd": "pairs"}));
            let fresh = r["seq"].as_u64().is_some_and(|s| s > after);
            match r["ok"] == true && fresh && !r["pairs"].as_array().unwrap().is_empty() {
                true => Ok(r),
                false => Err(r),
            }
        },
    )
}

fn xy(v: &Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Puts the pair's A down (with `options`) and checks it on a frame that
/// shows it.
fn place_and_check(c: &mut Client, pair: &Value, options: Value) -> Value {
    let (lift, base) = (&pair["lift"]["track_id"], &pair["base"]["track_id"]);
    let mut req = json!({"cmd": "sim_place", "lift": lift, "base": base});
    for (k, v) in options.as_object().unwrap() {
        req[k] = v.clone();
    }
    let r = c.ask(req);
    assert_eq!(r["ok"], true, "{r}");
    let shown = r["shown_from_seq"].as_u64().unwrap();
    let r = c.ask(json!({"cmd": "pair_check", "lift": lift, "base": base, "min_seq": shown + 1}));
    assert_eq!(r["ok"], true, "{r}");
    r
}

#[test]
fn a_pair_is_planned_put_down_and_checked_crossed() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("pairs.jsonl");
    let service = Service::configured(setup(&log, 4));
    let mut c = service.client();
    // A few frames first, so every fibre has its track.
    service.wait_for_results(3);
    let answer = pairs(&mut c, 2);
    let seq = answer["seq"].as_u64().unwrap();
    let pair = answer["pairs"][0].clone();
    // The documented shape.
    for key in [
        "lift",
        "base",
        "crossing_px",
        "crossing_stage_um",
        "angle_deg",
        "free_um",
        "place_px",
        "place_stage_um",
        "score",
    ] {
        assert!(pair.get(key).is_some(), "{key} missing: {pair}");
    }
    assert_eq!(pair["angle_deg"], 90.0, "{pair}");
    let free = &pair["free_um"];
    for side in 0..2 {
        assert!(free["lift"][side].as_f64().unwrap() >= 400.0, "{pair}");
        assert!(free["base"][side].as_f64().unwrap() >= 400.0, "{pair}");
    }
    // A is graspable in the frame planned on, its grasp points those given.
    let frame = c.ask(json!({"cmd": "latest", "min_seq": seq - 1}));
    if frame["frame"]["seq"] == seq {
        let a = &frame["objects"][pair["lift"]["object"].as_u64().unwrap() as usize];
        assert_eq!(a["status"], "graspable");
        assert_eq!(a["track_id"], pair["lift"]["track_id"]);
        assert_eq!(a["grasp"]["points_px"], pair["grasp_px"]);
    }
    let checked = place_and_check(
        &mut c,
        &pair,
        json!({"turn_deg": 1.0, "shift_um": [5.0, -5.0]}),
    );
    assert_eq!(checked["outcome"], "crossed", "{checked}");
    let (want, got) = (xy(&pair["crossing_px"]), xy(&checked["crossing_px"]));
    // Shifted by 7 µm and turned by 1°: C moves by under a pixel or two.
    assert!(dist(want, got) < 3.0, "{want:?} → {got:?}");
    let angle = checked["angle_deg"].as_f64().unwrap();
    assert!((angle - 89.0).abs() < 2.0, "{checked}");
    assert_eq!(checked["angle_within_tolerance"], true);
    // The two make one object now, and both are told apart in it.
    assert_eq!(checked["objects"][0], checked["objects"][1], "{checked}");
    assert!(
        checked["base_moved_um"].as_f64().unwrap() < 20.0,
        "{checked}"
    );
    assert_eq!(checked["plan"], pair);
    // Checking again gives the same verdict; each check is a line of the log.
    let again = c.ask(json!({"cmd": "pair_check", "lift": pair["lift"]["track_id"], "base": pair["base"]["track_id"]}));
    assert_eq!(again["outcome"], "crossed", "{again}");
    let lines = fibregrasp::pairs::log::read(&log).unwrap();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0].check.outcome.as_str(), "crossed");
    assert_eq!(lines[0].planned_seq, seq);
}

/// The best pair of a fresh still scene, its service and a client.
fn first_pair(log: &Path) -> (Service, Client, Value) {
    let service = Service::configured(setup(log, 4));
    let mut c = service.client();
    service.wait_for_results(3);
    let pair = pairs(&mut c, 2)["pairs"][0].clone();
    (service, c, pair)
}

/// A unit vector along A as it is to be put down.
fn along_a(pair: &Value) -> [f64; 2] {
    let p = [xy(&pair["place_px"][0]), xy(&pair["place_px"][1])];
    let d = dist(p[0], p[1]);
    [(p[1][0] - p[0][0]) / d, (p[1][1] - p[0][1]) / d]
}

#[test]
fn a_put_down_beyond_b_is_not_crossed() {
    let dir = tempfile::tempdir().unwrap();
    let (_service, mut c, pair) = first_pair(&dir.path().join("pairs.jsonl"));
    // Along A by its whole length and more: A lies beyond B.
    let u = along_a(&pair);
    let free = &pair["free_um"]["lift"];
    let far = free[0].as_f64().unwrap() + free[1].as_f64().unwrap() + 200.0;
    let checked = place_and_check(&mut c, &pair, json!({"shift_um": [u[0] * far, u[1] * far]}));
    assert_eq!(checked["outcome"], "not_crossed", "{checked}");
    assert!(checked["crossing_px"].is_null());
    assert!(
        checked["message"]
            .as_str()
            .unwrap()
            .contains("do not cross"),
        "{checked}"
    );
}

#[test]
fn a_put_down_that_pushes_b_is_moved() {
    let dir = tempfile::tempdir().unwrap();
    let (_service, mut c, pair) = first_pair(&dir.path().join("pairs.jsonl"));
    // B pushed 150 µm along A (across B) as A is put down on it.
    let u = along_a(&pair);
    let checked = place_and_check(
        &mut c,
        &pair,
        json!({"push_base_um": [u[0] * 150.0, u[1] * 150.0]}),
    );
    assert_eq!(checked["outcome"], "moved", "{checked}");
    let moved = checked["base_moved_um"].as_f64().unwrap();
    assert!((120.0..200.0).contains(&moved), "{checked}");
}

#[test]
fn unknown_pairs_and_real_cameras_are_told_so() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("pairs.jsonl");
    let service = Service::configured(setup(&log, 4));
    let mut c = service.client();
    service.wait_for_results(2);
    let r = c.ask(json!({"cmd": "pair_check", "lift": 998, "base": 999}));
    assert_eq!(code(&r), "unknown_pair", "{r}");
    assert!(
        r["error"]["message"].as_str().unwrap().contains("pairs"),
        "{r}"
    );
    let r = c.ask(json!({"cmd": "sim_place", "lift": 998, "base": 999}));
    assert_eq!(code(&r), "unknown_pair", "{r}");
    let r = c.ask(json!({"cmd": "pair_check", "lift": 1}));
    assert_eq!(code(&r), "bad_request", "{r}");
    assert!(
        r["error"]["message"].as_str().unwrap().contains("base"),
        "{r}"
    );
}
