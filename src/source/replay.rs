//! The replay camera: image files played back at a frame rate, once or
//! looping. It is the fake camera of the tests and of bench rehearsals.
//!
//! Every file is opened without blocking and checked to be a regular file
//! before it is read, so a FIFO, a device or a directory put in a frame's
//! place is skipped by name instead of holding the acquisition for good.
//! A replay that delivers no good frame for its watchdog (`watchdog_ms`:
//! every file deleted, unreadable or broken) reports itself
//! [`Stalled`](SourceState::Stalled) with the reason, until a good frame
//! comes again.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use image::GrayImage;

use super::pace::Pacer;
use super::{Frame, FrameSource, Next, SourceError, SourceState};
use crate::imageio::ImageLimits;

/// File extensions taken from a directory (others, e.g. a README, are ignored).
const IMAGE_EXTENSIONS: &[&str] = &["png", "tif", "tiff", "bmp", "pgm", "pnm", "jpg", "jpeg"];

/// The watchdog unless set otherwise: `[source.replay] watchdog_ms`'s default.
pub const DEFAULT_WATCHDOG: Duration = Duration::from_millis(3000);

/// Plays image files as frames.
pub struct ReplaySource {
    /// The files, in playing order.
    files: Vec<PathBuf>,
    /// The configured rate (frames per second), as `status` shows it.
    fps: f64,
    /// When each frame is due (a schedule, so decoding time does not slow the rate).
    pacer: Pacer,
    /// Stop after the last file instead of starting again.
    once: bool,
    /// Limits every file is checked against, as for a camera's frames.
    limits: ImageLimits,
    /// Index of the next file to play.
    next_index: usize,
    /// Sequence number of the next frame (unusable files use one up, as a
    /// camera's lost frame would).
    next_seq: u64,
    /// Set once a `once` replay has played every file.
    finished: bool,
    /// No good frame for this long is a stall (`None`: never); at least two
    /// frame intervals, so a slow replay is not called stalled between frames.
    watchdog: Option<Duration>,
    /// When the last good frame was delivered (or the replay started).
    last_good: Instant,
    /// Files skipped since the last good frame.
    skipped_in_a_row: u64,
    /// The last skipped file and why, for `status` and the stall's reason.
    last_skipped: Option<String>,
    /// Why the replay is stalled, set when the watchdog runs out and kept
    /// unchanged until a good frame comes (so the state does not change
    /// with every file skipped).
    stalled: Option<String>,
}

impl ReplaySource {
    /// A replay of `files` in this order.
    pub fn from_files(
        files: Vec<PathBuf>,
        fps: f64,
        once: bool,
        limits: ImageLimits,
    ) -> Result<Self, SourceError> {
        if files.is_empty() {
            return Err(SourceError::File {
                path: "(replay)".into(),
                reason: "no files to replay".into(),
            });
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(SourceError::BadFrame(format!(
                "replay fps must be positive, got {fps}"
            )));
        }
        let interval = Duration::from_secs_f64(1.0 / fps);
        Ok(ReplaySource {
            files,
            fps,
            pacer: Pacer::new(interval),
            once,
            limits,
            next_index: 0,
            next_seq: 0,
            finished: false,
            watchdog: Some(DEFAULT_WATCHDOG.max(interval * 2)),
            last_good: Instant::now(),
            skipped_in_a_row: 0,
            last_skipped: None,
            stalled: None,
        })
    }

    /// Calls the replay stalled after `watchdog` without a good frame (at
    /// least two frame intervals); `None` never does.
    pub fn with_watchdog(mut self, watchdog: Option<Duration>) -> Self {
        self.watchdog = watchdog.map(|w| w.max(self.pacer.interval() * 2));
        self
    }

    /// Enters the stall when the watchdog has run out, with the reason.
    fn check_watchdog(&mut self) {
        let Some(limit) = self.watchdog else { return };
        if self.stalled.is_some() || self.last_good.elapsed() < limit {
            return;
        }
        let mut why = format!("no good frame for {} ms (watchdog_ms)", limit.as_millis());
        if let Some(last) = &self.last_skipped {
            why.push_str(&format!(
                ": {} files in a row could not be used, the last one {last}",
                self.skipped_in_a_row
            ));
        }
        self.stalled = Some(why);
    }

    /// A replay of the image files of `dir`, in name order.
    pub fn from_dir(
        dir: &Path,
        fps: f64,
        once: bool,
        limits: ImageLimits,
    ) -> Result<Self, SourceError> {
        let err = |reason: String| SourceError::File {
            path: dir.display().to_string(),
            reason,
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map_err(|e| err(e.to_string()))?
            .filter_map(|entry| entry.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(err(format!(
                "no image files ({}) in the directory",
                IMAGE_EXTENSIONS.join(", ")
            )));
        }
        Self::from_files(files, fps, once, limits)
    }

    /// The files, in playing order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

/// What a file that is not a regular one is, for the message skipping it.
fn not_regular(kind: std::fs::FileType) -> &'static str {
    if kind.is_dir() {
        "a directory"
    } else if kind.is_fifo() {
        "a FIFO"
    } else if kind.is_socket() {
        "a socket"
    } else if kind.is_char_device() || kind.is_block_device() {
        "a device"
    } else {
        "not a file"
    }
}

/// Opens `path` without blocking (a FIFO without a writer would block an
/// ordinary open for good) and checks, on the opened handle, that it is a
/// regular file: what is checked is what is read, even if the name was
/// replaced after the directory was listed.
fn open_regular(path: &Path) -> Result<File, SourceError> {
    let err = |reason: String| SourceError::File {
        path: path.display().to_string(),
        reason,
    };
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|e| err(e.to_string()))?;
    let kind = file.metadata().map_err(|e| err(e.to_string()))?.file_type();
    if !kind.is_file() {
        return Err(err(format!(
            "not a regular file ({}): skipped",
            not_regular(kind)
        )));
    }
    // Reading a regular file never blocks; the flag changes nothing there.
    Ok(file)
}

/// Reads one file into 8-bit grey within the limits.
fn load(path: &Path, limits: &ImageLimits) -> Result<GrayImage, SourceError> {
    let file = open_regular(path)?;
    let origin = path.display().to_string();
    crate::imageio::read_gray_file(file, &origin, limits).map_err(|e| SourceError::File {
        path: origin.clone(),
        reason: e.kind.to_string(),
    })
}

impl FrameSource for ReplaySource {
    fn describe(&self) -> String {
        format!(
            "replay of {} files at {:.3} fps, {}",
            self.files.len(),
            self.fps,
            if self.once { "once" } else { "looping" }
        )
    }

    fn next(&mut self) -> Next {
        if self.finished {
            return Next::Finished;
        }
        if !self.pacer.wait() {
            self.check_watchdog();
            return Next::Waiting;
        }
        let path = self.files[self.next_index].clone();
        self.next_index += 1;
        if self.next_index == self.files.len() {
            self.next_index = 0;
            self.finished = self.once;
        }
        let seq = self.next_seq;
        self.next_seq += 1;
        match load(&path, &self.limits) {
            Ok(image) => {
                self.last_good = Instant::now();
                self.skipped_in_a_row = 0;
                self.stalled = None;
                Next::Frame(Frame {
                    seq,
                    captured: SystemTime::now(),
                    image,
                })
            }
            Err(e) => {
                self.skipped_in_a_row += 1;
                self.last_skipped = Some(e.to_string());
                self.check_watchdog();
                Next::Skipped(e)
            }
        }
    }

    fn state(&self) -> SourceState {
        if self.finished {
            SourceState::Stopped
        } else if let Some(why) = &self.stalled {
            SourceState::Stalled(why.clone())
        } else {
            SourceState::Running
        }
    }

    /// The configured rate (`fps`; the rate achieved is the hub's
    /// `frames.fps_measured`), the files and what was skipped.
    fn stats(&self) -> serde_json::Value {
        serde_json::json!({
            "fps": self.fps,
            "files": self.files.len(),
            "next_file": self.next_index,
            "skipped_in_a_row": self.skipped_in_a_row,
            "last_skipped": self.last_skipped,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    fn write_png(dir: &Path, name: &str, value: u8) -> PathBuf {
        let p = dir.join(name);
        GrayImage::from_pixel(8, 6, image::Luma([value]))
            .save(&p)
            .unwrap();
        p
    }

    #[test]
    fn plays_a_directory_in_name_order_once() {
        let dir = tempfile::tempdir().unwrap();
        write_png(dir.path(), "b.png", 2);
        write_png(dir.path(), "a.png", 1);
        std::fs::write(dir.path().join("notes.txt"), "not an image").unwrap();
        let mut s =
            ReplaySource::from_dir(dir.path(), 1000.0, true, ImageLimits::default()).unwrap();
        let mut seen = Vec::new();
        loop {
            match s.next() {
                Next::Frame(f) => seen.push((f.seq, f.image.get_pixel(0, 0)[0])),
                Next::Finished => break,
                other => panic!("unexpected {other:?}"),
            }
        }
        assert_eq!(seen, vec![(0, 1), (1, 2)]);
        assert_eq!(s.state(), SourceState::Stopped);
    }

    #[test]
    fn an_unreadable_file_is_skipped_with_its_name_and_play_goes_on() {
        let dir = tempfile::tempdir().unwrap();
        let good = write_png(dir.path(), "good.png", 7);
        let bad = dir.path().join("broken.png");
        std::fs::write(&bad, b"\x89PNG but not really").unwrap();
        let mut s =
            ReplaySource::from_files(vec![bad, good], 1000.0, false, ImageLimits::default())
                .unwrap();
        match s.next() {
            Next::Skipped(e) => assert!(e.to_string().contains("broken.png"), "{e}"),
            other => panic!("expected a skip, got {other:?}"),
        }
        match s.next() {
            Next::Frame(f) => assert_eq!((f.seq, f.image.get_pixel(0, 0)[0]), (1, 7)),
            other => panic!("expected a frame, got {other:?}"),
        }
        // Looping: the broken file comes round again, and is skipped again.
        assert!(matches!(s.next(), Next::Skipped(_)));
        assert_eq!(s.state(), SourceState::Running);
    }

    #[test]
    fn a_directory_named_like_an_image_and_a_vanished_file_are_skipped_by_name() {
        let dir = tempfile::tempdir().unwrap();
        write_png(dir.path(), "a.png", 1);
        std::fs::create_dir(dir.path().join("b.png")).unwrap();
        let gone = write_png(dir.path(), "c.png", 3);
        write_png(dir.path(), "d.png", 4);
        let mut s =
            ReplaySource::from_dir(dir.path(), 1000.0, true, ImageLimits::default()).unwrap();
        // Listed when the replay opened the directory, deleted before its turn.
        std::fs::remove_file(&gone).unwrap();
        let mut seen = Vec::new();
        loop {
            match s.next() {
                Next::Frame(f) => seen.push(format!("{}:{}", f.seq, f.image.get_pixel(0, 0)[0])),
                Next::Skipped(e) => {
                    let name = if e.to_string().contains("b.png") {
                        "b.png"
                    } else {
                        assert!(e.to_string().contains("c.png"), "{e}");
                        "c.png"
                    };
                    seen.push(format!("skipped {name}"));
                }
                Next::Finished => break,
                Next::Waiting => {}
            }
        }
        assert_eq!(seen, ["0:1", "skipped b.png", "skipped c.png", "3:4"]);
    }

    #[test]
    fn an_image_over_the_size_limit_in_a_directory_is_skipped_and_play_goes_on() {
        let dir = tempfile::tempdir().unwrap();
        write_png(dir.path(), "a.png", 1);
        GrayImage::new(40, 6)
            .save(dir.path().join("b.png"))
            .unwrap();
        write_png(dir.path(), "c.png", 3);
        let limits = ImageLimits {
            max_width: 16,
            ..ImageLimits::default()
        };
        let mut s = ReplaySource::from_dir(dir.path(), 1000.0, true, limits).unwrap();
        assert!(matches!(s.next(), Next::Frame(f) if f.seq == 0));
        match s.next() {
            Next::Skipped(e) => {
                let msg = e.to_string();
                assert!(msg.contains("b.png") && msg.contains("exceeds"), "{msg}");
            }
            other => panic!("expected a skip, got {other:?}"),
        }
        assert!(matches!(s.next(), Next::Frame(f) if f.seq == 2));
        assert!(matches!(s.next(), Next::Finished));
    }

    #[test]
    fn too_large_images_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_png(dir.path(), "big.png", 0);
        let limits = ImageLimits {
            max_width: 4,
            ..ImageLimits::default()
        };
        let mut s = ReplaySource::from_files(vec![p], 1000.0, true, limits).unwrap();
        match s.next() {
            Next::Skipped(e) => assert!(e.to_string().contains("exceeds"), "{e}"),
            other => panic!("expected a skip, got {other:?}"),
        }
    }

    #[test]
    fn paces_frames_at_the_set_rate() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_png(dir.path(), "a.png", 0);
        let mut s = ReplaySource::from_files(vec![p], 50.0, false, ImageLimits::default()).unwrap();
        let start = Instant::now();
        for _ in 0..6 {
            assert!(matches!(s.next(), Next::Frame(_)));
        }
        // Five intervals of 20 ms at least (the first frame is due at once).
        assert!(
            start.elapsed() >= Duration::from_millis(100),
            "{:?}",
            start.elapsed()
        );
    }

    #[test]
    fn a_fifo_in_a_frame_s_place_is_skipped_by_name_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        write_png(dir.path(), "a.png", 1);
        let swapped = write_png(dir.path(), "b.png", 2);
        write_png(dir.path(), "c.png", 3);
        let mut s =
            ReplaySource::from_dir(dir.path(), 1000.0, true, ImageLimits::default()).unwrap();
        // Listed as a file; a FIFO (with no writer) by the time it is played.
        std::fs::remove_file(&swapped).unwrap();
        let c = std::ffi::CString::new(swapped.as_os_str().as_encoded_bytes()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        let start = Instant::now();
        assert!(matches!(s.next(), Next::Frame(f) if f.seq == 0));
        match s.next() {
            Next::Skipped(e) => {
                let msg = e.to_string();
                assert!(msg.contains("b.png") && msg.contains("FIFO"), "{msg}");
            }
            other => panic!("expected a skip, got {other:?}"),
        }
        assert!(matches!(s.next(), Next::Frame(f) if f.seq == 2));
        assert!(
            start.elapsed() < Duration::from_secs(2),
            "{:?}",
            start.elapsed()
        );
        assert!(s.stats()["last_skipped"]
            .as_str()
            .unwrap()
            .contains("b.png"));
    }

    #[test]
    fn status_shows_the_configured_rate() {
        let dir = tempfile::tempdir().unwrap();
        let a = write_png(dir.path(), "a.png", 1);
        let s = ReplaySource::from_files(vec![a], 9.0, false, ImageLimits::default()).unwrap();
        assert_eq!(s.stats()["fps"], 9.0);
        assert!(s.describe().contains("at 9.000 fps"), "{}", s.describe());
    }

    #[test]
    fn no_good_frame_for_the_watchdog_is_a_stall_until_one_comes() {
        let dir = tempfile::tempdir().unwrap();
        let a = write_png(dir.path(), "a.png", 1);
        let mut s = ReplaySource::from_files(vec![a.clone()], 100.0, false, ImageLimits::default())
            .unwrap()
            .with_watchdog(Some(Duration::from_millis(200)));
        assert!(matches!(s.next(), Next::Frame(_)));
        std::fs::remove_file(&a).unwrap();
        let start = Instant::now();
        while s.state() == SourceState::Running {
            assert!(matches!(s.next(), Next::Skipped(_)));
            assert!(start.elapsed() < Duration::from_secs(5), "never stalled");
        }
        assert!(start.elapsed() >= Duration::from_millis(150));
        let SourceState::Stalled(why) = s.state() else {
            panic!("{:?}", s.state());
        };
        assert!(
            why.contains("watchdog_ms") && why.contains("a.png"),
            "{why}"
        );
        // The reason stays as it was while the files keep failing.
        s.next();
        assert_eq!(s.state(), SourceState::Stalled(why));
        write_png(dir.path(), "a.png", 1);
        assert!(matches!(s.next(), Next::Frame(_)));
        assert_eq!(s.state(), SourceState::Running);
    }

    #[test]
    fn a_slow_replay_is_not_stalled_between_its_frames() {
        let dir = tempfile::tempdir().unwrap();
        let a = write_png(dir.path(), "a.png", 1);
        let s = ReplaySource::from_files(vec![a], 0.25, false, ImageLimits::default())
            .unwrap()
            .with_watchdog(Some(Duration::from_millis(1000)));
        // Four seconds between frames: the watchdog is two of them.
        assert_eq!(s.watchdog, Some(Duration::from_secs(8)));
    }

    #[test]
    fn an_empty_directory_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let e = ReplaySource::from_dir(dir.path(), 9.0, false, ImageLimits::default())
            .err()
            .unwrap();
        assert!(e.to_string().contains("no image files"), "{e}");
    }
}
