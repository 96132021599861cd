//! Replay files swapped or deleted under a running `fibregrasp serve`: a
//! file turned into a FIFO is skipped by name while frames keep coming;
//! every file deleted stalls the source within its watchdog, and it runs
//! again when they are back.

use std::time::{Duration, Instant};

use serde_json::json;

use super::{analysed, frames, replay_config, serve, skipped, state};
use crate::helpers::wait_until_every;

#[test]
fn a_replay_file_swapped_for_a_fifo_is_skipped_by_name_and_frames_keep_coming() {
    let dir = tempfile::tempdir().unwrap();
    let files = frames(dir.path(), 3);
    let serve = serve().config(replay_config(dir.path(), 3000)).start();
    serve.wait_status(Duration::from_secs(20), "a first result", |s| {
        analysed(s) >= 1
    });
    // Listed as a file at start; a FIFO nobody writes to from now on.
    std::fs::remove_file(&files[1]).unwrap();
    let c = std::ffi::CString::new(files[1].to_str().unwrap()).unwrap();
    // SAFETY: a plain system call with a valid path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let swapped = serve.status();
    let s = serve.wait_status(Duration::from_secs(20), "the FIFO skipped twice", |s| {
        skipped(s) >= skipped(&swapped) + 2 && analysed(s) >= analysed(&swapped) + 4
    });
    assert_eq!(state(&s), "running", "{s}");
    let last = s["source"]["stats"]["last_skipped"].as_str().unwrap();
    assert!(
        last.contains("scene0001.png") && last.contains("FIFO"),
        "{s}"
    );
    let log = serve.log();
    assert!(
        log.lines().any(|l| l.contains("frame skipped")
            && l.contains("scene0001.png")
            && l.contains("FIFO")),
        "{log}"
    );
}

#[test]
fn a_replay_with_every_file_deleted_is_stalled_within_its_watchdog_and_runs_again_when_they_are_back(
) {
    let dir = tempfile::tempdir().unwrap();
    let files = frames(dir.path(), 3);
    let saved: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let serve = serve().config(replay_config(dir.path(), 1000)).start();
    serve.wait_status(Duration::from_secs(20), "a first result", |s| {
        analysed(s) >= 1 && state(s) == "running"
    });
    for f in &files {
        std::fs::remove_file(f).unwrap();
    }
    let deleted = Instant::now();
    let s = serve.wait_status(Duration::from_secs(20), "stalled", |s| {
        state(s) == "stalled"
    });
    let took = deleted.elapsed();
    assert!(
        took <= Duration::from_millis(2000),
        "stalled after {took:?}"
    );
    let why = s["source"]["message"].as_str().unwrap();
    assert!(
        why.contains("watchdog_ms") && why.contains("No such file"),
        "{s}"
    );
    let latest = serve.client().ask(json!({"cmd": "latest"}));
    assert_eq!(latest["fresh"], false, "{latest}");
    assert_eq!(latest["source_state"], "stalled", "{latest}");

    // Stalled for a while: the skips are counted, but not each logged.
    let before = serve.status();
    let s = serve.wait_status(Duration::from_secs(20), "more skips", |s| {
        skipped(s) >= skipped(&before) + 20
    });
    assert_eq!(state(&s), "stalled");
    let skip_lines = serve
        .log()
        .lines()
        .filter(|l| l.contains("frame skipped"))
        .count();
    assert!(
        skip_lines <= 3 && skipped(&s) >= 20,
        "{skip_lines} lines for {} skips:\n{}",
        skipped(&s),
        serve.log()
    );

    for (f, bytes) in files.iter().zip(&saved) {
        std::fs::write(f, bytes).unwrap();
    }
    serve.wait_status(Duration::from_secs(20), "running again", |s| {
        state(s) == "running" && analysed(s) > analysed(&before)
    });
    wait_until_every(
        Duration::from_secs(20),
        Duration::from_millis(50),
        "a fresh result",
        || {
            let latest = serve.client().ask(json!({"cmd": "latest"}));
            if latest["fresh"] == true {
                assert_eq!(latest["source_state"], "running", "{latest}");
                return Ok(());
            }
            Err(latest)
        },
    );
}
