//! The lines of the attempts' log, and what a log read back says: the
//! highest attempt id given out, and the attempts begun and never ended.
//!
//! Every line is one JSON object whose `event` says what it records:
//! - `begin`: an attempt begun ([`BeginLine`]), written and synced when
//!   `attempt_begin` answers, so that an attempt open when the service dies
//!   is not lost;
//! - `end`: a finished attempt ([`Finished`], the `attempt_end` answer
//!   without `ok`); lines written before the log had begin lines have no
//!   `event` and are ends;
//! - `lost`: lines that could not be written for so long that they were
//!   given up ([`LostLine`]): the gap in the record is said, not silent.
//!
//! Other programs read the log: a line's fields may be added to, never
//! renamed. Each kind is a struct of its own, so that a field added to what
//! an attempt records (say, the fibre's morphology in its [`Pose`]) reaches
//! the line without touching this file.
//!
//! Attempt ids continue from the log: the service reads the log (and its
//! rotated `<log>.1`) when it opens it and gives the next attempt the
//! highest id found plus one, so an id names one attempt across restarts.
//! Ids stay small integers the bench can type back (`"attempt": 12`), in
//! the order the attempts began; ids taken from the clock would be neither,
//! and would repeat when the clock is set back. Without a log nothing is
//! kept, and each run counts from 1.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::outcome::Finished;
use super::pose::Pose;

/// One line of the attempts' log.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum LogLine {
    /// An attempt begun.
    Begin(Box<BeginLine>),
    /// An attempt finished (judged, timed out, or interrupted).
    End(Box<Finished>),
    /// Lines given up.
    Lost(LostLine),
}

impl LogLine {
    /// The attempt the line is about (for a `lost` line, the first given up).
    pub fn attempt(&self) -> u64 {
        match self {
            LogLine::Begin(b) => b.attempt,
            LogLine::End(f) => f.attempt,
            LogLine::Lost(l) => l.attempts.first().copied().unwrap_or_default(),
        }
    }
}

/// An attempt begun, as the log records it: what an `end` line would need
/// to close it if the service stops before it ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct BeginLine {
    /// The attempt's id.
    pub attempt: u64,
    /// The target's `track_id`.
    pub track_id: u64,
    /// The target as last seen before the attempt (as in the `end` line).
    pub before: Pose,
    /// The neighbours held with it (`track_id`s).
    pub neighbours: Vec<u64>,
    /// Why the target may not be graspable, if it may not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
    /// When it began (ms since the Unix epoch).
    pub begun_unix_ms: f64,
}

/// Lines the log could not take and that were given up (the disk stayed
/// full while more were waiting than are kept).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LostLine {
    /// How many lines were given up.
    pub lines: u64,
    /// The attempts whose lines they were, oldest first.
    pub attempts: Vec<u64>,
}

/// What the log says when it is opened.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recovered {
    /// The highest attempt id in the log (0 when there is none).
    pub last_id: u64,
    /// Attempts begun and never ended (the service stopped while they were
    /// open), oldest first.
    pub open: Vec<BeginLine>,
    /// Lines that could not be read as a line of the log (each is warned
    /// about and skipped).
    pub unreadable: usize,
}

/// Reads back the log at `path`: `<path>.1` (the rotated older part), then
/// `<path>`, each as far as its size now; a missing file is empty, and so
/// is anything but a regular file (a device reads without end).
pub fn read_back(path: &Path) -> std::io::Result<Recovered> {
    let mut older = path.as_os_str().to_owned();
    older.push(".1");
    let mut open: BTreeMap<u64, BeginLine> = BTreeMap::new();
    let mut out = Recovered::default();
    for p in [Path::new(&older), path] {
        let file = match std::fs::File::open(p) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(e),
        };
        let meta = file.metadata()?;
        if !meta.is_file() {
            continue;
        }
        let reader = BufReader::new(file.take(meta.len()));
        for (n, line) in reader.split(b'\n').enumerate() {
            let line = line?;
            if line.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            if !take_line(&line, &mut open, &mut out) {
                out.unreadable += 1;
                tracing::warn!(
                    file = %p.display(),
                    line = n + 1,
                    "a line of the attempts log is not a line of the log; skipped"
                );
            }
        }
    }
    out.open = open.into_values().collect();
    Ok(out)
}

/// Takes one line into what is known; `false` when it is not a log line.
fn take_line(line: &[u8], open: &mut BTreeMap<u64, BeginLine>, out: &mut Recovered) -> bool {
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(line) else {
        return false;
    };
    // Lines written before there were begin lines are ends.
    let event = v.get("event").and_then(|e| e.as_str()).unwrap_or("end");
    match event {
        "begin" => match serde_json::from_value::<BeginLine>(v) {
            Ok(b) => {
                out.last_id = out.last_id.max(b.attempt);
                open.insert(b.attempt, b);
                true
            }
            Err(_) => false,
        },
        "end" => match v.get("attempt").and_then(|a| a.as_u64()) {
            Some(id) => {
                out.last_id = out.last_id.max(id);
                open.remove(&id);
                true
            }
            None => false,
        },
        "lost" => match serde_json::from_value::<LostLine>(v) {
            Ok(l) => {
                // Their begin may be on disk and their end among the lost:
                // they are accounted for by this line, not open.
                for id in l.attempts {
                    out.last_id = out.last_id.max(id);
                    open.remove(&id);
                }
                true
            }
            Err(_) => false,
        },
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attempt::outcome::Outcome;
    use crate::contract::Status;

    fn pose() -> Pose {
        Pose {
            seq: 10,
            status: Status::Graspable,
            skeleton_px: vec![[1, 2], [2, 2]],
            centre_px: [1.5, 2.0],
            axis_deg: 0.0,
            length_um: Some(11.0),
            grasp: None,
            morphology: None,
        }
    }

    fn begin(id: u64) -> BeginLine {
        BeginLine {
            attempt: id,
            track_id: 3,
            before: pose(),
            neighbours: vec![4],
            warning: None,
            begun_unix_ms: 1.0,
        }
    }

    fn end(id: u64) -> Finished {
        Finished {
            attempt: id,
            track_id: 3,
            outcome: Outcome::Lifted,
            seqs: [Some(10), Some(20)],
            settle_seqs: Some([18, 20]),
            before: pose(),
            found: None,
            disturbed: vec![],
            warning: None,
            unix_ms: [1.0, 2.0],
        }
    }

    fn text(lines: &[LogLine]) -> String {
        lines
            .iter()
            .map(|l| serde_json::to_string(l).unwrap() + "\n")
            .collect()
    }

    #[test]
    fn an_end_line_is_the_finished_attempt_with_its_event_and_nothing_renamed() {
        let f = end(7);
        let line: serde_json::Value =
            serde_json::to_value(LogLine::End(Box::new(f.clone()))).expect("serialises");
        let mut plain = serde_json::to_value(&f).unwrap();
        plain["event"] = "end".into();
        assert_eq!(line, plain);
        let b = serde_json::to_value(LogLine::Begin(Box::new(begin(7)))).unwrap();
        assert_eq!(b["event"], "begin");
        assert_eq!(b["before"], serde_json::to_value(pose()).unwrap());
    }

    #[test]
    fn reading_back_finds_the_highest_id_and_the_attempts_never_ended() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.jsonl");
        // The older part: an end without `event` (as written before begin
        // lines), a begin ended in the newer part.
        let old = serde_json::to_string(&end(1)).unwrap() + "\n";
        std::fs::write(
            dir.path().join("a.jsonl.1"),
            old + &text(&[LogLine::Begin(Box::new(begin(2)))]),
        )
        .unwrap();
        std::fs::write(
            &p,
            text(&[
                LogLine::End(Box::new(end(2))),
                LogLine::Begin(Box::new(begin(3))),
                LogLine::Begin(Box::new(begin(4))),
                LogLine::Begin(Box::new(begin(5))),
                LogLine::Lost(LostLine {
                    lines: 1,
                    attempts: vec![4],
                }),
            ]) + "not json\n",
        )
        .unwrap();
        let r = read_back(&p).unwrap();
        assert_eq!(r.last_id, 5);
        assert_eq!(r.open.iter().map(|b| b.attempt).collect::<Vec<_>>(), [3, 5]);
        assert_eq!(r.open[0], begin(3));
        assert_eq!(r.unreadable, 1);
        // No log yet: nothing.
        assert_eq!(
            read_back(&dir.path().join("none")).unwrap(),
            Recovered::default()
        );
    }
}
