//! The integration tests: one binary, one module per area, small shared helpers.
//!
//! Layout: [`server`] the TCP protocol (its commands, subscriptions,
//! limits, abuse, pictures, schemas and `query`); [`page`] the live page
//! (its routes, its hardening, the browser); [`annotate`] the annotation
//! page and API and the evaluation of annotations; [`attempts`] grasp
//! attempts; [`pairs`] fibre pairs for bonds; [`process`] `serve` as a
//! process (signals, systemd, start-up, descriptors, replay files, the
//! log); [`analysis`] the analysis and its offline tools (`analyze`,
//! properties, reasons, `synth`/`eval`, `tune`);
//! [`calibration`]; [`track`] the tracker and the demo; [`metrics`];
//! [`cli_docs`] the command line's documents. [`helpers`] starts the
//! service (in this process or as `serve`), talks to it and waits;
//! [`browser`] drives headless Chromium for the pages' tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod analysis;
mod annotate;
mod attempts;
mod browser;
mod calibration;
mod cli_docs;
mod doc_links;
#[cfg(feature = "gige")]
mod gige;
mod helpers;
mod layout;
mod metrics;
mod page;
mod pairs;
mod process;
#[path = "../../src/property_cases.rs"]
mod property_cases;
mod server;
mod track;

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

/// `fibregrasp synth` of three 1000×800 frames without the ring, of 5 to 10
/// fibres each, from `seed`, into `out` (images, truth and annotations).
pub fn synth_small_set(out: &Path, seed: u64) {
    let seed = seed.to_string();
    let s = run([
        "synth",
        "--seed",
        &seed,
        "--count",
        "3",
        "--fibres",
        "5..10",
        "--size",
        "1000x800",
        "--no-ring",
        "--out",
    ]
    .iter()
    .map(std::ffi::OsStr::new)
    .chain([out.as_os_str()]));
    assert!(s.status.success(), "{}", stderr(&s));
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
