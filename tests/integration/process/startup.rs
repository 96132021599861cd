//! What `fibregrasp serve` refuses at start-up and how instances share a
//! machine: the installed configuration does not start until a source is
//! chosen, flags it cannot honour are named, two instances of one
//! configuration serve on ports of their own, and a port in use fails at
//! once, before the source is opened.

use std::io::Read;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::{analysed, frames, replay_config, serve};
use crate::helpers::{wait_until, wait_until_every, Serve};

/// A child killed when dropped, however the test ends.
struct Reaped(std::process::Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn the_installed_configuration_does_not_start_until_a_source_is_chosen() {
    let installed = concat!(env!("CARGO_MANIFEST_DIR"), "/config/fibregrasp.toml");
    for args in [
        vec!["serve", "--listen", "127.0.0.1:0", "--config", installed],
        vec!["serve", "--listen", "127.0.0.1:0"],
    ] {
        let mut child = Reaped(
            crate::fibregrasp()
                .args(&args)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap(),
        );
        let status = wait_until(
            Duration::from_secs(30),
            &format!("{args:?} to refuse to start without a source chosen"),
            || child.0.try_wait().unwrap().ok_or("still running"),
        );
        let mut err = String::new();
        child
            .0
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
    let serve = Serve::builder()
        .args(["--config", installed, "--sim", "--fps", "20"])
        .start();
    let mut c = serve.client();
    let latest = wait_until_every(Duration::from_secs(60), Duration::ZERO, "a result", || {
        let v = c.ask(json!({"cmd": "latest"}));
        match v["ok"] == true {
            true => Ok(v),
            false => Err(v),
        }
    });
    assert_eq!(latest["ok"], true, "{latest}");
    assert_eq!(latest["source_kind"], "sim", "{latest}");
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

#[test]
fn two_instances_of_one_configuration_serve_side_by_side_on_ports_of_their_own() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2);
    // A configuration with the page on 8080, as the demo's: each instance
    // is given another address for it (never 8080 itself, which may be taken).
    let mut config = replay_config(dir.path(), 0);
    config.push_str("[web]\nenabled = true\nlisten = \"127.0.0.1:8080\"\n");
    // `--web` is the flag's short name.
    let mut serves: Vec<Serve> = ["--web-listen", "--web"]
        .into_iter()
        .map(|flag| serve().config(&config).args([flag, "127.0.0.1:0"]).start())
        .collect();
    let webs: Vec<SocketAddr> = serves.iter_mut().map(|s| s.web_addr()).collect();
    assert_ne!(serves[0].addr, serves[1].addr);
    assert_ne!(webs[0], webs[1]);
    for (serve, web) in serves.iter().zip(&webs) {
        assert!(web.ip().is_loopback() && web.port() != 8080, "{web}");
        serve.wait_status(Duration::from_secs(20), "frames analysed", |s| {
            analysed(s) > 0
        });
        let (code, _, body) = crate::page::http_get(*web, "/status.json");
        assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
        let page: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(page["source"]["kind"], "replay", "{page}");
        // The replay's configured rate, as the page's counters show it.
        assert_eq!(page["source"]["stats"]["fps"], 20.0, "{page}");
    }
}

#[test]
fn a_port_in_use_fails_at_once_naming_it_without_opening_the_source() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2);
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let taken_addr = taken.local_addr().unwrap().to_string();
    let replay = dir.path().join("fibregrasp.toml");
    std::fs::write(&replay, replay_config(dir.path(), 0)).unwrap();
    let mut configs = vec![("replay", replay.clone())];
    if cfg!(feature = "gige") {
        // A camera by address on loopback: with the port refused first,
        // nothing is ever sent to it.
        let gige = dir.path().join("gige.toml");
        std::fs::write(
            &gige,
            "[source]\nkind = \"gige\"\n\n[source.gige]\naddress = \"127.0.0.1\"\n",
        )
        .unwrap();
        configs.push(("gige", gige));
    }
    let mut cases: Vec<(&str, PathBuf, Vec<&str>, &str)> = configs
        .into_iter()
        .map(|(kind, config)| (kind, config, vec!["--listen", &taken_addr], "server.listen"))
        .collect();
    // The page's port in use, the TCP port free.
    cases.push((
        "replay",
        replay,
        vec!["--listen", "127.0.0.1:0", "--web-listen", &taken_addr],
        "web.listen",
    ));
    for (kind, config, flags, key) in cases {
        let t0 = Instant::now();
        let out = crate::fibregrasp()
            .args(["serve", "--config", config.to_str().unwrap()])
            .args(&flags)
            .env("RUST_LOG", "debug")
            .output()
            .unwrap();
        let took = t0.elapsed();
        let log = crate::stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{kind} {flags:?}: {log}");
        assert!(
            log.contains(&format!("{key}: cannot listen on {taken_addr}")),
            "{kind} {flags:?}: the error does not name {key} and {taken_addr}: {log}"
        );
        assert!(
            !log.contains("source open") && !log.contains("camera"),
            "{kind} {flags:?}: the source was opened before the port was refused: {log}"
        );
        assert!(
            crate::stdout(&out).is_empty(),
            "{kind}: {}",
            crate::stdout(&out)
        );
        // At once: no camera timeout or replay scan before the refusal
        // (generous for a loaded machine).
        assert!(
            took < Duration::from_secs(10),
            "{kind} {flags:?}: took {took:?}"
        );
    }
    drop(taken);
}
