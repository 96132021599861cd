//! Frame sources: where images come from. They know nothing of the analysis.
//!
//! A [`FrameSource`] is polled by the acquisition thread (see `pipeline`);
//! every call returns within a bounded time, so the thread can publish the
//! source's [`SourceState`] and notice a shutdown request even while a camera
//! is away.

use std::time::SystemTime;

#[cfg(feature = "gige")]
pub mod gige;
pub mod gige_config;

use image::GrayImage;
use serde::Serialize;

/// One image from a source.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Sequence number, counting from 0 for the first frame the source
    /// delivered; gaps mean frames were lost before they reached us.
    pub seq: u64,
    /// When the frame was captured (for a camera, when its buffer completed).
    pub captured: SystemTime,
    /// The pixels, 8-bit grey.
    pub image: GrayImage,
}

/// What the source is doing, for `status`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(tag = "state", content = "message", rename_all = "snake_case")]
pub enum SourceState {
    /// Opening the device or the files.
    Starting,
    /// Delivering frames.
    Running,
    /// Lost the camera; retrying.
    Reconnecting(String),
    /// Open, but no good frame for the source's watchdog (e.g. every replay
    /// file deleted or unreadable): an error state, results are not fresh.
    /// The message says why; a good frame makes the source `Running` again.
    Stalled(String),
    /// Finished (a replay that ran once) or shut down.
    Stopped,
    /// Cannot go on (until reconfigured); the message says why.
    Error(String),
}

/// The outcome of one poll of a source.
#[derive(Debug)]
pub enum Next {
    /// A new frame.
    Frame(Frame),
    /// Nothing yet (no frame within the poll interval, or reconnecting).
    Waiting,
    /// A frame was lost or unusable (unreadable file, wrong size, damaged
    /// buffer): counted, and the source goes on with the next one.
    Skipped(SourceError),
    /// The source has no more frames and never will.
    Finished,
}

/// Why a frame could not be delivered.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SourceError {
    /// An image file that cannot be read or decoded.
    #[error("{path}: {reason}")]
    File {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// A frame whose size or pixel format is not what was configured.
    #[error("bad frame: {0}")]
    BadFrame(String),
    /// The device failed.
    #[error("camera: {0}")]
    Camera(String),
}

/// A camera, real or not. Owned and polled by one acquisition thread.
pub trait FrameSource: Send {
    /// A short human description (`"replay of 12 files at 9 fps"`).
    fn describe(&self) -> String;
    /// Blocks for at most about a second, then reports what happened.
    fn next(&mut self) -> Next;
    /// The current state, for `status`.
    fn state(&self) -> SourceState;
    /// Source-specific counters for `status` (e.g. the camera's stream statistics).
    fn stats(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}

mod pace;
pub mod replay;
pub mod sim;
pub mod watchdog;

pub use pace::{check_fps, FPS};
