//! The tracker in the service: run by the analysis worker on every result
//! right after the analysis (so every object served carries its
//! `track_id`; the worker's step is `pipeline::tracking`), and reached by
//! the server to announce stage moves and to ask where a fibre is now.
//!
//! The [`Tracker`] itself is a pure library; this is the lock around it,
//! shared with the grasp attempts (the [`AttemptBook`]), which the
//! tracker's view of each frame decides.
//! Tracking a frame takes well under a millisecond, so the server's short
//! waits for the lock never matter.

use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

use tokio::sync::oneshot;

use super::published::unix_ms;
use crate::attempt::{AttemptLog, AttemptParams};
use crate::attempt_book::{
    AttemptBook, AttemptError, AttemptsList, Begun, Ended, LastFrame, Which,
};
// Also named by the hub's part of `status`.
use crate::attempt_book::AttemptCounts;
use crate::contract::AnalysisResult;
use crate::track::{StageMove, TrackState, Tracker, TrackingParams};
use crate::validate::ParamError;

use crate::calibration::Calibration;

/// Stage moves announced and not yet applied, at most: a bench that keeps
/// announcing while no frame arrives is told so rather than growing a queue.
pub const MAX_PENDING_MOVES: usize = 64;

/// The tracker shared by the analysis worker and the server.
pub struct Tracking {
    state: Mutex<State>,
    /// The service's pixel → stage calibration, so that the bench may
    /// announce stage moves in its own units.
    calibration: Calibration,
}

struct State {
    /// The tracker.
    tracker: Tracker,
    /// Moves announced since the last frame tracked, in order; they apply to
    /// the next frame.
    pending: Vec<StageMove>,
    /// The source's number of the last frame tracked.
    last_seq: Option<u64>,
    /// The last frame's calibration (µm per px), for the attempts' distances.
    um_per_px: Option<f64>,
    /// The grasp attempts, decided on the tracker's view of each frame.
    attempts: AttemptBook,
}

/// A stage move taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Announced {
    /// Moves now waiting for the next frame, this one included.
    pub pending: usize,
    /// The last frame tracked before the move: it applies to the first frame
    /// tracked after this one (`None`: to the first frame).
    pub after_seq: Option<u64>,
}

/// Why a stage move was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnnounceError {
    /// A value is out of range.
    #[error("{0}")]
    Invalid(ParamError),
    /// Too many moves announced before a frame arrived.
    #[error("{MAX_PENDING_MOVES} stage moves are already waiting for the next frame")]
    TooMany,
}

impl Tracking {
    /// A tracker with the given (validated) parameters, without a calibration.
    pub fn new(params: TrackingParams) -> Result<Arc<Tracking>, ParamError> {
        Self::with_calibration(params, Calibration::default())
    }

    /// A tracker that also takes stage moves in stage units through `calibration`.
    pub fn with_calibration(
        params: TrackingParams,
        calibration: Calibration,
    ) -> Result<Arc<Tracking>, ParamError> {
        Self::with_attempts(params, calibration, AttemptParams::default(), None)
    }

    /// The same, judging grasp attempts with `attempts` (validated) and
    /// logging them to `log`: attempt ids continue from the log's, and the
    /// attempts it has open are ended as `interrupted` now.
    pub fn with_attempts(
        params: TrackingParams,
        calibration: Calibration,
        attempts: AttemptParams,
        log: Option<AttemptLog>,
    ) -> Result<Arc<Tracking>, ParamError> {
        Ok(Arc::new(Tracking {
            state: Mutex::new(State {
                tracker: Tracker::new(params)?,
                pending: Vec::new(),
                last_seq: None,
                um_per_px: None,
                attempts: AttemptBook::new(attempts, log, unix_ms(SystemTime::now())),
            }),
            calibration,
        }))
    }

    /// The calibration stage moves in stage units go through.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Announces a stage move made since the last frame; it applies to the
    /// next frame tracked. Says how many moves are now waiting, and after
    /// which frame they apply.
    pub fn announce(&self, m: StageMove) -> Result<Announced, AnnounceError> {
        m.validate().map_err(AnnounceError::Invalid)?;
        let mut s = self.lock();
        if s.pending.len() >= MAX_PENDING_MOVES {
            return Err(AnnounceError::TooMany);
        }
        s.pending.push(m);
        Ok(Announced {
            pending: s.pending.len(),
            after_seq: s.last_seq,
        })
    }

    /// Where track `id` is as of the last frame tracked, and that frame's number.
    pub fn track(&self, id: u64) -> (TrackState, Option<u64>) {
        let s = self.lock();
        (s.tracker.track(id), s.last_seq)
    }

    /// Tracks one result (what the worker's stage does).
    pub fn apply(&self, seq: u64, result: &mut AnalysisResult) {
        let mut s = self.lock();
        let moves = std::mem::take(&mut s.pending);
        match s.tracker.update_after(result, &moves) {
            Ok(t) => {
                tracing::debug!(
                    seq,
                    motion = ?t.motion.source,
                    turn_deg = t.motion.motion.angle_deg(),
                    matched = t.matched,
                    started = t.started,
                    lost = t.lost,
                    retired = t.retired,
                    "frame tracked"
                );
                s.last_seq = Some(seq);
                s.um_per_px = Some(result.um_per_px);
                let State {
                    tracker, attempts, ..
                } = &mut *s;
                attempts.on_frame(
                    seq,
                    result,
                    &t.motion.motion,
                    tracker,
                    unix_ms(SystemTime::now()),
                );
            }
            Err(e) => tracing::warn!(seq, error = %e, "frame not tracked"),
        }
    }

    /// Begins an attempt on `track_id`, seen in the last frame tracked.
    pub fn attempt_begin(&self, track_id: u64) -> Result<Begun, AttemptError> {
        let mut s = self.lock();
        let last = LastFrame {
            seq: s.last_seq,
            um_per_px: s.um_per_px,
        };
        let State {
            tracker, attempts, ..
        } = &mut *s;
        attempts.begin(track_id, tracker, last, unix_ms(SystemTime::now()))
    }

    /// Ends an attempt: its verdict comes on the channel once
    /// `settle_frames` frames after now were tracked.
    pub fn attempt_end(&self, which: Which) -> Result<oneshot::Receiver<Ended>, AttemptError> {
        let mut s = self.lock();
        let last = s.last_seq;
        s.attempts.end(which, last)
    }

    /// The open attempts (id, target, begin frame) and the `limit` most
    /// recent finished ones, newest first.
    pub fn attempts(&self, limit: usize) -> AttemptsList {
        self.lock().attempts.list(limit)
    }

    /// `status`'s `attempts`.
    pub fn attempts_status(&self) -> AttemptCounts {
        self.lock().attempts.status()
    }

    /// The targets of the open attempts.
    pub fn attempt_targets(&self) -> Vec<u64> {
        self.lock().attempts.targets()
    }

    /// How long `attempt_end` waits for its verdict.
    pub fn attempt_end_timeout(&self) -> Duration {
        self.lock().attempts.end_timeout()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        // A panic while tracking leaves a usable tracker (ids at worst restart
        // matching on the next frame), so a poisoned lock is taken over.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{FibreObject, Status};

    fn frame(dx: u32) -> AnalysisResult {
        let fibre = |y: u32, len: u32| {
            FibreObject::new(
                0,
                Status::Graspable,
                [1000 + dx, y, 1000 + dx + len - 1, y],
                3 * len,
                (0..len).map(|x| [1000 + dx + x, y]).collect(),
            )
        };
        crate::contract::bench_frame(vec![fibre(900, 150), fibre(1100, 220), fibre(1300, 100)])
    }

    #[test]
    fn the_worker_tracks_and_the_server_side_can_ask() {
        let t = Tracking::new(TrackingParams::default()).unwrap();
        let mut r = frame(0);
        t.apply(7, &mut r);
        let id = r.objects[1].track_id.unwrap();
        let mut r = frame(2);
        t.apply(8, &mut r);
        assert_eq!(r.objects[1].track_id, Some(id));
        match t.track(id) {
            (TrackState::Active(rep), Some(8)) => assert_eq!(rep.frames_seen, 2),
            other => panic!("{other:?}"),
        }
        assert_eq!(t.track(999).0, TrackState::Unknown);
    }

    #[test]
    fn announced_moves_apply_to_the_next_frame_only() {
        // Two fibres: too few to find the shift without being told.
        let two = |dx| {
            let mut r = frame(dx);
            r.objects.truncate(2);
            r
        };
        let t = Tracking::new(TrackingParams::default()).unwrap();
        let mut r = two(0);
        t.apply(1, &mut r);
        let ids: Vec<_> = r.objects.iter().map(|o| o.track_id).collect();
        // The stage shifts everything 300 px right, and says so.
        assert_eq!(
            t.announce(StageMove {
                rotation_deg: 0.0,
                center_px: None,
                translation_px: [300.0, 0.0],
            })
            .map(|a| (a.pending, a.after_seq)),
            Ok((1, Some(1)))
        );
        let mut r = two(300);
        t.apply(2, &mut r);
        assert_eq!(
            r.objects.iter().map(|o| o.track_id).collect::<Vec<_>>(),
            ids
        );
        assert!(t.lock().pending.is_empty());
        // Unannounced, the same shift back loses them: new ids.
        let mut r = two(0);
        t.apply(3, &mut r);
        assert!(r.objects.iter().all(|o| !ids.contains(&o.track_id)));
    }

    #[test]
    fn bad_or_too_many_moves_are_refused() {
        let t = Tracking::new(TrackingParams::default()).unwrap();
        let bad = StageMove {
            rotation_deg: f64::NAN,
            center_px: None,
            translation_px: [0.0, 0.0],
        };
        assert!(
            matches!(t.announce(bad), Err(AnnounceError::Invalid(e)) if e.key == "rotation_deg")
        );
        let ok = StageMove {
            rotation_deg: 1.0,
            ..bad
        };
        for _ in 0..MAX_PENDING_MOVES {
            t.announce(ok).unwrap();
        }
        assert_eq!(t.announce(ok), Err(AnnounceError::TooMany));
    }
}
