//! `fibregrasp query` as a bench programmer first uses it: the protocol's
//! command names, readable output, and usage errors that exit 2.

use serde_json::{json, Value};

use crate::helpers::{scenes, Service, Setup};
use crate::{run, stdout};

fn service() -> (tempfile::TempDir, Service) {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 2, (320, 256));
    let mut setup = Setup::default();
    setup.config.server.allow_set_params = true;
    let svc = Service::replay(files, 20.0, false, setup);
    svc.wait_for_results(1);
    (dir, svc)
}

#[test]
fn query_takes_the_protocols_command_names() {
    let (_dir, svc) = service();
    let addr = svc.addr.to_string();
    let out = run([
        "query",
        "--addr",
        &addr,
        "set_params",
        "--params",
        r#"{"threshold":71}"#,
    ]);
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let params = svc.client().ask(json!({"cmd": "params"}));
    assert_eq!(params["params"]["threshold"], 71, "{params}");
    // Accepted as a command (the service, which does not track here, answers it).
    let out = run([
        "query",
        "--addr",
        &addr,
        "stage_move",
        "--options",
        r#"{"rotation_deg":5}"#,
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", crate::stderr(&out));
    let answer: Value = serde_json::from_str(stdout(&out).trim()).unwrap();
    assert_eq!(answer["error"]["code"], "no_tracking", "{answer}");
    let out = run(["query", "--addr", &addr, "track"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "track without --id is a usage error"
    );
    let out = run([
        "query",
        "--addr",
        &addr,
        "latest",
        "--options",
        r#"{"cmd":"status"}"#,
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_snapshot_without_out_is_a_usage_error() {
    let (_dir, svc) = service();
    let addr = svc.addr.to_string();
    let out = run(["query", "--addr", &addr, "snapshot", "--scale", "0.5"]);
    assert_eq!(out.status.code(), Some(2), "{}", crate::stderr(&out));
    assert!(
        crate::stderr(&out).contains("--out"),
        "{}",
        crate::stderr(&out)
    );
    // Nothing on stdout: the picture is not printed instead.
    assert!(stdout(&out).is_empty(), "{}", stdout(&out));
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("now.png");
    let out = run([
        "query",
        "--addr",
        &addr,
        "snapshot",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", crate::stderr(&out));
    assert!(image::open(&png).is_ok());
}

#[test]
fn query_prints_a_summary_or_indented_json_on_request() {
    let (_dir, svc) = service();
    let addr = svc.addr.to_string();
    let out = run(["query", "--addr", &addr, "latest", "--summary"]);
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let text = stdout(&out);
    assert_eq!(text.lines().count(), 1, "{text}");
    assert!(text.starts_with("seq "), "{text}");
    assert!(
        text.contains(" replay ") && text.contains(" objects"),
        "{text}"
    );
    let out = run(["query", "--addr", &addr, "latest", "--pretty"]);
    assert!(out.status.success());
    let text = stdout(&out);
    assert!(text.lines().count() > 10, "{text}");
    let doc: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["source_kind"], "replay");
}

#[test]
fn query_takes_the_address_and_the_token_from_the_environment() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let mut setup = Setup::default();
    setup.config.server.token = Some("a-long-enough-secret".into());
    let svc = Service::replay(files, 20.0, false, setup);
    svc.wait_for_results(1);
    let query = |token: Option<&str>| {
        let mut cmd = crate::fibregrasp();
        cmd.args(["query", "status"])
            .env("FIBREGRASP_ADDR", svc.addr.to_string())
            .env_remove("FIBREGRASP_TOKEN");
        if let Some(t) = token {
            cmd.env("FIBREGRASP_TOKEN", t);
        }
        cmd.output().unwrap()
    };
    let out = query(Some("a-long-enough-secret"));
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let answer: Value = serde_json::from_str(stdout(&out).trim()).unwrap();
    assert_eq!(answer["ok"], true, "{answer}");
    // The address came from the environment: without the token, the same
    // service refuses.
    let out = query(None);
    assert_eq!(out.status.code(), Some(1), "{}", crate::stderr(&out));
    assert!(stdout(&out).contains("unauthorized"), "{}", stdout(&out));
}

#[test]
fn query_sends_every_command_of_the_protocols_list_and_the_service_knows_each() {
    use fibregrasp::protocol::command::CommandName;
    let (dir, svc) = service();
    let addr = svc.addr.to_string();
    let png = dir.path().join("snap.png");
    for c in CommandName::ALL {
        // What query itself needs of a command (anything else: --options).
        let extra: Vec<&str> = match c {
            CommandName::SetParams => vec!["--params", r#"{"threshold":60}"#],
            CommandName::Track => vec!["--id", "1"],
            CommandName::Snapshot => vec!["--out", png.to_str().unwrap(), "--scale", "0.25"],
            CommandName::Subscribe => vec!["--count", "1"],
            CommandName::AttemptBegin | CommandName::AttemptEnd => vec!["1"],
            _ => vec![],
        };
        let dashed = c.as_str().replace('_', "-");
        for spelling in [c.as_str(), dashed.as_str()] {
            let out = run(["query", "--addr", &addr, spelling]
                .into_iter()
                .chain(extra.iter().copied()));
            let said = format!("{spelling}: {}{}", stdout(&out), crate::stderr(&out));
            assert_ne!(out.status.code(), Some(2), "query refused {said}");
            let first = stdout(&out);
            let answer: Value = serde_json::from_str(first.lines().next().unwrap_or(""))
                .unwrap_or_else(|e| panic!("{said}: {e}"));
            assert_ne!(
                answer["error"]["code"], "unknown_command",
                "the service does not know {said}"
            );
        }
    }
}

/// `fibregrasp query latest | head -c 1500`: the reader closes the pipe
/// before (or while) the answer is written; the command ends quietly, with
/// no `Broken pipe` on the terminal, as other tools on a pipe do.
#[test]
fn query_on_a_closed_pipe_ends_quietly() {
    use std::os::fd::{FromRawFd, OwnedFd};
    use std::process::Stdio;
    let (_dir, svc) = service();
    let addr = svc.addr.to_string();
    for args in [
        vec!["latest"],
        vec!["latest", "--pretty"],
        vec!["subscribe", "--count", "3"],
    ] {
        let mut fds = [0; 2];
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        let (read, write) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
        drop(read);
        let out = crate::fibregrasp()
            .args(["query", "--addr", &addr])
            .args(&args)
            .stdout(Stdio::from(write))
            .output()
            .unwrap();
        let err = crate::stderr(&out);
        assert!(out.status.success(), "{args:?}: {:?} {err}", out.status);
        assert!(
            !err.contains("Broken pipe") && !err.contains("os error"),
            "{args:?}: {err}"
        );
    }
}
