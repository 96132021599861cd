//! The pair attempts' log: every `pair_check` appended as one JSON line —
//! the plan, the crossing measured and the verdict — so that an
//! experiment's record of its bonds survives a crash.
//!
//! The same discipline as the grasp attempts' log
//! ([`crate::attempt::AttemptLog`]), kept apart from it so that either can
//! change its lines alone: each line goes out in one `write`, flushed and
//! `fsync`ed; a torn last line is cut off when the log is opened again;
//! before a line would take the file past its size limit it is renamed to
//! `<log>.1` and a new one started.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::check::PairCheck;
use super::plan::PairPlan;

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
    /// Where it is.
    path: PathBuf,
    /// The file, opened for appending.
    file: File,
    /// Its size now (bytes).
    size: u64,
    /// Rotate before a line takes it past this.
    max_bytes: u64,
}

impl PairLog {
    /// Opens (or creates) the log at `path`, cutting off a torn last line.
    pub fn open(path: &Path, max_bytes: u64) -> Result<PairLog, PairLogError> {
        let err = |source| PairLogError {
            path: path.display().to_string(),
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .map_err(err)?;
        let size = file.metadata().map_err(err)?.len();
        let size = whole_lines(&mut file, size).map_err(err)?;
        Ok(PairLog {
            path: path.to_path_buf(),
            file,
            size,
            max_bytes,
        })
    }

    /// Where the log is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one pair attempt as a line, flushed and synced to the disk.
    pub fn append(&mut self, attempt: &PairAttempt) -> Result<(), PairLogError> {
        let mut line = serde_json::to_string(attempt).expect("pair attempts serialise");
        line.push('\n');
        let path = self.path.display().to_string();
        let err = |source| PairLogError { path, source };
        let written = (|| {
            if self.size > 0 && self.size + line.len() as u64 > self.max_bytes {
                self.rotate()?;
            }
            self.file.write_all(line.as_bytes())?;
            self.file.flush()?;
            self.file.sync_data()
        })();
        if let Err(e) = written {
            let _ = self.file.set_len(self.size);
            return Err(err(e));
        }
        self.size += line.len() as u64;
        Ok(())
    }

    /// `<log>` becomes `<log>.1`; a new, empty `<log>` is started.
    fn rotate(&mut self) -> std::io::Result<()> {
        let mut old = self.path.clone().into_os_string();
        old.push(".1");
        std::fs::rename(&self.path, &old)?;
        self.file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(&self.path)?;
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        self.size = 0;
        Ok(())
    }
}

/// Cuts `file` (of `size` bytes) after its last newline; the size kept.
fn whole_lines(file: &mut File, size: u64) -> std::io::Result<u64> {
    if size == 0 {
        return Ok(0);
    }
    let mut keep = size;
    let mut buf = [0u8; 4096];
    loop {
        let from = keep.saturating_sub(buf.len() as u64);
        let n = (keep - from) as usize;
        file.seek(SeekFrom::Start(from))?;
        file.read_exact(&mut buf[..n])?;
        if let Some(i) = buf[..n].iter().rposition(|&b| b == b'\n') {
            keep = from + i as u64 + 1;
            break;
        }
        if from == 0 {
            keep = 0;
            break;
        }
        keep = from;
    }
    if keep < size {
        tracing::warn!(
            cut_bytes = size - keep,
            "the pairs log ended in a torn line; it was cut off"
        );
        file.set_len(keep)?;
    }
    Ok(keep)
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
