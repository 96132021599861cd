//! The attempt book: a service's grasp attempts, open and finished, their
//! tally and their log. The pure [`crate::attempt`] library says what an
//! attempt is and judges one; the book keeps a run's attempts and answers
//! `attempt_begin`, `attempt_end`, `attempts` and `status`'s `attempts`.
//!
//! The book lives under the tracker's lock (`hub::Tracking`), so that an
//! attempt begins on exactly the tracker's view of a frame, and the tracker
//! holds the target and its neighbours while the attempt is open: every
//! call that changes what is held takes the [`Tracker`].
//!
//! The worker's tracking step calls [`AttemptBook::on_frame`] after each
//! frame tracked: it carries the scene's motion since each begin, looks at
//! each settle frame of the attempts being ended and, once they are in,
//! judges them on all of them ([`classify`](mod@crate::attempt::classify));
//! `attempt_end` waits on a channel for that verdict. Wall times (ms since
//! the Unix epoch, for the record) come from the caller.
//!
//! With a log, every begin and every end is a line of it, on the disk
//! before the answer goes out ([`crate::attempt::log`]). The book opens on
//! what the log says: attempt ids continue from the highest one in it (so
//! an id names one attempt across restarts; why ids are not taken from the
//! clock: [`crate::attempt::line`]), and the attempts begun and never ended
//! — the service stopped while they were open — are ended as
//! `interrupted`, in the log and in `attempts`. A line the disk does not
//! take waits in memory and is tried again on every frame (at most once a
//! second) and before the next line; the answers say whether their line is
//! on the disk (`logged`), and `status` how many wait.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use tokio::sync::oneshot;

use crate::attempt::classify::{judge, sight, SettleView};
use crate::attempt::{
    Attempt, AttemptLog, AttemptParams, BeginLine, Finished, LogLine, MorphologyHistory, Outcome,
    Pose,
};
use crate::contract::AnalysisResult;
use crate::track::{Rigid, TrackState, Tracker};

/// Finished attempts kept for `attempts` (the log keeps them all).
pub const RECENT_KEPT: usize = 200;

/// The latest outcomes `status` names (the live page lists them).
pub const STATUS_RECENT: usize = 5;

/// Which open attempt `attempt_end` means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// The open attempt on this `track_id`.
    Track(u64),
    /// The attempt of this id.
    Attempt(u64),
}

/// Why an attempt could not be begun or ended.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AttemptError {
    /// A `track_id` the tracker never gave out.
    #[error("{0}")]
    UnknownTrack(String),
    /// The track is lost or retired: its fibre is not seen now.
    #[error("{0}")]
    TrackLost(String),
    /// The track is already under an open attempt.
    #[error("{0}")]
    AttemptOpen(String),
    /// No open attempt matches.
    #[error("{0}")]
    NoAttempt(String),
}

/// Whether an attempt's line is on the log's disk, as its answer says.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Logged {
    /// Whether the line is in the log, synced to the disk; left out when no
    /// log is configured. `false`: the disk did not take it (full, say); it
    /// waits in memory and is written when the disk takes lines again
    /// (`status`'s `attempts.log_waiting` counts the lines waiting).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub logged: Option<bool>,
    /// Why the line is not in the log, when it is not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_error: Option<String>,
}

impl Logged {
    /// What writing a line to `log` (if any) came to.
    fn of(log: Option<&mut AttemptLog>, line: &LogLine, now: Instant) -> Logged {
        match log.map(|l| l.write(line, now)) {
            None => Logged::default(),
            Some(Ok(())) => Logged {
                logged: Some(true),
                log_error: None,
            },
            Some(Err(e)) => Logged {
                logged: Some(false),
                log_error: Some(e.to_string()),
            },
        }
    }
}

/// A finished attempt as `attempt_end` is told of it: the attempt, and
/// whether its line is in the log.
#[derive(Debug, Clone, PartialEq)]
pub struct Ended {
    /// The finished attempt.
    pub finished: Finished,
    /// Whether its `end` line is on the disk.
    pub logged: Logged,
}

/// An attempt begun: what `attempt_begin` answers.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Begun {
    /// The attempt's id.
    pub attempt: u64,
    /// The target.
    pub track_id: u64,
    /// The target's pose as last seen.
    pub pose: Pose,
    /// The neighbours held with it.
    pub neighbours: Vec<u64>,
    /// Set when the target is not graspable.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
    /// Whether the attempt's `begin` line is on the log's disk.
    #[serde(flatten)]
    pub logged: Logged,
}

/// An attempt being ended: waiting for its settle frames.
#[derive(Debug)]
struct Ending {
    /// The last frame tracked when `attempt_end` came; frames after it settle.
    after_seq: Option<u64>,
    /// What each settle frame so far showed of the attempt.
    sightings: Vec<SettleView>,
    /// The `attempt_end`s waiting for the verdict.
    waiters: Vec<oneshot::Sender<Ended>>,
}

/// An open attempt in the book.
#[derive(Debug)]
struct Open {
    /// What was known at the begin.
    attempt: Attempt,
    /// When it began, for `max_open_s`.
    opened: Instant,
    /// The same, for the record (ms since the Unix epoch).
    begun_unix_ms: f64,
    /// The scene's motion from the begin frame to the last frame tracked.
    motion: Rigid,
    /// Set once `attempt_end` came.
    ending: Option<Ending>,
}

/// The attempts of a service's run.
#[derive(Debug)]
pub struct AttemptBook {
    /// Tolerances, settle frames, limits.
    params: AttemptParams,
    /// The next attempt's id: one more than the highest in the log.
    next_id: u64,
    /// Open attempts, oldest first.
    open: Vec<Open>,
    /// Finished attempts, newest last, at most [`RECENT_KEPT`].
    recent: VecDeque<Finished>,
    /// Finished attempts by outcome, in the order of [`Outcome::ALL`].
    tally: [u64; Outcome::ALL.len()],
    /// The log, when configured.
    log: Option<AttemptLog>,
    /// Lines the disk did not take when they were written (each is warned
    /// about; they wait and are written later).
    log_errors: u64,
    /// Every track's last frames' morphology: an attempt records the
    /// median over the frames before the grasp.
    history: MorphologyHistory,
}

impl AttemptBook {
    /// A book judging with `params`, logging to `log`, opened at
    /// `now_unix_ms` on what the log says: ids continue from it, and the
    /// attempts it has open are ended as `interrupted`.
    pub fn new(params: AttemptParams, log: Option<AttemptLog>, now_unix_ms: f64) -> AttemptBook {
        let mut book = AttemptBook {
            params,
            next_id: 1,
            open: Vec::new(),
            recent: VecDeque::new(),
            tally: [0; Outcome::ALL.len()],
            log,
            log_errors: 0,
            history: MorphologyHistory::default(),
        };
        let Some(log) = &mut book.log else {
            return book;
        };
        let recovered = log.take_recovered();
        book.next_id = recovered.last_id + 1;
        for b in recovered.open {
            tracing::warn!(
                attempt = b.attempt,
                track_id = b.track_id,
                "an attempt was open when the service stopped; it ends as `interrupted`"
            );
            let f = interrupted(b, now_unix_ms);
            book.record(f, Vec::new());
        }
        book
    }

    /// The parameters in use.
    pub fn params(&self) -> &AttemptParams {
        &self.params
    }

    /// The tracks the tracker must hold: those of every open attempt.
    fn held(&self) -> Vec<u64> {
        self.open
            .iter()
            .flat_map(|o| o.attempt.held_ids())
            .collect()
    }

    /// Records a finished attempt: tally, recent list, log, waiters.
    fn finish(&mut self, open: Open, finished: Finished) {
        let waiters = open.ending.map(|e| e.waiters).unwrap_or_default();
        self.record(finished, waiters);
    }

    /// Writes `line` to the log, if any; what it came to.
    fn log(&mut self, line: &LogLine) -> Logged {
        let logged = Logged::of(self.log.as_mut(), line, Instant::now());
        if let Some(e) = &logged.log_error {
            self.log_errors += 1;
            tracing::error!(error = %e, attempt = line.attempt(), "attempt line not logged yet");
        }
        logged
    }

    /// Tries the log's lines waiting for the disk again (at most every
    /// [`RETRY_EVERY`](crate::attempt::log::RETRY_EVERY)).
    fn retry_log(&mut self, now: Instant) {
        if let Some(Ok(())) = self.log.as_mut().and_then(|l| l.retry(now)) {
            tracing::info!("attempt lines that waited for the disk are logged");
        }
    }

    /// Records a finished attempt (tally, recent list, log) and tells the
    /// `waiters`.
    fn record(&mut self, finished: Finished, waiters: Vec<oneshot::Sender<Ended>>) {
        let k = Outcome::ALL
            .iter()
            .position(|&o| o == finished.outcome)
            .expect("every outcome is counted");
        self.tally[k] += 1;
        let logged = self.log(&LogLine::End(Box::new(finished.clone())));
        tracing::info!(
            attempt = finished.attempt,
            track_id = finished.track_id,
            outcome = finished.outcome.as_str(),
            disturbed = finished.disturbed.len(),
            "grasp attempt finished"
        );
        for w in waiters {
            let _ = w.send(Ended {
                finished: finished.clone(),
                logged: logged.clone(),
            });
        }
        self.recent.push_back(finished);
        while self.recent.len() > RECENT_KEPT {
            self.recent.pop_front();
        }
    }

    /// Ends as `timed_out` every attempt open longer than `max_open_s` at
    /// `now` (`now_unix_ms` on the wall clock).
    fn time_out(&mut self, now: Instant, now_unix_ms: f64) -> bool {
        let limit = Duration::from_secs_f64(self.params.max_open_s);
        let mut any = false;
        let mut i = 0;
        while i < self.open.len() {
            if now.duration_since(self.open[i].opened) > limit {
                let o = self.open.remove(i);
                let f = Finished {
                    attempt: o.attempt.id,
                    track_id: o.attempt.track_id,
                    outcome: Outcome::TimedOut,
                    seqs: [Some(o.attempt.pose.seq), None],
                    settle_seqs: None,
                    before: o.attempt.pose.clone(),
                    found: None,
                    disturbed: Vec::new(),
                    warning: o.attempt.warning.clone(),
                    unix_ms: [o.begun_unix_ms, now_unix_ms],
                };
                self.finish(o, f);
                any = true;
            } else {
                i += 1;
            }
        }
        any
    }

    /// After frame `seq` was tracked (`result`, with `motion` since the
    /// frame before) at `now_unix_ms`: carries the motion, counts settle
    /// frames, judges the attempts whose settle frames are in, times out the
    /// stale ones, and updates what the tracker holds.
    pub fn on_frame(
        &mut self,
        seq: u64,
        result: &AnalysisResult,
        motion: &Rigid,
        tracker: &mut Tracker,
        now_unix_ms: f64,
    ) {
        self.retry_log(Instant::now());
        self.history.observe(seq, result);
        let mut changed = self.time_out(Instant::now(), now_unix_ms);
        let settle = self.params.settle_frames;
        let mut i = 0;
        while i < self.open.len() {
            let o = &mut self.open[i];
            o.motion = motion.after(&o.motion);
            let due = match &mut o.ending {
                Some(e) if e.after_seq.is_none_or(|a| seq > a) => {
                    let seen = sight(&o.attempt, &o.motion, result, seq, &self.params);
                    e.sightings.push(seen);
                    e.sightings.len() >= settle as usize
                }
                _ => false,
            };
            if !due {
                i += 1;
                continue;
            }
            let o = self.open.remove(i);
            let sightings = o.ending.as_ref().map_or(&[][..], |e| &e.sightings[..]);
            let c = judge(&o.attempt, sightings, &self.params);
            let f = Finished {
                attempt: o.attempt.id,
                track_id: o.attempt.track_id,
                outcome: c.outcome,
                seqs: [Some(o.attempt.pose.seq), Some(seq)],
                settle_seqs: sightings.first().map(|s| [s.seq, seq]),
                before: o.attempt.pose.clone(),
                found: c.found,
                disturbed: c.disturbed,
                warning: o.attempt.warning.clone(),
                unix_ms: [o.begun_unix_ms, now_unix_ms],
            };
            self.finish(o, f);
            changed = true;
        }
        if changed {
            tracker.hold(&self.held());
        }
    }

    /// The targets of the open attempts, for the results' `attempt_open`.
    pub fn targets(&self) -> Vec<u64> {
        self.open.iter().map(|o| o.attempt.track_id).collect()
    }

    /// `status`'s `attempts`: open, counts by outcome, the lifting success
    /// rate (lifted among those judged, `timed_out` left out), the log.
    pub fn status(&self) -> AttemptCounts {
        let [lifted, not_lifted, moved, timed_out, interrupted] = self.tally;
        let judged = lifted + not_lifted + moved;
        let log = self.log.as_ref();
        AttemptCounts {
            open: self.open.len(),
            lifted,
            not_lifted,
            moved,
            timed_out,
            interrupted,
            success_rate: (judged > 0).then(|| lifted as f64 / judged as f64),
            log: log.map(|l| l.path().display().to_string()),
            log_errors: self.log_errors,
            log_waiting: log.map_or(0, |l| l.waiting()),
            log_lost: log.map_or(0, |l| l.lost()),
            log_error: log.and_then(|l| l.error()).map(str::to_string),
            recent: self
                .recent
                .iter()
                .rev()
                .take(STATUS_RECENT)
                .map(|f| RecentAttempt {
                    attempt: f.attempt,
                    track_id: f.track_id,
                    outcome: f.outcome,
                })
                .collect(),
        }
    }
}

/// An attempt the log has open, ended as `interrupted` at `now_unix_ms`.
fn interrupted(b: BeginLine, now_unix_ms: f64) -> Finished {
    Finished {
        attempt: b.attempt,
        track_id: b.track_id,
        outcome: Outcome::Interrupted,
        seqs: [Some(b.before.seq), None],
        settle_seqs: None,
        before: b.before,
        found: None,
        disturbed: Vec::new(),
        warning: b.warning,
        unix_ms: [b.begun_unix_ms, now_unix_ms],
    }
}

/// `status`'s `attempts`: how the grasps of this run went.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct AttemptCounts {
    /// Attempts begun and not yet judged.
    pub open: usize,
    /// Finished as `lifted`.
    pub lifted: u64,
    /// Finished as `not_lifted`.
    pub not_lifted: u64,
    /// Finished as `moved`.
    pub moved: u64,
    /// Finished as `timed_out` (never judged).
    pub timed_out: u64,
    /// Found open in the log when the service started, and ended as
    /// `interrupted` (never judged).
    pub interrupted: u64,
    /// `lifted` among the judged (`timed_out` and `interrupted` left out);
    /// `null` before any.
    pub success_rate: Option<f64>,
    /// The attempts' log file, when one is configured.
    pub log: Option<String>,
    /// Lines the disk did not take when they were written (they waited, and
    /// are in the log once `log_waiting` is back to 0).
    pub log_errors: u64,
    /// Lines waiting in memory for the disk to take them (tried again every
    /// second); 0 when every line is in the log.
    pub log_waiting: usize,
    /// Lines given up after waiting too long (a `lost` line in the log says
    /// which attempts'); 0 unless the disk stayed full for very long.
    pub log_lost: u64,
    /// Why the disk did not take the last line, while lines wait.
    pub log_error: Option<String>,
    /// The newest finished attempts, newest first (at most five).
    pub recent: Vec<RecentAttempt>,
}

/// A finished attempt in `status`: which, and how it ended.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct RecentAttempt {
    /// The attempt's id.
    pub attempt: u64,
    /// Its target's `track_id`.
    pub track_id: u64,
    /// How it ended.
    pub outcome: Outcome,
}

/// An attempt still open, as `attempts` lists it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct OpenAttempt {
    /// The attempt's id.
    pub attempt: u64,
    /// Its target's `track_id`.
    pub track_id: u64,
    /// The frame the target's pose was taken from.
    pub begin_seq: u64,
    /// Seconds since it began.
    pub open_s: f64,
    /// Whether `attempt_end` came and it waits for its settle frames.
    pub ending: bool,
}

/// What `attempts` answers (without `ok`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct AttemptsList {
    /// The open attempts, oldest first.
    pub open: Vec<OpenAttempt>,
    /// The most recent finished attempts, newest first.
    pub recent: Vec<Finished>,
    /// As `status`'s `attempts`.
    pub counts: AttemptCounts,
}

/// What the tracker last saw, as an attempt begins on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastFrame {
    /// The source's number of the last frame tracked (`None`: none yet).
    pub seq: Option<u64>,
    /// Its calibration (µm per px), for the attempt's distances.
    pub um_per_px: Option<f64>,
}

impl AttemptBook {
    /// Begins an attempt on `track_id`, as the `tracker` saw it in the last
    /// frame tracked (`last`), at `now_unix_ms`; attempts open too long are
    /// timed out first. The tracker holds the target and its neighbours
    /// from now on.
    pub fn begin(
        &mut self,
        track_id: u64,
        tracker: &mut Tracker,
        last: LastFrame,
        now_unix_ms: f64,
    ) -> Result<Begun, AttemptError> {
        if self.time_out(Instant::now(), now_unix_ms) {
            tracker.hold(&self.held());
        }
        let seq = last.seq.unwrap_or_default();
        let object = match tracker.track(track_id) {
            TrackState::Active(r) => r.object,
            TrackState::Unknown => {
                return Err(AttemptError::UnknownTrack(match last.seq {
                    Some(seq) => format!(
                        "no track {track_id} was ever started (as of frame {seq}); ids come from \
                         the objects' `track_id`"
                    ),
                    None => format!("no track {track_id}: no frame has been tracked yet"),
                }))
            }
            TrackState::Lost { frames, .. } => {
                return Err(AttemptError::TrackLost(format!(
                    "track {track_id} is lost: not seen for {frames} frame(s) as of frame {seq}; \
                     grasp a fibre that is seen now"
                )))
            }
            TrackState::Retired => {
                return Err(AttemptError::TrackLost(format!(
                    "track {track_id} was retired (not seen for too long); its id is never reused"
                )))
            }
        };
        if let Some(o) = self.open.iter().find(|o| o.attempt.track_id == track_id) {
            return Err(AttemptError::AttemptOpen(format!(
                "track {track_id} is already under open attempt {}; end it first",
                o.attempt.id
            )));
        }
        let seen: Vec<_> = tracker.seen_objects().cloned().collect();
        let um = last.um_per_px.unwrap_or(1.0);
        let mut attempt = Attempt::begin(
            self.next_id,
            &object,
            seq,
            &seen,
            tracker.next_id(),
            &self.params,
            um,
        );
        // The record's morphology: the median over the frames before the
        // grasp (the last frame's when the history has none of it).
        if let Some(m) = self.history.median(track_id) {
            attempt.pose.morphology = Some(m);
        }
        self.next_id += 1;
        let neighbours: Vec<u64> = attempt.neighbours.iter().map(|n| n.track_id).collect();
        let logged = self.log(&LogLine::Begin(Box::new(BeginLine {
            attempt: attempt.id,
            track_id,
            before: attempt.pose.clone(),
            neighbours: neighbours.clone(),
            warning: attempt.warning.clone(),
            begun_unix_ms: now_unix_ms,
        })));
        let begun = Begun {
            attempt: attempt.id,
            track_id,
            pose: attempt.pose.clone(),
            neighbours,
            warning: attempt.warning.clone(),
            logged,
        };
        tracing::info!(
            attempt = begun.attempt,
            track_id,
            seq,
            neighbours = ?begun.neighbours,
            "grasp attempt begun"
        );
        self.open.push(Open {
            attempt,
            opened: Instant::now(),
            begun_unix_ms: now_unix_ms,
            motion: Rigid::IDENTITY,
            ending: None,
        });
        tracker.hold(&self.held());
        Ok(begun)
    }

    /// Ends an attempt: its verdict comes on the channel once
    /// `settle_frames` frames after `last_seq` (the last frame tracked)
    /// were tracked.
    pub fn end(
        &mut self,
        which: Which,
        last_seq: Option<u64>,
    ) -> Result<oneshot::Receiver<Ended>, AttemptError> {
        let open = self.open.iter_mut().find(|o| match which {
            Which::Track(t) => o.attempt.track_id == t,
            Which::Attempt(a) => o.attempt.id == a,
        });
        let Some(open) = open else {
            let done = self.recent.iter().rev().find(|f| match which {
                Which::Track(t) => f.track_id == t,
                Which::Attempt(a) => f.attempt == a,
            });
            let what = match which {
                Which::Track(t) => format!("no open attempt on track {t}"),
                Which::Attempt(a) => format!("no open attempt {a}"),
            };
            return Err(AttemptError::NoAttempt(match done {
                Some(f) if matches!(which, Which::Attempt(_)) => format!(
                    "{what}: it ended as `{}`; see {{\"cmd\":\"attempts\"}}",
                    f.outcome.as_str()
                ),
                _ => format!("{what}; begin one with {{\"cmd\":\"attempt_begin\",\"track_id\":N}}"),
            }));
        };
        let (tx, rx) = oneshot::channel();
        let ending = open.ending.get_or_insert(Ending {
            after_seq: last_seq,
            sightings: Vec::new(),
            waiters: Vec::new(),
        });
        ending.waiters.push(tx);
        Ok(rx)
    }

    /// The open attempts (id, target, begin frame) and the `limit` most
    /// recent finished ones, newest first.
    pub fn list(&self, limit: usize) -> AttemptsList {
        AttemptsList {
            open: self
                .open
                .iter()
                .map(|o| OpenAttempt {
                    attempt: o.attempt.id,
                    track_id: o.attempt.track_id,
                    begin_seq: o.attempt.pose.seq,
                    open_s: o.opened.elapsed().as_secs_f64(),
                    ending: o.ending.is_some(),
                })
                .collect(),
            recent: self.recent.iter().rev().take(limit).cloned().collect(),
            counts: self.status(),
        }
    }

    /// How long `attempt_end` waits for its verdict.
    pub fn end_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.params.end_timeout_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{FibreObject, Status};
    use crate::track::TrackingParams;

    /// Three straight fibres, the middle one (`[1]`) left out when `lifted`.
    fn frame(lifted: bool) -> AnalysisResult {
        let fibre = |y: u32, len: u32| {
            FibreObject::new(
                0,
                Status::Graspable,
                [1000, y, 1000 + len - 1, y],
                3 * len,
                (0..len).map(|x| [1000 + x, y]).collect(),
            )
        };
        let mut objects = vec![fibre(900, 150), fibre(1100, 220), fibre(1300, 100)];
        if lifted {
            objects.remove(1);
        }
        crate::contract::bench_frame(objects)
    }

    /// Tracks `r` as frame `seq` and shows it to the book at `unix_ms`.
    fn step(
        book: &mut AttemptBook,
        tracker: &mut Tracker,
        seq: u64,
        mut r: AnalysisResult,
        unix_ms: f64,
    ) -> AnalysisResult {
        let t = tracker.update_after(&mut r, &[]).unwrap();
        book.on_frame(seq, &r, &t.motion.motion, tracker, unix_ms);
        r
    }

    fn last(seq: u64) -> LastFrame {
        LastFrame {
            seq: Some(seq),
            um_per_px: Some(11.0),
        }
    }

    #[test]
    fn an_attempt_on_a_fibre_that_is_gone_in_its_settle_frames_is_lifted() {
        let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
        let mut book = AttemptBook::new(AttemptParams::default(), None, 0.0);
        let none = LastFrame {
            seq: None,
            um_per_px: None,
        };
        assert_eq!(
            book.begin(1, &mut tracker, none, 0.0),
            Err(AttemptError::UnknownTrack(
                "no track 1: no frame has been tracked yet".into()
            ))
        );
        let r = step(&mut book, &mut tracker, 1, frame(false), 1.0);
        let target = r.objects[1].track_id.unwrap();
        let begun = book.begin(target, &mut tracker, last(1), 1000.0).unwrap();
        assert_eq!((begun.attempt, begun.track_id), (1, target));
        assert_eq!(book.targets(), vec![target]);
        assert!(matches!(
            book.begin(target, &mut tracker, last(1), 1000.0),
            Err(AttemptError::AttemptOpen(m)) if m.contains("already under open attempt 1")
        ));

        let mut verdict = book.end(Which::Track(target), Some(1)).unwrap();
        // `settle_frames` (3) frames after the end, the verdict comes.
        for seq in 2..=3 {
            step(&mut book, &mut tracker, seq, frame(true), 2000.0);
            assert!(verdict.try_recv().is_err(), "no verdict after frame {seq}");
        }
        step(&mut book, &mut tracker, 4, frame(true), 3000.0);
        let f = verdict.try_recv().expect("the verdict").finished;
        assert_eq!((f.attempt, f.outcome), (1, Outcome::Lifted));
        assert_eq!(f.seqs, [Some(1), Some(4)]);
        assert_eq!(f.settle_seqs, Some([2, 4]));
        assert_eq!(f.unix_ms, [1000.0, 3000.0]);

        let s = book.status();
        assert_eq!((s.open, s.lifted, s.success_rate), (0, 1, Some(1.0)));
        assert_eq!(s.recent[0].outcome, Outcome::Lifted);
        assert!(book.targets().is_empty());
        let list = book.list(10);
        assert!(list.open.is_empty());
        assert_eq!(list.recent, vec![f]);
        assert!(matches!(
            book.end(Which::Attempt(1), Some(4)),
            Err(AttemptError::NoAttempt(m)) if m.contains("it ended as `lifted`")
        ));
    }

    #[test]
    fn an_attempt_open_too_long_times_out_at_the_callers_time() {
        let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
        let params = AttemptParams {
            max_open_s: 0.0,
            ..AttemptParams::default()
        };
        let mut book = AttemptBook::new(params, None, 0.0);
        let r = step(&mut book, &mut tracker, 1, frame(false), 1.0);
        let target = r.objects[1].track_id.unwrap();
        book.begin(target, &mut tracker, last(1), 1000.0).unwrap();
        std::thread::sleep(Duration::from_millis(2));
        step(&mut book, &mut tracker, 2, frame(false), 5000.0);
        let list = book.list(10);
        assert!(list.open.is_empty());
        let f = &list.recent[0];
        assert_eq!(
            (f.outcome, f.unix_ms),
            (Outcome::TimedOut, [1000.0, 5000.0])
        );
        assert_eq!(list.counts.timed_out, 1);
        // Timed out attempts are not judged: no success rate yet.
        assert_eq!(list.counts.success_rate, None);
    }

    #[test]
    fn ids_go_on_from_the_log_and_an_attempt_left_open_is_ended_as_interrupted() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        let open = |now: f64| {
            let log = AttemptLog::open(&p, 1 << 20).unwrap();
            AttemptBook::new(AttemptParams::default(), Some(log), now)
        };
        let begin = |book: &mut AttemptBook| {
            let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
            let r = step(book, &mut tracker, 1, frame(false), 1.0);
            let target = r.objects[1].track_id.unwrap();
            book.begin(target, &mut tracker, last(1), 1000.0).unwrap()
        };
        let mut book = open(0.0);
        let b = begin(&mut book);
        assert_eq!((b.attempt, b.logged.logged), (1, Some(true)));
        // The service stops with the attempt open.
        drop(book);

        let mut book = open(5000.0);
        let list = book.list(10);
        assert!(list.open.is_empty());
        let f = &list.recent[0];
        assert_eq!((f.attempt, f.outcome), (1, Outcome::Interrupted));
        assert_eq!((f.unix_ms, f.seqs), ([1000.0, 5000.0], [Some(1), None]));
        assert_eq!(f.before, b.pose);
        assert_eq!(
            (list.counts.interrupted, list.counts.success_rate),
            (1, None)
        );
        assert_eq!(begin(&mut book).attempt, 2);
        drop(book);

        // Once ended, attempt 1 stays ended; 2 was left open in its turn.
        let book = open(9000.0);
        let recent: Vec<_> = book.list(10).recent.iter().map(|f| f.attempt).collect();
        assert_eq!(recent, [2]);
        let text = std::fs::read_to_string(&p).unwrap();
        let events: Vec<(String, u64)> = text
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                (
                    v["event"].as_str().unwrap().into(),
                    v["attempt"].as_u64().unwrap(),
                )
            })
            .collect();
        let e = |k: &str, a| (k.to_string(), a);
        assert_eq!(
            events,
            [e("begin", 1), e("end", 1), e("begin", 2), e("end", 2)]
        );
    }

    /// `frame(false)` with the target (`[1]`) measured as `contour_um`,
    /// with one kink of `kink_deg` when given.
    fn measured(contour_um: f64, kink_deg: Option<f64>) -> AnalysisResult {
        use crate::contract::{Kink, KinkClasses, Morphology, WidthSpread};
        let mut r = frame(false);
        let kinks: Vec<Kink> = kink_deg
            .map(|a| Kink {
                at_px: [1100.0, 1100.0],
                angle_deg: a,
                arc_um: 60.0,
            })
            .into_iter()
            .collect();
        let classes = KinkClasses::of(kinks.iter().map(|k| k.angle_deg));
        r.objects[1].morphology = Some(Morphology {
            contour_um,
            projected_um: contour_um / 1.02,
            curl_index: 0.02,
            shape_factor_pct: 100.0 / 1.02,
            kink_index_per_mm: classes.weighted() as f64 / (contour_um / 1000.0),
            kinks,
            kink_classes: classes,
            width_um: WidthSpread {
                median: contour_um / 80.0,
                p10: 25.0,
                p90: 35.0,
            },
        });
        r
    }

    #[test]
    fn the_record_carries_the_median_morphology_of_the_frames_before_the_grasp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        let log = AttemptLog::open(&p, 1 << 20).unwrap();
        let mut book = AttemptBook::new(AttemptParams::default(), Some(log), 0.0);
        let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
        // Twelve frames before the grasp: the first three read 9000 µm (they
        // fall out of the last nine); of the last nine, one reads a kink of
        // 30° and one 2600 µm, and the very last both.
        let mut target = None;
        for seq in 1..=12u64 {
            let r = match seq {
                1..=3 => measured(9000.0, None),
                6 => measured(2420.0, Some(30.0)),
                9 => measured(2600.0, None),
                12 => measured(2650.0, Some(50.0)),
                _ => measured(2400.0 + seq as f64, None),
            };
            let r = step(&mut book, &mut tracker, seq, r, seq as f64);
            target = r.objects[1].track_id;
        }
        let target = target.unwrap();
        let begun = book.begin(target, &mut tracker, last(12), 1000.0).unwrap();
        let m = begun.pose.morphology.clone().expect("a morphology");
        // Frames 4..=12: 2404, 2405, 2420, 2407, 2408, 2600, 2410, 2411, 2650.
        assert_eq!(m.contour_um, 2410.0);
        assert_eq!(m.width_um.median, 2410.0 / 80.0);
        assert!(m.kinks.is_empty(), "{m:?}");
        assert_eq!(m.kink_index_per_mm, 0.0);
        // Not the last frame's.
        assert_ne!(
            Some(&m),
            measured(2650.0, Some(50.0)).objects[1].morphology.as_ref()
        );
        // The end line carries it too, beside the outcome.
        let mut verdict = book.end(Which::Track(target), Some(12)).unwrap();
        for seq in 13..=15 {
            step(&mut book, &mut tracker, seq, frame(true), 2000.0);
        }
        let ended = verdict.try_recv().expect("the verdict").finished;
        assert_eq!(ended.outcome, Outcome::Lifted);
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 2);
        for l in &lines {
            let logged: crate::contract::Morphology =
                serde_json::from_value(l["before"]["morphology"].clone()).unwrap();
            assert_eq!(logged, m, "{l}");
        }
    }

    #[test]
    fn a_line_the_disk_refuses_is_said_so_in_the_answers_and_the_status() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        std::os::unix::fs::symlink("/dev/full", &p).unwrap();
        let log = AttemptLog::open(&p, 1 << 20).unwrap();
        let mut book = AttemptBook::new(AttemptParams::default(), Some(log), 0.0);
        let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
        let r = step(&mut book, &mut tracker, 1, frame(false), 1.0);
        let target = r.objects[1].track_id.unwrap();
        let b = book.begin(target, &mut tracker, last(1), 1000.0).unwrap();
        assert_eq!(b.logged.logged, Some(false));
        assert!(b
            .logged
            .log_error
            .as_deref()
            .unwrap()
            .contains("No space left"));
        let mut verdict = book.end(Which::Track(target), Some(1)).unwrap();
        for seq in 2..=4 {
            step(&mut book, &mut tracker, seq, frame(false), 2000.0);
        }
        let ended = verdict.try_recv().unwrap();
        assert_eq!(ended.finished.outcome, Outcome::NotLifted);
        assert_eq!(ended.logged.logged, Some(false));
        let s = book.status();
        assert_eq!((s.log_waiting, s.log_errors, s.log_lost), (2, 2, 0));
        assert!(s.log_error.unwrap().contains("No space left"));
        // Room again: the next frame after the retry interval writes both.
        std::fs::remove_file(&p).unwrap();
        std::thread::sleep(crate::attempt::log::RETRY_EVERY);
        step(&mut book, &mut tracker, 5, frame(false), 3000.0);
        let s = book.status();
        assert_eq!((s.log_waiting, s.log_error), (0, None));
        assert_eq!(std::fs::read_to_string(&p).unwrap().lines().count(), 2);
        // Without a log, the answers say nothing of it.
        let plain = serde_json::to_value(Logged::default()).unwrap();
        assert_eq!(plain, serde_json::json!({}));
    }
}
