//! The pair attempts' log: every `pair_check` appended as one JSON line —
//! the plan, the crossing measured and the verdict — so that an
//! experiment's record of its bonds survives a crash.
//!
//! The same writer as the grasp attempts' log
//! ([`crate::attempt::append::AppendLog`]), with lines of its own so that
//! either can change its lines alone: each line goes out in one `write`,
//! flushed and `fsync`ed; a torn last line is cut off when the log is
//! opened again; before a line would take the file past its size limit it
//! is renamed to `<log>.1` and a new one started.

use std::path::Path;

use serde::Serialize;

use super::check::PairCheck;
use super::plan::PairPlan;
use crate::attempt::append::AppendLog;

/// One pair attempt as logged.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PairAttempt {
    /// When it was checked (ms since the Unix epoch).
    pub unix_ms: f64,
    /// The frame the pair was planned on.
    pub planned_seq: u64,
    /// The frame it was checked on.
    pub checked_seq: u64,
    /// The plan.
    pub plan: PairPlan,
    /// What was measured, and the verdict.
    pub check: PairCheck,
}

/// Why the log could not be opened or written.
#[derive(Debug, thiserror::Error)]
#[error("pairs log {path}: {source}")]
pub struct PairLogError {
    /// The log file.
    pub path: String,
    /// What failed.
    pub source: std::io::Error,
}

/// An open pair attempts' log.
#[derive(Debug)]
pub struct PairLog {
    /// The file: its lines appended, synced and rotated.
    file: AppendLog<PairAttempt>,
}

impl PairLog {
    /// Opens (or creates) the log at `path`, cutting off a torn last line.
    pub fn open(path: &Path, max_bytes: u64) -> Result<PairLog, PairLogError> {
        let file = AppendLog::open(path, max_bytes).map_err(|source| PairLogError {
            path: path.display().to_string(),
            source,
        })?;
        Ok(PairLog { file })
    }

    /// Where the log is.
    pub fn path(&self) -> &Path {
        self.file.path()
    }

    /// Appends one pair attempt as a line, flushed and synced to the disk.
    pub fn append(&mut self, attempt: &PairAttempt) -> Result<(), PairLogError> {
        self.file.append(attempt).map_err(|source| PairLogError {
            path: self.file.path().display().to_string(),
            source,
        })
    }
}

/// Reads a log's lines back (for `fibregrasp report` and the tests);
/// a line that is no pair attempt is an error naming its number.
pub fn read(path: &Path) -> Result<Vec<PairAttempt>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| format!("{}:{}: {e}", path.display(), i + 1))
        })
        .collect()
}
