//! One open camera (its stream, its identity and its watchdog's clock) and
//! the counters Aravis keeps for its stream.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use aravis::prelude::*;
use aravis::{Camera, GvStream, Stream};
use glib::prelude::*;
use serde::Serialize;

use crate::source::gige_config::PixelFormatName;

/// Stream counters of Aravis, summed over connections.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct StreamStats {
    /// Frames the stream completed successfully.
    pub completed: u64,
    /// Frames the stream gave up on (missing packets, timeouts...).
    pub failures: u64,
    /// Frames lost because no buffer was free.
    pub underruns: u64,
    /// Packets the camera resent on request.
    pub resent_packets: u64,
    /// Packets never received.
    pub missing_packets: u64,
}

impl std::ops::Add for StreamStats {
    type Output = StreamStats;
    fn add(self, o: StreamStats) -> StreamStats {
        StreamStats {
            completed: self.completed + o.completed,
            failures: self.failures + o.failures,
            underruns: self.underruns + o.underruns,
            resent_packets: self.resent_packets + o.resent_packets,
            missing_packets: self.missing_packets + o.missing_packets,
        }
    }
}

/// What the camera said about itself when it was opened.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CameraIdentity {
    /// Vendor name.
    pub vendor: String,
    /// Model name.
    pub model: String,
    /// Serial number.
    pub serial: String,
    /// The address it was opened by (or its id).
    pub address: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// GenICam pixel format.
    pub pixel_format: String,
    /// GVSP packet size in use, bytes.
    pub packet_size: u32,
}

/// One open camera: stream first, so that it is dropped (its thread joined)
/// before the camera.
pub(super) struct Link {
    pub(super) stream: Stream,
    pub(super) camera: Camera,
    /// Set by the heartbeat thread when control of the camera is lost.
    pub(super) control_lost: Arc<AtomicBool>,
    pub(super) identity: CameraIdentity,
    pub(super) format: PixelFormatName,
    /// When the last buffer (of any status) arrived: the watchdog's clock.
    pub(super) last_buffer: Instant,
    /// Whether a frame has been delivered on this link yet.
    pub(super) delivered: bool,
    /// The GVSP block id of the last buffer, to count frames that never
    /// reached us (underruns, lost leaders) as gaps in `Frame::seq`.
    pub(super) last_frame_id: Option<u64>,
}

impl Link {
    pub(super) fn stream_stats(&self) -> StreamStats {
        let (completed, failures, underruns) = self.stream.statistics();
        let (resent_packets, missing_packets) = self
            .stream
            .downcast_ref::<GvStream>()
            .map(|g| g.statistics())
            .unwrap_or((0, 0));
        StreamStats {
            completed,
            failures,
            underruns,
            resent_packets,
            missing_packets,
        }
    }
}
