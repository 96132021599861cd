//! Subcommands. Errors are `anyhow` here, at the edge; exit codes are
//! 0 (success), 1 (a failure, e.g. an unreadable input), 2 (bad usage or config).

use clap::{Parser, Subcommand};

/// Finds graspable paper fibres in backlit images and serves them to a test bench.
#[derive(Debug, Parser)]
#[command(name = "fibregrasp", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {}

/// Parses the command line, runs it, and returns the process exit code.
pub fn run() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match cli.command {}
}
