//! The acquisition thread: polls the frame source and feeds the bounded
//! channel, dropping the oldest frame when the analysis is behind.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crossbeam_channel::{Receiver, Sender, TrySendError};

use crate::hub::Hub;
use crate::source::{Frame, FrameSource, Next, SourceState};

/// Runs until `stop` is set or the source finishes; then the channel's sending
/// side closes, which tells the worker no more frames will come.
pub(crate) fn run(
    mut source: Box<dyn FrameSource>,
    tx: Sender<Frame>,
    // A receiver of our own, to take the oldest frame out of a full channel.
    oldest: Receiver<Frame>,
    hub: Arc<Hub>,
    stop: Arc<AtomicBool>,
) {
    tracing::info!(source = %source.describe(), "acquisition started");
    let mut last_state = SourceState::Starting;
    while !stop.load(Ordering::Acquire) {
        hub.acquisition_alive();
        let next = source.next();
        let state = source.state();
        if state != last_state {
            tracing::info!(state = ?state, "source state");
            last_state = state.clone();
        }
        hub.set_source_state(state, source.stats());
        match next {
            Next::Frame(frame) => push_dropping_oldest(frame, &tx, &oldest, &hub),
            Next::Skipped(e) => {
                tracing::warn!(error = %e, "frame skipped");
                hub.count(|c| {
                    c.received += 1;
                    c.skipped += 1;
                });
            }
            Next::Waiting => {}
            Next::Finished => {
                tracing::info!("source finished");
                hub.set_source_state(SourceState::Stopped, source.stats());
                hub.thread_done(false);
                return;
            }
        }
    }
    hub.set_source_state(SourceState::Stopped, source.stats());
    hub.thread_done(false);
    tracing::info!("acquisition stopped");
}

/// Puts a frame into the channel; when it is full, takes out and drops the
/// oldest frame first. The counters change under the hub's lock in the same
/// step as the channel, so `status` always adds up.
fn push_dropping_oldest(frame: Frame, tx: &Sender<Frame>, oldest: &Receiver<Frame>, hub: &Hub) {
    let mut pending = Some(frame);
    while let Some(frame) = pending.take() {
        hub.count(|c| match tx.try_send(frame) {
            Ok(()) => {
                c.received += 1;
                c.in_flight += 1;
            }
            Err(TrySendError::Full(frame)) => {
                pending = Some(frame);
                // The worker may have taken it meanwhile: then just retry.
                if let Ok(old) = oldest.try_recv() {
                    tracing::debug!(seq = old.seq, "channel full: dropped the oldest frame");
                    c.dropped += 1;
                    c.in_flight -= 1;
                }
            }
            Err(TrySendError::Disconnected(_)) => {
                c.received += 1;
                c.dropped += 1;
            }
        });
    }
}
