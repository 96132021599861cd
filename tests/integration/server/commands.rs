//! The protocol's commands over real TCP on 127.0.0.1, with real threads (a
//! replay of generated scenes through the real pipeline and server):
//! `latest` and its options, the counters of `status`, bad requests and
//! their errors, `set_params`, a stopped source never served as fresh, and
//! the source's kind on every result line.

use std::time::Duration;

use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::config::ServerConfig;
use fibregrasp::contract::AnalysisResult;
use image::GrayImage;
use serde_json::json;

use crate::helpers::{
    assert_counters_add_up, code, scenes, wait_until, wait_until_every, Service, Setup,
};

// ----- helpers -----

fn slow(img: &GrayImage, p: &AnalysisParams) -> AnalysisResult {
    std::thread::sleep(Duration::from_millis(30));
    fibregrasp::analysis::analyze(img, p)
}

// ----- tests -----

#[test]
fn latest_returns_the_contract_document_with_frame_and_age() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 3, (640, 512));
    let svc = Service::replay(files.clone(), 20.0, false, Setup::default());
    svc.wait_for_results(1);
    let mut c = svc.client();
    let r = c.ask(json!({"cmd": "latest"}));
    assert_eq!(r["ok"], true, "{r}");
    let doc: AnalysisResult = serde_json::from_value(r.clone()).expect("a contract document");
    assert_eq!(doc.schema, "fibregrasp.result/1");
    assert_eq!((doc.width, doc.height), (640, 512));
    // The result is exactly what the analysis says of that scene.
    let seq = r["frame"]["seq"].as_u64().unwrap();
    let image = image::open(&files[(seq % 3) as usize])
        .unwrap()
        .into_luma8();
    let expected = fibregrasp::analysis::analyze(&image, &AnalysisParams::default());
    assert_eq!(doc.objects, expected.objects);
    assert!(r["age_ms"].as_f64().unwrap() >= 0.0);
    assert_eq!(r["fresh"], true);
    assert_eq!(r["source_state"], "running");
    assert!(r["frame"]["analysis_ms"].as_f64().unwrap() >= 0.0);
    assert!(r["frame"]["captured_unix_ms"].as_f64().unwrap() > 1.6e12);
    // graspable_only leaves only graspable objects.
    let g = c.ask(json!({"cmd": "latest", "graspable_only": true}));
    for o in g["objects"].as_array().unwrap() {
        assert_eq!(o["status"], "graspable");
    }
    // min_seq waits for a newer frame.
    let newer = c.ask(json!({"cmd": "latest", "min_seq": seq}));
    assert!(
        newer["frame"]["seq"].as_u64().unwrap() > seq,
        "{}",
        newer["frame"]
    );
}

#[test]
fn counters_add_up_with_drops_and_skips() {
    let dir = tempfile::tempdir().unwrap();
    let mut files = scenes(dir.path(), 20, (320, 256));
    let broken = dir.path().join("broken.png");
    std::fs::write(&broken, b"not a picture").unwrap();
    files.insert(5, broken);
    // 200 fps into a 30 ms analysis: most frames must be dropped.
    let svc = Service::replay(
        files,
        200.0,
        true,
        Setup {
            analyze: Some(slow),
            ..Default::default()
        },
    );
    let mut c = svc.client();
    let status = wait_until(Duration::from_secs(20), "the replay to end", || {
        let s = c.ask(json!({"cmd": "status"}));
        assert_counters_add_up(&s);
        match s["source"]["state"] == "stopped" && s["frames"]["in_flight"] == 0 {
            true => Ok(s),
            false => Err(s),
        }
    });
    let f = &status["frames"];
    assert_eq!(f["received"], 21, "{f}");
    assert_eq!(f["skipped"], 1, "{f}");
    assert!(f["dropped"].as_u64().unwrap() > 0, "{f}");
    assert!(f["analysed"].as_u64().unwrap() > 0, "{f}");
    assert!(
        status["analysis_ms"]["p50"].as_f64().unwrap() >= 30.0,
        "{status}"
    );
    assert!(status["version"].is_string() && status["uptime_s"].is_number());
    // The newest frame won: the last one delivered was analysed.
    assert_eq!(c.ask(json!({"cmd": "latest"}))["frame"]["seq"], 20);
}

#[test]
fn bad_requests_get_their_error_and_the_connection_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let svc = Service::replay(files, 20.0, false, Setup::default());
    let mut c = svc.client();
    c.send_raw(b"{\"cmd\": \"latest\"\n");
    assert_eq!(code(&c.read()), "bad_json");
    assert_eq!(code(&c.ask(json!({"cmd": "teleport"}))), "unknown_command");
    assert_eq!(
        code(&c.ask(json!({"cmd": "latest", "min_seq": -3}))),
        "bad_request"
    );
    assert_eq!(code(&c.ask(json!(["latest"]))), "bad_request");
    c.send_raw(&[0xff, 0xfe, b'\n']);
    assert_eq!(code(&c.read()), "bad_json");
    // An oversized line, then a request in the same write: both answered.
    let mut big = vec![b'x'; 70 * 1024];
    big.extend_from_slice(b"\n{\"cmd\":\"status\"}\n");
    c.send_raw(&big);
    let e = c.read();
    assert_eq!(code(&e), "line_too_long");
    assert!(e["error"]["message"].as_str().unwrap().contains("65536"));
    assert_eq!(c.read()["ok"], true);
    // The connection is still usable, and so is the server.
    assert_eq!(c.ask(json!({"cmd": "params"}))["ok"], true);
    assert_eq!(svc.client().ask(json!({"cmd": "status"}))["ok"], true);
}

#[test]
fn set_params_is_refused_unless_enabled_then_validated_and_applied() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let svc = Service::replay(files.clone(), 20.0, false, Setup::default());
    let mut c = svc.client();
    let e = c.ask(json!({"cmd": "set_params", "params": {"threshold": 70}}));
    assert_eq!(code(&e), "forbidden");
    assert_eq!(c.ask(json!({"cmd": "params"}))["params"]["threshold"], 60);
    drop(svc);

    let svc = Service::replay(
        files,
        20.0,
        false,
        Setup::server(ServerConfig {
            allow_set_params: true,
            ..Default::default()
        }),
    );
    svc.wait_for_results(1);
    let mut c = svc.client();
    let e = c.ask(json!({"cmd": "set_params", "params": {"e_max_um": 10.0}}));
    assert_eq!(code(&e), "invalid_params");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("e_max_um"),
        "{e}"
    );
    let e = c.ask(json!({"cmd": "set_params", "params": {"no_such_key": 1}}));
    assert_eq!(code(&e), "invalid_params");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("no_such_key"),
        "{e}"
    );
    let ok = c.ask(json!({"cmd": "set_params", "params": {"threshold": 70}}));
    assert_eq!(ok["params"]["threshold"], 70, "{ok}");
    assert_eq!(c.ask(json!({"cmd": "params"}))["params"]["threshold"], 70);
    // Frames analysed from now on use it.
    let seq = c.ask(json!({"cmd": "latest"}))["frame"]["seq"]
        .as_u64()
        .unwrap();
    let next = c.ask(json!({"cmd": "latest", "min_seq": seq + 1}));
    assert_eq!(next["params"]["threshold"], 70, "{}", next["params"]);
}

#[test]
fn a_stopped_source_is_never_served_as_fresh() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 2, (320, 256));
    let svc = Service::replay(
        files,
        50.0,
        true,
        Setup::server(ServerConfig {
            latest_wait_timeout_ms: 300,
            ..Default::default()
        }),
    );
    let mut c = svc.client();
    wait_until(Duration::from_secs(10), "the source to stop", || {
        c.ask(json!({"cmd": "status"}))["source"]["state"] == "stopped"
    });
    // The last frame read may still be in analysis when the source stops:
    // two answers 50 ms apart about one frame, each stale.
    let mut a = c.ask(json!({"cmd": "latest"}));
    let b = wait_until_every(
        Duration::from_secs(10),
        Duration::ZERO,
        "two answers about one frame",
        || {
            assert_eq!(
                (a["fresh"].clone(), a["source_state"].clone()),
                (json!(false), json!("stopped"))
            );
            std::thread::sleep(Duration::from_millis(50));
            let b = c.ask(json!({"cmd": "latest"}));
            if b["frame"]["seq"] == a["frame"]["seq"] {
                return Ok(b);
            }
            a = b;
            Err(format!("frames keep coming: {a}"))
        },
    );
    assert_eq!(b["fresh"], json!(false));
    assert!(b["age_ms"].as_f64().unwrap() > a["age_ms"].as_f64().unwrap() + 40.0);
    // No newer frame will come: min_seq times out with its error.
    let seq = b["frame"]["seq"].as_u64().unwrap();
    assert_eq!(
        code(&c.ask(json!({"cmd": "latest", "min_seq": seq}))),
        "timeout"
    );
    assert_eq!(c.ask(json!({"cmd": "status"}))["latest"]["fresh"], false);
}

#[test]
fn a_key_given_twice_is_refused_on_the_wire_and_the_connection_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let mut setup = Setup::default();
    setup.config.server.token = Some("right".into());
    let svc = Service::replay(files, 20.0, false, setup);
    let mut c = svc.client();
    c.send_raw(b"{\"cmd\":\"status\",\"token\":\"bad\",\"token\":\"right\"}\n");
    let v = c.read();
    assert_eq!(code(&v), "bad_request", "{v}");
    assert!(v["error"]["message"]
        .as_str()
        .unwrap()
        .contains("duplicate key `token`"));
    assert_eq!(
        c.ask(json!({"cmd": "status", "token": "right"}))["ok"],
        true
    );
}

#[test]
fn every_result_line_says_which_kind_of_source_made_it() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 2, (320, 256));
    let svc = Service::replay(files, 20.0, false, Setup::default());
    svc.wait_for_results(1);
    let mut c = svc.client();
    let latest = c.ask(json!({"cmd": "latest"}));
    assert_eq!(latest["source_kind"], "replay", "{latest}");
    let only = c.ask(json!({"cmd": "latest", "graspable_only": true}));
    assert_eq!(only["source_kind"], "replay", "{only}");
    let mut sub = svc.client();
    assert_eq!(sub.ask(json!({"cmd": "subscribe"}))["subscribed"], true);
    for _ in 0..2 {
        let line = sub.read();
        assert_eq!(line["source_kind"], "replay", "{line}");
    }
}
