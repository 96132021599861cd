//! A GigE Vision camera through Aravis (the bench's AVT Manta G-504B).
//!
//! [`GigeSource`] opens the camera by IP address (unicast only, no discovery)
//! or by id, sets the features of `[source.gige]`, and streams into a fixed
//! pool of preallocated buffers. Each [`FrameSource::next`] pops one buffer
//! with a timeout: only a `Success` buffer becomes a [`Frame`]; the others
//! are counted by status and skipped; every buffer goes back to the pool.
//!
//! The camera is owned by whichever thread polls the source (the acquisition
//! thread). Opening happens on a short-lived helper thread so that `next`
//! stays bounded while a camera does not answer (GVCP retries take seconds);
//! the opened camera is handed over whole, and from then on only the polling
//! thread touches it.
//!
//! Losing the camera (no frame for `watchdog_ms`, or the heartbeat reports
//! lost control) turns the state to `Reconnecting`; the old camera is dropped
//! on a helper thread (its teardown blocks while the peer is gone), and the
//! source retries with a doubling backoff until the camera answers again.
//! Every connection first stops acquisition, so a camera left streaming by a
//! killed client is reset.
//!
//! Beside this file: `link` (one open camera, its identity and its stream's
//! counters), `open` (opening and configuring the camera, and what its
//! errors mean), `unpack` (camera pixels to 8-bit grey), `discover` (the
//! broadcast of `fibregrasp cameras`) and [`loopback`] (a GigE Vision
//! camera in this process, for the tests).

use std::collections::BTreeMap;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::{Duration, Instant, SystemTime};

use aravis::prelude::*;
use aravis::BufferStatus;
use glib::translate::ToGlibPtr;
use serde::Serialize;

use super::gige_config::{GigeConfig, PixelFormatName, ToEightBits};
use super::{Frame, FrameSource, Next, SourceError, SourceState};

mod discover;
mod link;
pub mod loopback;
mod open;
mod unpack;

pub use discover::{list_cameras, CameraInfo};
use link::Link;
pub use link::{CameraIdentity, StreamStats};
use open::{open, OpenError};
pub use unpack::{image_bytes, reduce, to_gray};

/// How long one `next` waits for a buffer (and for an opening attempt).
const POLL: Duration = Duration::from_millis(200);
/// The first wait between reconnection attempts; it doubles up to
/// `reconnect_max_ms`.
const BACKOFF_MIN: Duration = Duration::from_millis(100);
/// Counters for `status`.
#[derive(Debug, Clone, Default, Serialize)]
struct Counters {
    /// Frames delivered.
    frames: u64,
    /// Buffers that were not `Success`, by status.
    failed: BTreeMap<String, u64>,
    /// Successful buffers that could not be converted (wrong size/format).
    bad_frames: u64,
    /// Connections made.
    connects: u64,
    /// Times the camera was lost.
    losses: u64,
    /// The last reason for a loss or a failed attempt.
    last_error: Option<String>,
    /// Stream statistics of connections already closed.
    closed_streams: StreamStats,
}

/// A GigE Vision camera as a [`FrameSource`].
pub struct GigeSource {
    cfg: GigeConfig,
    how: Option<ToEightBits>,
    link: Option<Link>,
    /// An opening attempt in progress on a helper thread.
    opening: Option<mpsc::Receiver<Result<Link, OpenError>>>,
    next_attempt: Instant,
    backoff: Duration,
    state: SourceState,
    seq: u64,
    counters: Counters,
    last_identity: Option<CameraIdentity>,
}

impl GigeSource {
    /// A source for the camera `cfg` describes. Nothing is opened until the
    /// first [`FrameSource::next`], on the thread that polls.
    pub fn new(cfg: GigeConfig) -> Result<Self, crate::validate::ParamError> {
        cfg.validate()?;
        Ok(GigeSource {
            how: cfg.to_eight_bits(),
            cfg,
            link: None,
            opening: None,
            next_attempt: Instant::now(),
            backoff: BACKOFF_MIN,
            state: SourceState::Starting,
            seq: 0,
            counters: Counters::default(),
            last_identity: None,
        })
    }

    /// The camera as it described itself when last opened.
    pub fn identity(&self) -> Option<&CameraIdentity> {
        self.last_identity.as_ref()
    }

    /// Stream statistics summed over every connection so far.
    pub fn stream_stats(&self) -> StreamStats {
        let current = self
            .link
            .as_ref()
            .map(Link::stream_stats)
            .unwrap_or_default();
        self.counters.closed_streams + current
    }

    /// Drops the link on a helper thread and starts reconnecting.
    fn lose(&mut self, why: String) {
        tracing::warn!(camera = %self.target(), "camera lost: {why}");
        if let Some(link) = self.link.take() {
            self.counters.closed_streams = self.counters.closed_streams + link.stream_stats();
            teardown(link, false);
        }
        self.counters.losses += 1;
        self.counters.last_error = Some(why.clone());
        self.state = SourceState::Reconnecting(why);
        self.backoff = BACKOFF_MIN;
        self.next_attempt = Instant::now();
    }

    fn target(&self) -> String {
        self.cfg
            .address
            .clone()
            .or_else(|| self.cfg.id.clone())
            .unwrap_or_default()
    }

    /// Starts or polls an opening attempt.
    fn connect(&mut self) -> Next {
        let Some(rx) = &self.opening else {
            let now = Instant::now();
            if now < self.next_attempt {
                std::thread::sleep((self.next_attempt - now).min(POLL));
                return Next::Waiting;
            }
            let (tx, rx) = mpsc::channel();
            let cfg = self.cfg.clone();
            let spawned = std::thread::Builder::new()
                .name("gige-open".into())
                .spawn(move || {
                    let result = open(&cfg);
                    if let Err(mpsc::SendError(Ok(link))) = tx.send(result) {
                        teardown(link, true);
                    }
                });
            if let Err(e) = spawned {
                self.state = SourceState::Error(format!("cannot start a thread: {e}"));
                return Next::Waiting;
            }
            self.opening = Some(rx);
            return Next::Waiting;
        };
        match rx.recv_timeout(POLL) {
            Err(mpsc::RecvTimeoutError::Timeout) => Next::Waiting,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                self.opening = None;
                self.failed_attempt(OpenError::Unreachable("the opening thread died".into()));
                Next::Waiting
            }
            Ok(result) => {
                self.opening = None;
                match result {
                    Ok(link) => {
                        tracing::info!(
                            camera = %link.identity.address,
                            serial = %link.identity.serial,
                            "camera streaming {}×{} {}",
                            link.identity.width,
                            link.identity.height,
                            link.identity.pixel_format
                        );
                        self.counters.connects += 1;
                        self.last_identity = Some(link.identity.clone());
                        self.link = Some(link);
                        self.backoff = BACKOFF_MIN;
                    }
                    Err(e) => self.failed_attempt(e),
                }
                Next::Waiting
            }
        }
    }

    fn failed_attempt(&mut self, e: OpenError) {
        match e {
            OpenError::Rejected(msg) => {
                tracing::error!(camera = %self.target(), "{msg}");
                self.counters.last_error = Some(msg.clone());
                self.state = SourceState::Error(msg);
            }
            OpenError::Unreachable(msg) => {
                let msg = format!("camera {} not answering: {msg}", self.target());
                tracing::debug!("{msg}");
                self.counters.last_error = Some(msg.clone());
                self.state = SourceState::Reconnecting(msg);
                self.next_attempt = Instant::now() + self.backoff;
                let max = Duration::from_millis(u64::from(self.cfg.reconnect_max_ms));
                self.backoff = (self.backoff * 2).min(max);
            }
        }
    }

    fn watchdog(&self) -> Option<Duration> {
        super::watchdog::watchdog(self.cfg.watchdog_ms)
    }
}

impl FrameSource for GigeSource {
    fn describe(&self) -> String {
        let how = if self.cfg.address.is_some() {
            "at"
        } else {
            "id"
        };
        format!(
            "GigE Vision camera {how} {} ({})",
            self.target(),
            self.cfg.pixel_format.genicam()
        )
    }

    fn next(&mut self) -> Next {
        if matches!(self.state, SourceState::Error(_)) {
            // Refused configuration: nothing to do until reconfigured.
            std::thread::sleep(POLL);
            return Next::Waiting;
        }
        if self.link.is_none() {
            return self.connect();
        }
        let watchdog = self.watchdog();
        let link = self.link.as_mut().expect("checked above");
        if link.control_lost.load(Ordering::Acquire) {
            self.lose("control of the camera lost (no heartbeat reply)".into());
            return Next::Waiting;
        }
        let Some(buffer) = link.stream.timeout_pop_buffer(POLL.as_micros() as u64) else {
            if let Some(limit) = watchdog {
                let silent = link.last_buffer.elapsed();
                if silent > limit {
                    self.lose(format!("no frame for {} ms", silent.as_millis()));
                }
            }
            return Next::Waiting;
        };
        link.last_buffer = Instant::now();
        let frame_id = buffer.frame_id();
        if let Some(last) = link.last_frame_id {
            self.seq += frames_between(last, frame_id);
        }
        link.last_frame_id = Some(frame_id);
        let status = buffer.status();
        let out = if status == BufferStatus::Success {
            let size = (link.identity.width, link.identity.height);
            match buffer_to_gray(&buffer, size, link.format, self.how) {
                Ok(image) => {
                    let ns = buffer.system_timestamp();
                    let captured = if ns > 0 {
                        SystemTime::UNIX_EPOCH + Duration::from_nanos(ns)
                    } else {
                        SystemTime::now()
                    };
                    let frame = Frame {
                        seq: self.seq,
                        captured,
                        image,
                    };
                    self.seq += 1;
                    self.counters.frames += 1;
                    link.delivered = true;
                    Next::Frame(frame)
                }
                Err(msg) => {
                    tracing::warn!(camera = %link.identity.address, seq = self.seq, "bad frame: {msg}");
                    self.counters.bad_frames += 1;
                    self.seq += 1;
                    Next::Skipped(SourceError::BadFrame(msg))
                }
            }
        } else {
            let name = status_name(status);
            *self.counters.failed.entry(name.clone()).or_insert(0) += 1;
            self.seq += 1;
            Next::Skipped(SourceError::Camera(format!("damaged frame: {name}")))
        };
        link.stream.push_buffer(buffer);
        if link.delivered && !matches!(self.state, SourceState::Running) {
            self.state = SourceState::Running;
        }
        out
    }

    fn state(&self) -> SourceState {
        self.state.clone()
    }

    /// The configured rate (`fps`, `[source.gige] frame_rate_hz`; `null`
    /// when the camera keeps its own, the rate achieved being the hub's
    /// `frames.fps_measured`), the camera and the stream's counters.
    fn stats(&self) -> serde_json::Value {
        let c = &self.counters;
        serde_json::json!({
            "fps": self.cfg.frame_rate_hz,
            "camera": self.last_identity,
            "connected": self.link.is_some(),
            "frames": c.frames,
            "failed": c.failed,
            "failed_total": c.failed.values().sum::<u64>(),
            "bad_frames": c.bad_frames,
            "connects": c.connects,
            "losses": c.losses,
            "last_error": c.last_error,
            "stream": self.stream_stats(),
        })
    }
}

impl Drop for GigeSource {
    fn drop(&mut self) {
        if let Some(link) = self.link.take() {
            // Shutting down: leave the camera idle, synchronously.
            let _ = link.camera.stop_acquisition();
            drop(link);
        }
    }
}

/// Drops a link on a helper thread: with the peer gone, stopping the stream
/// thread and leaving control block for seconds.
fn teardown(link: Link, stop: bool) {
    let job = move || {
        if stop {
            let _ = link.camera.stop_acquisition();
        }
        drop(link);
    };
    if let Err(e) = std::thread::Builder::new()
        .name("gige-teardown".into())
        .spawn(job)
    {
        tracing::warn!("cannot start a teardown thread ({e}); the old camera is leaked");
    }
}

/// How many frame ids lie strictly between two consecutive buffers' ids:
/// GigE Vision 1.x block ids count 1..=65535 and wrap, skipping 0. An
/// implausible jump (a camera restarted its count) counts as none.
fn frames_between(last: u64, id: u64) -> u64 {
    let d = if id > last {
        id - last
    } else if last > 60_000 && id < 5_000 {
        id + 65_535 - last
    } else {
        return 0;
    };
    if d > 1_000 {
        0
    } else {
        d - 1
    }
}

/// A readable name of a buffer status, for the counters.
fn status_name(s: BufferStatus) -> String {
    match s {
        BufferStatus::Success => "success".into(),
        BufferStatus::Timeout => "timeout".into(),
        BufferStatus::MissingPackets => "missing_packets".into(),
        BufferStatus::WrongPacketId => "wrong_packet_id".into(),
        BufferStatus::SizeMismatch => "size_mismatch".into(),
        BufferStatus::Filling => "filling".into(),
        BufferStatus::Aborted => "aborted".into(),
        BufferStatus::Cleared => "cleared".into(),
        BufferStatus::PayloadNotSupported => "payload_not_supported".into(),
        other => format!("{other:?}").to_lowercase(),
    }
}

/// The image of a successful buffer as 8-bit grey, if it is of the `size`
/// and `format` the camera was configured for. A camera that changes either
/// mid-stream (a misbehaving one, or another client reconfiguring it) sends
/// frames the analysis must not take for the scene: they are bad frames.
fn buffer_to_gray(
    buffer: &aravis::Buffer,
    size: (u32, u32),
    format: PixelFormatName,
    how: Option<ToEightBits>,
) -> Result<image::GrayImage, String> {
    let (w, h) = (buffer.image_width(), buffer.image_height());
    if w <= 0 || h <= 0 {
        return Err(format!("buffer without an image ({w}×{h})"));
    }
    let got = buffer.image_pixel_format().raw();
    let want = pixel_format_code(format);
    if got != want {
        let name = [
            PixelFormatName::Mono8,
            PixelFormatName::Mono12,
            PixelFormatName::Mono12Packed,
            PixelFormatName::Mono16,
        ]
        .into_iter()
        .find(|f| pixel_format_code(*f) == got)
        .map_or("unknown", |f| f.genicam());
        return Err(format!(
            "frame in pixel format {name} (0x{got:08x}), the camera was configured for {} (0x{want:08x})",
            format.genicam()
        ));
    }
    if (w as u32, h as u32) != size {
        return Err(format!(
            "frame of {w}×{h} pixels, the camera was configured for {}×{}",
            size.0, size.1
        ));
    }
    let data = unsafe {
        let mut size = 0usize;
        let ptr = aravis_sys::arv_buffer_get_image_data(buffer.to_glib_none().0, &mut size);
        if ptr.is_null() {
            return Err("buffer without image data".into());
        }
        // SAFETY: Aravis owns `size` bytes at `ptr` for as long as the buffer
        // is held; it is pushed back to the stream only after this copy.
        std::slice::from_raw_parts(ptr as *const u8, size)
    };
    to_gray(data, w as u32, h as u32, format, how)
}

/// The PFNC code of a pixel format.
fn pixel_format_code(format: PixelFormatName) -> u32 {
    match format {
        PixelFormatName::Mono8 => 0x0108_0001,
        PixelFormatName::Mono12 => 0x0110_0005,
        PixelFormatName::Mono12Packed => 0x010c_0006,
        PixelFormatName::Mono16 => 0x0110_0007,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_shows_the_configured_rate_before_anything_is_opened() {
        let cfg = GigeConfig {
            frame_rate_hz: Some(7.5),
            ..GigeConfig::at_address("127.0.0.1")
        };
        assert_eq!(GigeSource::new(cfg).unwrap().stats()["fps"], 7.5);
        let own = GigeSource::new(GigeConfig::at_address("127.0.0.1")).unwrap();
        assert!(own.stats()["fps"].is_null(), "{}", own.stats());
    }
}
