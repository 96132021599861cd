//! What the protocol refuses or tells a client, found by probing the service
//! as a hostile or buggy local program would: an HTTP request sent to the
//! JSON-lines port (what any web page in the bench's browser can make it
//! send), a `latest` waiting when the service stops, and a service that
//! must not start on a source nobody chose.

use std::io::Read;
use std::net::TcpStream;
use std::time::{Duration, Instant};

use serde_json::json;

use crate::helpers::{code, scenes, Serve, Service, Setup};

/// A service allowing `set_params`, so that a request that ran would show.
fn service_allowing_set_params(dir: &std::path::Path) -> Service {
    let files = scenes(dir, 2, (320, 256));
    let mut setup = Setup::default();
    setup.server.allow_set_params = true;
    let svc = Service::replay(files, 20.0, false, setup);
    svc.wait_for_results(1);
    svc
}

fn threshold(svc: &Service) -> u64 {
    let params = svc.client().ask(json!({"cmd": "params"}));
    params["params"]["threshold"]
        .as_u64()
        .unwrap_or_else(|| panic!("{params}"))
}

#[test]
fn an_http_request_to_the_json_port_is_closed_before_its_body_runs() {
    let dir = tempfile::tempdir().unwrap();
    let svc = service_allowing_set_params(dir.path());
    let before = threshold(&svc);
    let body = format!(
        "{}\n",
        json!({"cmd": "set_params", "params": {"threshold": before + 7}})
    );
    // What `curl -X POST --data-binary @body http://127.0.0.1:PORT/` and a
    // browser's no-cors `fetch` send.
    for request in [
        format!(
            "POST / HTTP/1.1\r\nHost: {}\r\nUser-Agent: curl/8.5.0\r\nAccept: */*\r\n\
             Content-Length: {}\r\nContent-Type: application/x-www-form-urlencoded\r\n\r\n{body}",
            svc.addr,
            body.len()
        ),
        format!(
            "POST /x HTTP/1.1\r\nHost: 127.0.0.1\r\nOrigin: http://evil.example\r\n\
             sec-fetch-mode: no-cors\r\nContent-Type: text/plain;charset=UTF-8\r\n\
             Content-Length: {}\r\n\r\n{body}",
            body.len()
        ),
    ] {
        let mut s = TcpStream::connect(svc.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        std::io::Write::write_all(&mut s, request.as_bytes()).unwrap();
        // The server closes: at most its one error line, then the end (or a
        // reset, when the unread body was still in its buffer).
        let mut answer = Vec::new();
        let _ = s.read_to_end(&mut answer);
        let answer = String::from_utf8_lossy(&answer);
        let lines: Vec<_> = answer.lines().collect();
        assert!(lines.len() <= 1, "{answer}");
        if let Some(line) = lines.first() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            assert_eq!(code(&v), "bad_request", "{v}");
            assert!(v["error"]["message"].as_str().unwrap().contains("HTTP"));
        }
        assert_eq!(threshold(&svc), before, "the body ran: {answer}");
    }
    // The same body as a request of its own does run: the check above can fail.
    let mut c = svc.client();
    c.send_raw(body.as_bytes());
    assert_eq!(c.read()["ok"], true);
    assert_eq!(threshold(&svc), before + 7);
}

#[test]
fn a_key_given_twice_is_refused_on_the_wire_and_the_connection_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let mut setup = Setup::default();
    setup.server.token = Some("right".into());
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
fn a_client_waiting_in_latest_gets_the_shutdown_line_at_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    scenes(&frames, 2, (320, 256));
    let config = dir.path().join("fibregrasp.toml");
    std::fs::write(
        &config,
        format!(
            "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 2.0\n\
             [server]\nlatest_wait_timeout_ms = 120000\n",
            frames.display().to_string()
        ),
    )
    .unwrap();
    let mut serve = Serve::start(&["--config".as_ref(), config.as_ref()], &[]);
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

#[test]
fn the_installed_configuration_does_not_start_until_a_source_is_chosen() {
    let installed = concat!(env!("CARGO_MANIFEST_DIR"), "/config/fibregrasp.toml");
    for args in [
        vec!["serve", "--listen", "127.0.0.1:0", "--config", installed],
        vec!["serve", "--listen", "127.0.0.1:0"],
    ] {
        let mut child = crate::fibregrasp()
            .args(&args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > Duration::from_secs(30) {
                let _ = child.kill();
                panic!("{args:?}: started without a source chosen");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        assert_eq!(status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("source.kind"), "{args:?}: {err}");
        for choice in ["\"gige\"", "\"replay\"", "\"sim\""] {
            assert!(err.contains(choice), "{args:?}: {err}");
        }
    }
    // Chosen on purpose, the same file serves, and says what it serves.
    let serve = Serve::start(
        &[
            "--config".as_ref(),
            installed.as_ref(),
            "--sim".as_ref(),
            "--fps".as_ref(),
            "20".as_ref(),
        ],
        &[],
    );
    let mut c = serve.client();
    let deadline = Instant::now() + Duration::from_secs(60);
    let latest = loop {
        let v = c.ask(json!({"cmd": "latest"}));
        if v["ok"] == true || Instant::now() > deadline {
            break v;
        }
    };
    assert_eq!(latest["ok"], true, "{latest}");
    assert_eq!(latest["source_kind"], "sim", "{latest}");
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

#[test]
fn serve_refuses_flags_it_cannot_honour_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-frames");
    let missing = missing.to_str().unwrap();
    for (args, flag, says) in [
        (
            vec!["serve", "--listen", "127.0.0.1:0", "--replay", missing],
            "`--replay`",
            "no such file or directory",
        ),
        (
            vec!["serve", "--listen", "127.0.0.1:0", "--sim", "--fps", "0"],
            "`--fps`",
            "got 0",
        ),
    ] {
        let out = crate::run(&args);
        let err = crate::stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag) && err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("source.replay.fps"), "{err}");
    }
}
