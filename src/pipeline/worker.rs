//! The analysis worker: takes the newest frame, analyses it, calibrates the
//! result, and publishes it. A panic on one frame is caught, logged with the
//! frame's number, counted, and the worker goes on with the next.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use crossbeam_channel::{Receiver, RecvTimeoutError};

use image::GrayImage;

use super::stage::ResultStage;
use crate::analysis::foreground::Foreground;
use crate::analysis::params::AnalysisParams;
use crate::calibration::Calibration;
use crate::contract::AnalysisResult;
use crate::hub::{unix_ms, FrameInfo, Hub, Published};
use crate::source::Frame;

/// The analysis the worker runs on each frame: an [`crate::analysis::Analyzer`]'s
/// (with the foreground its result does not list), or a stand-in (without).
pub(super) type Analysis =
    Box<dyn Fn(&GrayImage, &AnalysisParams) -> (AnalysisResult, Option<Foreground>) + Send>;

/// How often an idle worker shows life (for the watchdog) and checks for a stop.
const IDLE_TICK: Duration = Duration::from_millis(200);

pub(crate) fn run(
    rx: Receiver<Frame>,
    hub: Arc<Hub>,
    analyze: Analysis,
    calibration: Calibration,
    mut stages: Vec<Box<dyn ResultStage>>,
    stop: Arc<AtomicBool>,
) {
    tracing::info!("analysis worker started");
    loop {
        hub.worker_alive();
        if stop.load(Ordering::Acquire) {
            break;
        }
        let frame = match rx.recv_timeout(IDLE_TICK) {
            Ok(f) => f,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        let params = hub.params();
        let started = Instant::now();
        let seq = frame.seq;
        let outcome = catch_unwind(AssertUnwindSafe(|| analyze(&frame.image, &params)));
        let analysis_ms = started.elapsed().as_secs_f64() * 1e3;
        match outcome {
            Ok((mut result, foreground)) => {
                calibration.apply(&mut result);
                for stage in stages.iter_mut() {
                    stage.apply(seq, &mut result);
                }
                let now = SystemTime::now();
                let info = FrameInfo {
                    seq,
                    captured_unix_ms: unix_ms(frame.captured),
                    published_unix_ms: unix_ms(now),
                    analysis_ms,
                    latency_ms: now
                        .duration_since(frame.captured)
                        .map(|d| d.as_secs_f64() * 1e3)
                        .unwrap_or(0.0),
                };
                let mut published = Published::new(result, info);
                published.foreground = foreground.map(Arc::new);
                if let Some(t) = hub.tracking() {
                    published.attempt_targets = t.attempt_targets();
                }
                hub.publish(published, Some(Arc::new(frame.image)));
                hub.count(|c| {
                    c.in_flight -= 1;
                    c.analysed += 1;
                });
                tracing::debug!(seq, analysis_ms, "frame analysed");
            }
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                tracing::error!(seq, panic = %what, "analysis failed on this frame; going on");
                hub.count(|c| {
                    c.in_flight -= 1;
                    c.failed += 1;
                });
            }
        }
    }
    // Stopping: frames still queued are dropped, not analysed.
    while let Ok(f) = rx.try_recv() {
        tracing::debug!(seq = f.seq, "dropped at shutdown");
        hub.count(|c| {
            c.in_flight -= 1;
            c.dropped += 1;
        });
    }
    hub.thread_done(true);
    tracing::info!("analysis worker stopped");
}
