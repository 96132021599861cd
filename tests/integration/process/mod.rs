//! `fibregrasp serve` as a process, run as a child (so its limits and
//! signals are its own) on 127.0.0.1 with its log captured: signals and
//! systemd's notifications ([`signals`]), what it refuses at start-up and
//! how instances share a machine ([`startup`]), a low descriptor limit
//! ([`descriptors`]), replay files swapped or deleted ([`replay_files`]),
//! and the log as the person who installs it reads it ([`logging`]).

use std::path::{Path, PathBuf};

use crate::helpers::{scenes, Serve, ServeBuilder};

mod descriptors;
mod logging;
mod replay_files;
mod signals;
mod startup;

/// `fibregrasp serve` logging at `info`, the level these tests read.
fn serve() -> ServeBuilder {
    Serve::builder().env("RUST_LOG", "info")
}

/// A configuration replaying `dir/frames` at 20 fps with a watchdog of
/// `watchdog_ms`.
fn replay_config(dir: &Path, watchdog_ms: u32) -> String {
    format!(
        "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\nwatchdog_ms = {watchdog_ms}\n",
        dir.join("frames")
    )
}

/// `n` small scenes in `dir/frames`.
fn frames(dir: &Path, n: u64) -> Vec<PathBuf> {
    let frames = dir.join("frames");
    std::fs::create_dir(&frames).unwrap();
    scenes(&frames, n, (160, 120))
}

/// The frames a status counts as analysed.
fn analysed(s: &serde_json::Value) -> u64 {
    s["frames"]["analysed"].as_u64().unwrap()
}

/// The frames a status counts as skipped.
fn skipped(s: &serde_json::Value) -> u64 {
    s["frames"]["skipped"].as_u64().unwrap()
}

/// The source's state in a status.
fn state(s: &serde_json::Value) -> &str {
    s["source"]["state"].as_str().unwrap()
}
