//! The published schemas (`docs/schema`) against the binary: every command
//! is sent as its request schema allows and its real answer must validate
//! against its response schema (or `error.json`), on the simulated
//! camera's drifting scene with tracking, a calibration and `set_params`
//! allowed, so that every command can answer; the subscription's lines up
//! to the shutdown event too. Requests the server refuses are refused by
//! the schemas as well.

use std::path::Path;
use std::time::Duration;

use serde_json::{json, Value};

use crate::helpers::{wait_until_every, Client, Serve};

/// The committed schema `name` of docs/schema, ready to validate.
fn schema(name: &str) -> jsonschema::Validator {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/schema")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let doc: Value = serde_json::from_str(&text).unwrap();
    jsonschema::validator_for(&doc).unwrap_or_else(|e| panic!("{name} is no schema: {e}"))
}

/// Asserts that `v` is valid against `name`.
fn valid(name: &str, v: &Value) {
    let errors: Vec<String> = schema(name).iter_errors(v).map(|e| e.to_string()).collect();
    assert!(
        errors.is_empty(),
        "{name} refuses what the server sent:\n  {}\n{v}",
        errors.join("\n  ")
    );
}

/// Asks `request` (valid against its request schema) and checks the answer
/// against the command's response schema, or `error.json`.
fn ask(c: &mut Client, request: Value) -> Value {
    let cmd = request["cmd"].as_str().unwrap().to_string();
    valid(&format!("request.{cmd}.json"), &request);
    let answer = c.ask(request);
    if answer["ok"] == true {
        valid(&format!("response.{cmd}.json"), &answer);
    } else {
        valid("error.json", &answer);
    }
    answer
}

/// The drifting scene of a few fibres, tracked, calibrated, with `set_params`.
const CONFIG: &str = "[source]\nkind = \"sim\"\n\
         [source.sim]\nmode = \"drift\"\nseed = 9\nfps = 20.0\nturn_every_s = 0.0\n\
         churn_every_s = 0.0\n\
         [source.sim.spec]\nwidth = 1024\nheight = 800\nring = false\nfibres_min = 7\n\
         fibres_max = 9\nfines = false\nhard_cases = false\n\
         [analysis]\nring = false\n\
         [calibration]\npx_to_stage_um = [[11.0, 0.0, 0.0], [0.0, -11.0, 0.0]]\n\
         [server]\nallow_set_params = true\n\
         [pipeline]\nchannel_capacity = 16\n";

/// The latest result whose objects are tracked.
fn tracked_result(c: &mut Client) -> Value {
    wait_until_every(
        Duration::from_secs(60),
        Duration::from_millis(50),
        "a tracked result",
        || {
            let r = ask(c, json!({"cmd": "latest"}));
            let tracked = r["objects"]
                .as_array()
                .is_some_and(|o| o.iter().any(|o| o["track_id"].is_u64()));
            match r["ok"] == true && tracked {
                true => Ok(r),
                false => Err(r),
            }
        },
    )
}

#[test]
fn every_answer_of_the_binary_is_valid_against_the_published_schemas() {
    let mut serve = Serve::builder().config(CONFIG).start();
    let mut c = serve.client();

    let result = tracked_result(&mut c);
    let seq = result["frame"]["seq"].as_u64().unwrap();
    let track = result["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find_map(|o| o["track_id"].as_u64())
        .unwrap();
    ask(&mut c, json!({"cmd": "latest", "graspable_only": true}));
    ask(&mut c, json!({"cmd": "latest", "min_seq": seq}));
    let status = ask(&mut c, json!({"cmd": "status"}));
    assert!(status["attempts"].is_object(), "{status}");
    ask(&mut c, json!({"cmd": "params"}));
    let set = ask(
        &mut c,
        json!({"cmd": "set_params", "params": {"threshold": 60}}),
    );
    assert_eq!(set["ok"], true, "{set}");
    let snap = ask(
        &mut c,
        json!({"cmd": "snapshot", "scale": 0.25, "highlight_track": track}),
    );
    assert_eq!(snap["ok"], true, "{snap}");
    let moved = ask(&mut c, json!({"cmd": "stage_move", "rotation_deg": 0.0}));
    assert_eq!(moved["ok"], true, "{moved}");
    let moved = ask(
        &mut c,
        json!({"cmd": "stage_move", "units": "stage", "rotation_deg": 0.0, "translation_stage_um": [0.0, 0.0]}),
    );
    assert_eq!(moved["ok"], true, "{moved}");
    let t = ask(&mut c, json!({"cmd": "track", "id": track}));
    assert_eq!(t["track"]["state"], "active", "{t}");
    let jog = ask(
        &mut c,
        json!({"cmd": "sim_jog", "position_stage_um": [0.0, 0.0]}),
    );
    assert_eq!(jog["ok"], true, "{jog}");

    let begun = ask(&mut c, json!({"cmd": "attempt_begin", "track_id": track}));
    assert_eq!(begun["ok"], true, "{begun}");
    let open = ask(&mut c, json!({"cmd": "attempts"}));
    assert_eq!(open["open"].as_array().map(Vec::len), Some(1), "{open}");
    let played = ask(
        &mut c,
        json!({"cmd": "sim_grasp", "track_id": track, "action": "leave", "jaw_frames": 2}),
    );
    assert_eq!(played["ok"], true, "{played}");
    let ended = ask(&mut c, json!({"cmd": "attempt_end", "track_id": track}));
    assert_eq!(ended["ok"], true, "{ended}");
    let listed = ask(&mut c, json!({"cmd": "attempts", "limit": 5}));
    assert_eq!(
        listed["recent"].as_array().map(Vec::len),
        Some(1),
        "{listed}"
    );

    // Errors, each valid against error.json (ask checks it).
    for (request, code) in [
        (json!({"cmd": "track", "id": 999_999}), "unknown_track"),
        (json!({"cmd": "attempt_end", "attempt": 999}), "no_attempt"),
        (json!({"cmd": "latest", "min_seq": 1u64 << 40}), "timeout"),
    ] {
        let e = ask(&mut c, request);
        assert_eq!(e["error"]["code"], code, "{e}");
    }
    let fly = c.ask(json!({"cmd": "fly"}));
    valid("error.json", &fly);

    // The subscription's lines, to the last (read at once: a subscriber
    // that does not read is closed as `lagging`).
    let mut sub = serve.client();
    let first = ask(
        &mut sub,
        json!({"cmd": "subscribe", "graspable_only": false}),
    );
    assert_eq!(first["subscribed"], true, "{first}");
    for _ in 0..3 {
        let line = sub.read();
        valid("response.subscribe.json", &line);
        assert!(line["skipped"].is_u64(), "{line}");
    }
    serve.terminate();
    wait_until_every(
        Duration::from_secs(30),
        Duration::ZERO,
        "the shutdown line",
        || {
            let line = sub.read();
            valid("response.subscribe.json", &line);
            line["event"] == "shutdown"
        },
    );
    serve.wait_exit(Duration::from_secs(30));
}

#[test]
fn the_schemas_refuse_what_the_server_refuses() {
    // Requests the server answers `bad_request`: an unknown option, a
    // missing one, a wrong type, two ways of naming an attempt.
    for (name, request) in [
        ("request.latest.json", json!({"cmd": "latest", "bogus": 1})),
        (
            "request.latest.json",
            json!({"cmd": "latest", "min_seq": "x"}),
        ),
        ("request.track.json", json!({"cmd": "track"})),
        (
            "request.snapshot.json",
            json!({"cmd": "snapshot", "crop": [1, 2, 3]}),
        ),
        (
            "request.sim_jog.json",
            json!({"cmd": "sim_jog", "position_stage_um": "here"}),
        ),
        (
            "request.attempt_end.json",
            json!({"cmd": "attempt_end", "track_id": 7, "attempt": 2}),
        ),
        ("request.status.json", json!({"cmd": "latest"})),
    ] {
        assert!(!schema(name).is_valid(&request), "{name} takes {request}");
    }
    // Answers of one command are not those of another.
    assert!(!schema("response.params.json").is_valid(&json!({"ok": true})));
    assert!(!schema("error.json")
        .is_valid(&json!({"ok": false, "error": {"code": "nonsense", "message": ""}})));
}
