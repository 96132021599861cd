//! The service over real TCP on 127.0.0.1 ephemeral ports, with real threads:
//! a replay source of generated scenes feeds the real pipeline and server.

use std::time::{Duration, Instant};

use fibregrasp::config::ServerConfig;
use fibregrasp::contract::{AnalysisResult, FibreObject, Status};
use fibregrasp::params::AnalysisParams;
use image::GrayImage;
use serde_json::json;

use crate::helpers::{assert_counters_add_up, code, scenes, Serve, Service, Setup};

// ----- helpers -----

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
            analyze: slow,
            ..Default::default()
        },
    );
    let mut c = svc.client();
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        let s = c.ask(json!({"cmd": "status"}));
        assert_counters_add_up(&s);
        if s["source"]["state"] == "stopped" && s["frames"]["in_flight"] == 0 {
            break s;
        }
        assert!(Instant::now() < deadline, "{s}");
        std::thread::sleep(Duration::from_millis(5));
    };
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
fn a_stalled_subscriber_does_not_delay_another() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 2, (320, 256));
    let svc = Service::replay(
        files,
        30.0,
        false,
        Setup {
            analyze: fat,
            channel_capacity: 8,
            server: ServerConfig {
                subscriber_queue: 16,
                ..Default::default()
            },
        },
    );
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
        Setup {
            server: ServerConfig {
                allow_set_params: true,
                ..Default::default()
            },
            ..Default::default()
        },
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
        Setup {
            server: ServerConfig {
                latest_wait_timeout_ms: 300,
                ..Default::default()
            },
            ..Default::default()
        },
    );
    let mut c = svc.client();
    let deadline = Instant::now() + Duration::from_secs(10);
    while c.ask(json!({"cmd": "status"}))["source"]["state"] != "stopped" {
        assert!(Instant::now() < deadline);
        std::thread::sleep(Duration::from_millis(10));
    }
    // The last frame read may still be in analysis when the source stops:
    // two answers 50 ms apart about one frame, each stale.
    let mut a = c.ask(json!({"cmd": "latest"}));
    let b = loop {
        assert_eq!(
            (a["fresh"].clone(), a["source_state"].clone()),
            (json!(false), json!("stopped"))
        );
        std::thread::sleep(Duration::from_millis(50));
        let b = c.ask(json!({"cmd": "latest"}));
        if b["frame"]["seq"] == a["frame"]["seq"] {
            break b;
        }
        assert!(Instant::now() < deadline, "frames keep coming: {b}");
        a = b;
    };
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
fn connection_limit_and_idle_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let svc = Service::replay(
        files,
        20.0,
        false,
        Setup {
            server: ServerConfig {
                max_clients: 2,
                idle_timeout_s: 1,
                ..Default::default()
            },
            ..Default::default()
        },
    );
    let mut a = svc.client();
    let mut b = svc.client();
    assert_eq!(a.ask(json!({"cmd": "status"}))["ok"], true);
    assert_eq!(b.ask(json!({"cmd": "status"}))["ok"], true);
    // A full server makes room: the longest idle connection is evicted.
    let mut third = svc.client();
    assert_eq!(third.ask(json!({"cmd": "status"}))["ok"], true);
    assert_eq!(code(&a.read()), "evicted");
    assert!(a.closed());
    // Silent for over a second: told, and closed; which frees a place.
    std::thread::sleep(Duration::from_millis(1300));
    assert_eq!(code(&b.read()), "idle_timeout");
    assert!(b.closed());
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(svc.client().ask(json!({"cmd": "status"}))["ok"], true);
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
    let mut serve = Serve::start(
        &[
            "--fps".as_ref(),
            "20".as_ref(),
            "--replay".as_ref(),
            frames.as_ref(),
        ],
        &[
            ("NOTIFY_SOCKET", notify_path.as_ref()),
            ("RUST_LOG", "warn".as_ref()),
        ],
    );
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
