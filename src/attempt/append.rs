//! A log of JSON lines that survives a crash, generic over its line type:
//! the one writer of the grasp attempts' log ([`super::AttemptLog`], which
//! adds the lines waiting for a full disk) and of the pair attempts' log
//! ([`crate::pairs::PairLog`]).
//!
//! Each line goes out in one `write` and is flushed and `fsync`ed before
//! the next; a process killed mid-line cannot leave half of it (one `write`
//! of a regular file is whole or not at all), and a line torn by the
//! machine's crash is cut off when the log is opened again. A line the
//! disk refuses is cut off too, so it cannot run into the next. Before a
//! line would take the file past its size limit the file is renamed to
//! `<log>.1` (replacing the older one) and a new one started.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

use serde::Serialize;

/// An open log whose lines are `L`s as JSON.
#[derive(Debug)]
pub struct AppendLog<L> {
    /// Where it is.
    path: PathBuf,
    /// The file, opened for appending.
    file: File,
    /// Its size now (bytes): what a failed line is cut back to.
    size: u64,
    /// Rotate before a line takes it past this.
    max_bytes: u64,
    /// The lines' type (the log holds none).
    line: PhantomData<fn(&L)>,
}

impl<L: Serialize> AppendLog<L> {
    /// Opens (or creates) the log at `path`, cut after its last whole line.
    pub fn open(path: &Path, max_bytes: u64) -> std::io::Result<AppendLog<L>> {
        let (file, size) = open_file(path)?;
        Ok(AppendLog {
            path: path.to_path_buf(),
            file,
            size,
            max_bytes,
            line: PhantomData,
        })
    }

    /// Where the log is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Opens the path anew (the file may have been replaced or its disk
    /// remounted since a write failed).
    pub fn reopen(&mut self) -> std::io::Result<()> {
        (self.file, self.size) = open_file(&self.path)?;
        Ok(())
    }

    /// `line` as the log writes it: its JSON and a newline.
    pub fn text(line: &L) -> String {
        let mut text = serde_json::to_string(line).expect("log lines serialise");
        text.push('\n');
        text
    }

    /// Appends `line`, flushed and synced; on error nothing of it is left.
    pub fn append(&mut self, line: &L) -> std::io::Result<()> {
        self.append_text(&Self::text(line))
    }

    /// Appends a line already made ([`AppendLog::text`], newline
    /// included), flushed and synced; on error nothing of it is left.
    pub fn append_text(&mut self, text: &str) -> std::io::Result<()> {
        let written = (|| {
            if self.size > 0 && self.size + text.len() as u64 > self.max_bytes {
                self.rotate()?;
            }
            self.file.write_all(text.as_bytes())?;
            self.file.flush()?;
            self.file.sync_data()
        })();
        if let Err(e) = written {
            // A line half written would run into the next: cut it off.
            let _ = self.file.set_len(self.size);
            return Err(e);
        }
        self.size += text.len() as u64;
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

/// Opens the log at `path` for appending, cut after its last whole line;
/// with its size.
fn open_file(path: &Path) -> std::io::Result<(File, u64)> {
    let mut file = OpenOptions::new()
        .read(true)
        .append(true)
        .create(true)
        .open(path)?;
    let meta = file.metadata()?;
    let size = match meta.is_file() {
        true => whole_lines(&mut file, meta.len(), path)?,
        false => 0,
    };
    Ok((file, size))
}

/// Cuts `file` (of `size` bytes) after its last newline; the size kept.
fn whole_lines(file: &mut File, size: u64, path: &Path) -> std::io::Result<u64> {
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
            path = %path.display(),
            cut_bytes = size - keep,
            "the log ended in a torn line; it was cut off"
        );
        file.set_len(keep)?;
        file.sync_data()?;
    }
    Ok(keep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_torn_last_line_is_cut_off_and_the_next_line_follows_the_whole_ones() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.jsonl");
        std::fs::write(&path, "{\"n\":1}\n{\"n\":").unwrap();
        let mut log = AppendLog::<serde_json::Value>::open(&path, 1 << 20).unwrap();
        log.append(&serde_json::json!({"n": 2})).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "{\"n\":1}\n{\"n\":2}\n"
        );
    }

    #[test]
    fn a_line_past_the_limit_starts_a_new_file_after_renaming_the_old() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("log.jsonl");
        let mut log = AppendLog::<u32>::open(&path, 4).unwrap();
        log.append(&10).unwrap();
        log.append(&20).unwrap();
        let mut old = path.clone().into_os_string();
        old.push(".1");
        assert_eq!(std::fs::read_to_string(&old).unwrap(), "10\n");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "20\n");
    }

    #[test]
    fn a_line_the_disk_refuses_is_an_error_and_leaves_nothing() {
        let mut log = AppendLog::<u32>::open(Path::new("/dev/full"), 1 << 20).unwrap();
        assert!(log.append(&1).is_err());
    }
}
