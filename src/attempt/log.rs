//! The attempts' log: every finished attempt appended as one JSON line, so
//! that an experiment's record survives a crash of the service or of the
//! machine.
//!
//! Each line goes out in one `write` and is flushed and `fsync`ed before
//! the next; a process killed mid-line cannot leave half of it (one
//! `write` of a regular file is whole or not at all), and a line torn by
//! the machine's crash is cut off when the log is opened again. Before a
//! line would take the file past its size limit the file is renamed to
//! `<log>.1` (replacing the older one) and a new one started.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::outcome::Finished;

/// Why the log could not be opened or written.
#[derive(Debug, thiserror::Error)]
#[error("attempts log {path}: {source}")]
pub struct LogError {
    /// The log file.
    pub path: String,
    /// What failed.
    pub source: std::io::Error,
}

/// An open attempts log.
#[derive(Debug)]
pub struct AttemptLog {
    /// Where it is.
    path: PathBuf,
    /// The file, opened for appending.
    file: File,
    /// Its size now (bytes).
    size: u64,
    /// Rotate before a line takes it past this.
    max_bytes: u64,
}

impl AttemptLog {
    /// Opens (or creates) the log at `path`, cutting off a torn last line.
    pub fn open(path: &Path, max_bytes: u64) -> Result<AttemptLog, LogError> {
        let err = |source| LogError {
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
        Ok(AttemptLog {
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

    /// Appends one attempt as a line, flushed and synced to the disk.
    pub fn append(&mut self, attempt: &Finished) -> Result<(), LogError> {
        let mut line = serde_json::to_string(attempt).expect("attempts serialise");
        line.push('\n');
        let path = self.path.display().to_string();
        let err = |source| LogError { path, source };
        let written = (|| {
            if self.size > 0 && self.size + line.len() as u64 > self.max_bytes {
                self.rotate()?;
            }
            self.file.write_all(line.as_bytes())?;
            self.file.flush()?;
            self.file.sync_data()
        })();
        if let Err(e) = written {
            // A line half written would run into the next: cut it off.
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
            // The rename and the new file survive a crash of the machine.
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
            "the attempts log ended in a torn line; it was cut off"
        );
        file.set_len(keep)?;
        file.sync_data()?;
    }
    Ok(keep)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attempt::outcome::Outcome;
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

    fn lines(p: &Path) -> Vec<Finished> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }

    #[test]
    fn lines_append_and_read_back_across_reopens() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("attempts.jsonl");
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        log.append(&finished(1)).unwrap();
        drop(log);
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        log.append(&finished(2)).unwrap();
        assert_eq!(lines(&p), vec![finished(1), finished(2)]);
    }

    #[test]
    fn a_torn_last_line_is_cut_off_on_open() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        log.append(&finished(1)).unwrap();
        drop(log);
        let mut f = OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(b"{\"attempt\":2,\"trac").unwrap();
        drop(f);
        let mut log = AttemptLog::open(&p, 1 << 20).unwrap();
        log.append(&finished(3)).unwrap();
        assert_eq!(lines(&p), vec![finished(1), finished(3)]);
        // Nothing but a torn line: emptied.
        std::fs::write(&p, b"{\"half").unwrap();
        AttemptLog::open(&p, 1 << 20).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"");
    }

    #[test]
    fn the_log_rotates_before_passing_its_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        let one = serde_json::to_string(&finished(1)).unwrap().len() as u64 + 1;
        let mut log = AttemptLog::open(&p, 2 * one + 10).unwrap();
        for id in 1..=5 {
            log.append(&finished(id)).unwrap();
        }
        let old = dir.path().join("a.jsonl.1");
        assert_eq!(lines(&old), vec![finished(3), finished(4)]);
        assert_eq!(lines(&p), vec![finished(5)]);
        assert!(std::fs::metadata(&p).unwrap().len() <= 2 * one + 10);
    }
}
