//! Subcommands. Errors are `anyhow` here, at the edge; exit codes are
//! 0 (success), 1 (a failure, e.g. an unreadable input), 2 (bad usage or config).

use clap::{Parser, Subcommand};

mod analyze;
mod bench_remote;
mod bench_server;
mod cameras;
mod eval;
mod query;
mod serve;
mod synth;

/// Finds graspable paper fibres in backlit images and serves them to a test bench.
#[derive(Debug, Parser)]
#[command(name = "fibregrasp", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Analyse image files and print the results.
    Analyze(analyze::Args),
    /// Render synthetic fibre scenes with ground truth.
    Synth(synth::Args),
    /// Evaluate the analysis against synthetic ground truth (the paper's section 4).
    Eval(eval::Args),
    /// Run the grasp-target service.
    Serve(serve::Args),
    /// Measure the service (latency, `latest` throughput, subscribers, memory) and print figures.
    BenchServer(bench_server::Args),
    /// Ask a running service (latest, status, subscribe, params, ...).
    Query(query::Args),
    /// List reachable GigE Vision cameras (broadcasts discovery on every interface).
    Cameras(cameras::Args),
}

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
    let result = match cli.command {
        Command::Analyze(a) => analyze::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Serve(a) => serve::run(a),
        Command::BenchServer(a) => bench_server::run(a),
        Command::Query(a) => query::run(a),
        Command::Cameras(a) => cameras::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("fibregrasp: {e:#}");
            1
        }
    }
}
