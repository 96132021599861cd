//! The experiment record: attempt logs turned into tables and a report.
//!
//! `fibregrasp report LOG… --out DIR` reads the attempts' logs
//! ([`read_logs`]: one finished attempt per JSON line, other lines skipped)
//! and writes `attempts.csv` (one row per attempt, every morphology field a
//! column; `csv.rs`), `fibres.csv` (the population: each tested fibre
//! once, as first tested) and `report.html`, a self-contained page whose
//! plots (`html.rs`) are SVG drawn by `plotters`, inlined, so that it opens
//! with no network. The pairs' logs ([`crate::pairs::PairLog`]) given
//! too become `pairs.csv` and a section of the page (`pairs.rs`); each
//! log's lines are read as whichever they are.

use std::path::{Path, PathBuf};

use crate::attempt::Finished;

mod csv;
mod error;
mod html;
mod lines;
mod pairs;

pub use csv::{attempts_csv, fibres_csv, ATTEMPT_COLUMNS, FIBRE_COLUMNS};
pub use error::ReportError;
pub use html::{report_html, report_page};
pub use pairs::{pairs_csv, pairs_section, parse_pair_log, read_pair_logs, PAIR_COLUMNS};

/// The finished attempts of the logs at `paths`, in the order read. A line
/// that is JSON but not an attempt's end (no `outcome`, such as a begin
/// line) is skipped; a blank line too.
pub fn read_logs(paths: &[PathBuf]) -> Result<Vec<Finished>, ReportError> {
    lines::read_each(paths, parse_log)
}

/// The finished attempts of one log's `text` (read from `path`).
///
/// ```
/// use fibregrasp::report::parse_log;
/// let path = std::path::Path::new("attempts.jsonl");
/// assert!(parse_log(path, "\n{\"begin\": 3}\n").unwrap().is_empty());
/// let e = parse_log(path, "{\"outcome\": \"lifted\"}").unwrap_err();
/// assert!(e.to_string().starts_with("attempts.jsonl:1: "), "{e}");
/// ```
pub fn parse_log(path: &Path, text: &str) -> Result<Vec<Finished>, ReportError> {
    lines::parse_lines(
        path,
        text,
        |v| v.get("outcome").is_some(),
        "a finished attempt",
    )
}

#[cfg(test)]
mod tests;
