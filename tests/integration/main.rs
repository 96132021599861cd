//! The integration tests: one binary, one module per area, small shared helpers.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod abuse;
mod analyze_cli;
mod annotations;
mod attempts;
mod calibrate_cli;
mod cli_docs;
#[cfg(feature = "gige")]
mod gige;
mod helpers;
mod live;
mod live_view;
mod logging;
mod metrics;
mod process_hardening;
mod properties;
mod protocol_hardening;
mod query_cli;
mod reasons;
mod schemas;
mod service;
mod sim_demo;
mod snapshot_hardening;
mod synth_eval;
mod tcp_hardening;
mod track;
mod web_hardening;

/// The built `fibregrasp` binary, ready for arguments.
pub fn fibregrasp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fibregrasp"))
}

/// Runs `fibregrasp` with `args` and returns what it did.
pub fn run<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    fibregrasp().args(args).output().expect("the binary runs")
}

/// Standard output as text.
pub fn stdout(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).expect("stdout is UTF-8")
}

/// Standard error as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8(out.stderr.clone()).expect("stderr is UTF-8")
}

/// Writes `img` to `dir/name` (format from the extension) and returns the path.
pub fn write_image(dir: &Path, name: &str, img: &image::GrayImage) -> PathBuf {
    let path = dir.join(name);
    img.save(&path).expect("test image written");
    path
}

/// A dark `w`x`h` frame, the background of the bench's backlit images.
pub fn dark_frame(w: u32, h: u32) -> image::GrayImage {
    image::GrayImage::from_pixel(w, h, image::Luma([20]))
}
