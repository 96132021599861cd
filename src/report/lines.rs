//! A log's JSON lines read as records of one kind: the attempts' and the
//! pairs' readers differ only in which lines they take and what they read
//! them as, so that one list of logs serves both.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use super::error::ReportError;

/// The records `parse` finds in each of the logs at `paths`, in the order
/// read.
pub(super) fn read_each<T>(
    paths: &[PathBuf],
    parse: impl Fn(&Path, &str) -> Result<Vec<T>, ReportError>,
) -> Result<Vec<T>, ReportError> {
    let mut out = Vec::new();
    for path in paths {
        let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
            path: path.clone(),
            source,
        })?;
        out.extend(parse(path, &text)?);
    }
    Ok(out)
}

/// The JSON lines of `text` (read from `path`) that `wanted` takes, each
/// read as a `T`, `what` naming it in the error of a line that is not one;
/// blank lines and the lines `wanted` leaves are skipped.
pub(super) fn parse_lines<T: DeserializeOwned>(
    path: &Path,
    text: &str,
    wanted: impl Fn(&serde_json::Value) -> bool,
    what: &str,
) -> Result<Vec<T>, ReportError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let err = |message: String| ReportError::Line {
            path: path.to_path_buf(),
            line: i + 1,
            message,
        };
        let v: serde_json::Value =
            serde_json::from_str(line).map_err(|e| err(format!("not JSON: {e}")))?;
        if !wanted(&v) {
            continue;
        }
        out.push(serde_json::from_value(v).map_err(|e| err(format!("not {what}: {e}")))?);
    }
    Ok(out)
}
