//! `fibregrasp report`: attempt logs turned into the experiment record —
//! `attempts.csv`, `fibres.csv`, `pairs.csv` and `report.html` in one
//! directory.

use std::path::PathBuf;

use super::{CliResult, Failure};
use fibregrasp::atomic_write::write_atomically;
use fibregrasp::report::{
    attempts_csv, fibres_csv, pairs_csv, read_logs, read_pair_logs, report_page,
};

/// Arguments of `fibregrasp report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Attempt logs (`[attempts] log`, one JSON line per finished attempt)
    /// and pair logs (`[pairs] log`, one line per pair attempt), in any
    /// order; other lines are skipped.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Directory for attempts.csv, fibres.csv, pairs.csv and report.html
    /// (created if missing).
    #[arg(long, default_value = ".")]
    pub out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    let attempts = read_logs(&args.logs).map_err(|e| Failure::usage(format!("report: {e}")))?;
    let pairs = read_pair_logs(&args.logs).map_err(|e| Failure::usage(format!("report: {e}")))?;
    std::fs::create_dir_all(&args.out).map_err(|e| {
        Failure::Failed(anyhow::anyhow!("cannot create {}: {e}", args.out.display()))
    })?;
    let sources: Vec<String> = args.logs.iter().map(|p| p.display().to_string()).collect();
    for (name, text) in [
        ("attempts.csv", attempts_csv(&attempts)),
        ("fibres.csv", fibres_csv(&attempts)),
        ("pairs.csv", pairs_csv(&pairs)),
        ("report.html", report_page(&attempts, &pairs, &sources)),
    ] {
        let path = args.out.join(name);
        write_atomically(&path, text.as_bytes()).map_err(|e| {
            Failure::Failed(anyhow::anyhow!("cannot write {}: {e}", path.display()))
        })?;
    }
    println!(
        "{} attempts, {} pair attempts → {}",
        attempts.len(),
        pairs.len(),
        args.out
            .join("{attempts.csv,fibres.csv,pairs.csv,report.html}")
            .display()
    );
    Ok(())
}
