//! The attempts' log: every attempt's begin and end appended as one JSON
//! line each ([`LogLine`]), so that an experiment's record survives a crash
//! of the service or of the machine.
//!
//! Each line goes out in one `write` and is flushed and `fsync`ed before
//! the next; a process killed mid-line cannot leave half of it (one
//! `write` of a regular file is whole or not at all), and a line torn by
//! the machine's crash is cut off when the log is opened again. Before a
//! line would take the file past its size limit the file is renamed to
//! `<log>.1` (replacing the older one) and a new one started.
//!
//! A line the disk does not take (full, gone read-only, the file removed)
//! is kept in memory, in order with the lines after it, and written when
//! the disk takes lines again: on the next line written, or when the caller
//! retries ([`AttemptLog::retry`], at most every [`RETRY_EVERY`]); each
//! retry opens the path anew. The caller is told which lines are not on
//! the disk yet. Past [`MAX_WAITING`] lines waiting, the oldest are given
//! up, and a `lost` line says so in the log as soon as it takes lines again.

use std::collections::VecDeque;
use std::path::Path;
use std::time::{Duration, Instant};

use super::append::AppendLog;

use super::line::{read_back, LogLine, LostLine, Recovered};

/// Lines kept in memory while the disk does not take them; beyond, the
/// oldest are given up (a few MB: a line is a few kB).
pub const MAX_WAITING: usize = 1000;

/// How often the lines waiting are tried again.
pub const RETRY_EVERY: Duration = Duration::from_secs(1);

/// Why the log could not be opened or written.
#[derive(Debug, thiserror::Error)]
#[error("attempts log {path}: {source}")]
pub struct LogError {
    /// The log file.
    pub path: String,
    /// What failed.
    pub source: std::io::Error,
}

/// A line not yet on the disk.
#[derive(Debug)]
struct Waiting {
    /// The attempt it is about, for a `lost` line if it is given up.
    attempt: u64,
    /// The line, newline included.
    text: String,
}

/// An open attempts log.
#[derive(Debug)]
pub struct AttemptLog {
    /// The file: its lines appended, synced and rotated.
    file: AppendLog<LogLine>,
    /// Lines the disk did not take yet, oldest first.
    waiting: VecDeque<Waiting>,
    /// Lines given up since the last line written: said in a `lost` line.
    given_up: LostLine,
    /// Lines given up since the log was opened.
    lost_total: u64,
    /// Why the last write failed, while lines wait.
    error: Option<String>,
    /// When the lines waiting are tried again.
    retry_at: Option<Instant>,
    /// What the log said when it was opened, until the caller takes it.
    recovered: Recovered,
}

impl AttemptLog {
    /// Opens (or creates) the log at `path`, cutting off a torn last line,
    /// and reads back what it says ([`AttemptLog::take_recovered`]).
    pub fn open(path: &Path, max_bytes: u64) -> Result<AttemptLog, LogError> {
        let err = |source| LogError {
            path: path.display().to_string(),
            source,
        };
        let file = AppendLog::open(path, max_bytes).map_err(err)?;
        let recovered = read_back(path).map_err(err)?;
        Ok(AttemptLog {
            file,
            waiting: VecDeque::new(),
            given_up: LostLine {
                lines: 0,
                attempts: Vec::new(),
            },
            lost_total: 0,
            error: None,
            retry_at: None,
            recovered,
        })
    }

    /// Where the log is.
    pub fn path(&self) -> &Path {
        self.file.path()
    }

    /// What the log said when it was opened: the highest attempt id and the
    /// attempts never ended (empty once taken).
    pub fn take_recovered(&mut self) -> Recovered {
        std::mem::take(&mut self.recovered)
    }

    /// Lines not on the disk yet (the disk did not take them).
    pub fn waiting(&self) -> usize {
        self.waiting.len()
    }

    /// Lines given up since the log was opened.
    pub fn lost(&self) -> u64 {
        self.lost_total
    }

    /// Why the disk did not take the last line, while lines wait.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Appends `line`, flushed and synced to the disk after the lines still
    /// waiting. `Err`: it is not on the disk yet; it waits, and is written
    /// when the disk takes lines again.
    pub fn write(&mut self, line: &LogLine, now: Instant) -> Result<(), LogError> {
        self.waiting.push_back(Waiting {
            attempt: line.attempt(),
            text: AppendLog::text(line),
        });
        let written = self.flush(now);
        // Given up only when the disk still refuses them.
        while written.is_err() && self.waiting.len() > MAX_WAITING {
            let w = self.waiting.pop_front().expect("more than one waits");
            self.given_up.lines += 1;
            self.given_up.attempts.push(w.attempt);
            self.lost_total += 1;
            tracing::error!(
                attempt = w.attempt,
                "an attempts log line waited too long for the disk and is given up"
            );
        }
        written
    }

    /// Writes the lines waiting if [`RETRY_EVERY`] has passed since the
    /// last try; `None` when there was nothing to try.
    pub fn retry(&mut self, now: Instant) -> Option<Result<(), LogError>> {
        let due = self.retry_at.is_none_or(|at| now >= at);
        (!self.waiting.is_empty() && due).then(|| self.flush(now))
    }

    /// Writes the `lost` line if lines were given up, then every line
    /// waiting, in order, until one fails.
    fn flush(&mut self, now: Instant) -> Result<(), LogError> {
        let failed = self.error.is_some();
        let written = (|| {
            if failed {
                // The file may have been replaced or its disk remounted.
                self.file.reopen()?;
            }
            if self.given_up.lines > 0 {
                self.file.append(&LogLine::Lost(self.given_up.clone()))?;
                self.given_up.lines = 0;
                self.given_up.attempts.clear();
            }
            while !self.waiting.is_empty() {
                let text = std::mem::take(&mut self.waiting[0].text);
                if let Err(e) = self.file.append_text(&text) {
                    self.waiting[0].text = text;
                    return Err(e);
                }
                self.waiting.pop_front();
            }
            Ok(())
        })();
        match written {
            Ok(()) => {
                if failed {
                    tracing::info!(path = %self.file.path().display(), "the attempts log takes lines again");
                }
                self.error = None;
                self.retry_at = None;
                Ok(())
            }
            Err(source) => {
                if !failed {
                    tracing::error!(
                        path = %self.file.path().display(),
                        error = %source,
                        "the attempts log does not take lines; they wait in memory"
                    );
                }
                self.error = Some(source.to_string());
                self.retry_at = Some(now + RETRY_EVERY);
                Err(LogError {
                    path: self.file.path().display().to_string(),
                    source,
                })
            }
        }
    }
}

impl Drop for AttemptLog {
    /// A last try for the lines waiting; those still not taken are said lost.
    fn drop(&mut self) {
        if self.waiting.is_empty() {
            return;
        }
        if self.flush(Instant::now()).is_err() {
            tracing::error!(
                lines = self.waiting.len(),
                path = %self.file.path().display(),
                "attempts log lines never taken by the disk are lost"
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attempt::outcome::{Finished, Outcome};
    use crate::attempt::pose::Pose;
    use crate::contract::Status;

    fn finished(id: u64) -> Finished {
        Finished {
            attempt: id,
            track_id: 3,
            outcome: Outcome::Lifted,
            seqs: [Some(10), Some(20)],
            settle_seqs: Some([18, 20]),
            before: Pose {
                seq: 10,
                status: Status::Graspable,
                skeleton_px: vec![[1, 2], [2, 2]],
                centre_px: [1.5, 2.0],
                axis_deg: 0.0,
                length_um: Some(11.0),
                grasp: None,
                morphology: None,
            },
            found: None,
            disturbed: vec![],
            warning: None,
            unix_ms: [1.0, 2.0],
        }
    }

    fn end(id: u64) -> LogLine {
        LogLine::End(Box::new(finished(id)))
    }

    /// The log's lines: the attempt of each, and its event.
    fn lines(p: &Path) -> Vec<(u64, String)> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                let id = v["attempt"].as_u64().unwrap_or_default();
                (id, v["event"].as_str().unwrap().to_string())
            })
            .collect()
    }

    fn ends(ids: &[u64]) -> Vec<(u64, String)> {
        ids.iter().map(|&i| (i, "end".to_string())).collect()
    }

    #[test]
    fn lines_append_and_read_back_across_reopens() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("attempts.jsonl");
        let now = Instant::now();
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        log.write(&end(1), now).unwrap();
        drop(log);
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        assert_eq!(log.take_recovered().last_id, 1);
        log.write(&end(2), now).unwrap();
        assert_eq!(lines(&p), ends(&[1, 2]));
        let text = std::fs::read_to_string(&p).unwrap();
        let first: Finished = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        assert_eq!(first, finished(1));
    }

    #[test]
    fn a_torn_last_line_is_cut_off_on_open() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        let now = Instant::now();
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        log.write(&end(1), now).unwrap();
        drop(log);
        let mut f = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
        std::io::Write::write_all(&mut f, b"{\"attempt\":2,\"trac").unwrap();
        drop(f);
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        log.write(&end(3), now).unwrap();
        assert_eq!(lines(&p), ends(&[1, 3]));
        // Nothing but a torn line: emptied.
        std::fs::write(&p, b"{\"half").unwrap();
        AttemptLog::open(&p, 1 << 20).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"");
    }

    #[test]
    fn the_log_rotates_before_passing_its_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        let one = serde_json::to_string(&end(1)).unwrap().len() as u64 + 1;
        let mut log = AttemptLog::open(&p, 2 * one + 10).unwrap();
        for id in 1..=5 {
            log.write(&end(id), Instant::now()).unwrap();
        }
        let old = dir.path().join("a.jsonl.1");
        assert_eq!(lines(&old), ends(&[3, 4]));
        assert_eq!(lines(&p), ends(&[5]));
        assert!(std::fs::metadata(&p).unwrap().len() <= 2 * one + 10);
    }

    /// The log's path made a link to `/dev/full`, whose writes fail as on a
    /// full disk (`ENOSPC`), and back to a file.
    fn full(p: &Path, full: bool) {
        let _ = std::fs::remove_file(p);
        if full {
            std::os::unix::fs::symlink("/dev/full", p).unwrap();
        }
    }

    #[test]
    fn lines_a_full_disk_refuses_wait_and_are_written_in_order_when_it_takes_them() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        full(&p, true);
        let t0 = Instant::now();
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        let e = log.write(&end(1), t0).unwrap_err();
        assert_eq!(e.source.raw_os_error(), Some(libc::ENOSPC), "{e}");
        assert!(log.write(&end(2), t0).is_err());
        assert_eq!(log.waiting(), 2);
        assert!(log.error().is_some_and(|e| e.contains("No space left")));
        // Not tried again before its time, and still refused after it.
        assert!(log.retry(t0).is_none());
        assert!(log.retry(t0 + RETRY_EVERY).unwrap().is_err());
        // The disk has room again: the next try writes them all, in order.
        full(&p, false);
        assert!(log.retry(t0 + RETRY_EVERY).is_none(), "not due yet");
        log.retry(t0 + 2 * RETRY_EVERY).unwrap().unwrap();
        assert_eq!((log.waiting(), log.error()), (0, None));
        log.write(&end(3), t0).unwrap();
        assert_eq!(lines(&p), ends(&[1, 2, 3]));
        // Nothing waits: nothing to try.
        assert!(log.retry(t0 + 9 * RETRY_EVERY).is_none());
    }

    #[test]
    fn lines_waiting_beyond_the_limit_are_given_up_and_the_log_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        full(&p, true);
        let now = Instant::now();
        let mut log = AttemptLog::open(&p, 1 << 30).unwrap();
        let n = MAX_WAITING as u64 + 2;
        for id in 1..=n {
            assert!(log.write(&end(id), now).is_err());
        }
        assert_eq!((log.waiting(), log.lost()), (MAX_WAITING, 2));
        full(&p, false);
        log.write(&end(n + 1), now).unwrap();
        let got = lines(&p);
        assert_eq!(got[0], (0, "lost".to_string()));
        let text = std::fs::read_to_string(&p).unwrap();
        let lost: LostLine = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        assert_eq!(
            lost,
            LostLine {
                lines: 2,
                attempts: vec![1, 2]
            }
        );
        assert_eq!(got[1..], ends(&(3..=n + 1).collect::<Vec<_>>())[..]);
        // Read back, the lost attempts are accounted for, not open.
        let r = read_back(&p).unwrap();
        assert_eq!((r.last_id, r.open.len()), (n + 1, 0));
    }
}
