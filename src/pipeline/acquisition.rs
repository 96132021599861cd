//! The acquisition thread: polls the frame source and feeds the bounded
//! channel, dropping the oldest frame when the analysis is behind. Skipped
//! frames are logged with their error, the same error at most once per
//! [`REPEAT_WINDOW`] (then one line with how many more there were), so a
//! replay whose files are all gone does not log a line per frame for ever.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TrySendError};

use crate::hub::Hub;
use crate::source::{Frame, FrameSource, Next, SourceError, SourceState};

/// How long the same skip error is counted rather than logged again.
pub(crate) const REPEAT_WINDOW: Duration = Duration::from_secs(10);

/// Kinds of errors remembered at once; beyond it, those quiet for a whole
/// window are forgotten.
const REPEAT_KINDS: usize = 64;

/// The skip errors logged lately, by kind: the first is logged, the
/// repeats within [`REPEAT_WINDOW`] only counted, then summed up in one line.
#[derive(Debug, Default)]
pub(crate) struct Repeats {
    /// Per kind: when its window began, and the repeats since.
    seen: HashMap<String, (Instant, u64)>,
}

/// What to log for one skip error.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Report {
    /// Log it: the first of its kind in a window.
    First,
    /// Log it with this count: the repeats of the window just ended (this one included).
    Repeated(u64),
    /// Only count it.
    Quiet,
}

impl Repeats {
    /// The kind of a skip error: its reason without the file's name, so
    /// that every deleted file is one kind.
    fn kind(e: &SourceError) -> String {
        match e {
            SourceError::File { reason, .. } => reason.clone(),
            other => other.to_string(),
        }
    }

    /// Notes `e` at `now` and says what to log.
    pub(crate) fn note(&mut self, e: &SourceError, now: Instant) -> Report {
        let kind = Self::kind(e);
        if self.seen.len() >= REPEAT_KINDS && !self.seen.contains_key(&kind) {
            self.seen
                .retain(|_, (since, _)| now.duration_since(*since) < REPEAT_WINDOW);
        }
        match self.seen.get_mut(&kind) {
            None => {
                // Too many kinds at once: logged, not remembered.
                if self.seen.len() < REPEAT_KINDS {
                    self.seen.insert(kind, (now, 0));
                }
                Report::First
            }
            Some((since, repeats)) if now.duration_since(*since) < REPEAT_WINDOW => {
                *repeats += 1;
                Report::Quiet
            }
            Some((since, repeats)) => {
                let n = *repeats;
                *since = now;
                *repeats = 0;
                if n == 0 {
                    Report::First
                } else {
                    Report::Repeated(n + 1)
                }
            }
        }
    }
}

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
    let mut repeats = Repeats::default();
    while !stop.load(Ordering::Acquire) {
        hub.acquisition_alive();
        let next = source.next();
        let state = source.state();
        if state != last_state {
            match &state {
                SourceState::Stalled(why) | SourceState::Error(why) => {
                    tracing::warn!(state = ?state, "source state: {why}")
                }
                _ => tracing::info!(state = ?state, "source state"),
            }
            last_state = state.clone();
        }
        hub.set_source_state(state, source.stats());
        match next {
            Next::Frame(frame) => push_dropping_oldest(frame, &tx, &oldest, &hub),
            Next::Skipped(e) => {
                match repeats.note(&e, Instant::now()) {
                    Report::First => tracing::warn!(error = %e, "frame skipped"),
                    Report::Repeated(n) => tracing::warn!(
                        error = %e,
                        repeated = n,
                        "frame skipped: {n} like this in the last {} s",
                        REPEAT_WINDOW.as_secs()
                    ),
                    Report::Quiet => {}
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn gone(name: &str) -> SourceError {
        SourceError::File {
            path: name.into(),
            reason: "No such file or directory (os error 2)".into(),
        }
    }

    #[test]
    fn the_same_error_is_logged_once_per_window_then_summed_up() {
        let mut r = Repeats::default();
        let t0 = Instant::now();
        // Three deleted files, played round and round: one kind.
        assert_eq!(r.note(&gone("a.png"), t0), Report::First);
        for i in 1..30u64 {
            let name = ["a.png", "b.png", "c.png"][i as usize % 3];
            let at = t0 + Duration::from_millis(100 * i);
            assert_eq!(r.note(&gone(name), at), Report::Quiet);
        }
        // Another kind is logged at once.
        let fifo = SourceError::File {
            path: "d.png".into(),
            reason: "not a regular file (a FIFO): skipped".into(),
        };
        assert_eq!(r.note(&fifo, t0 + Duration::from_secs(1)), Report::First);
        let later = t0 + REPEAT_WINDOW + Duration::from_millis(1);
        assert_eq!(r.note(&gone("a.png"), later), Report::Repeated(30));
        assert_eq!(r.note(&gone("b.png"), later), Report::Quiet);
        // Back after a quiet window: logged as a first again.
        let much_later = later + REPEAT_WINDOW * 3;
        assert_eq!(r.note(&fifo, much_later), Report::First);
    }

    #[test]
    fn the_kinds_remembered_are_bounded() {
        let mut r = Repeats::default();
        let t0 = Instant::now();
        for i in 0..1000 {
            let e = SourceError::BadFrame(format!("frame of {i} pixels"));
            r.note(&e, t0 + REPEAT_WINDOW * 2 * i);
        }
        assert!(r.seen.len() <= REPEAT_KINDS, "{}", r.seen.len());
        // All at once, too.
        for i in 0..1000 {
            let e = SourceError::Camera(format!("error {i}"));
            assert_eq!(r.note(&e, t0), Report::First);
        }
        assert!(r.seen.len() <= REPEAT_KINDS, "{}", r.seen.len());
    }
}
