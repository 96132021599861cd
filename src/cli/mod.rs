//! Subcommands. Each returns `Result<(), Failure>`; the exit code is
//! decided once, here, from the kind of failure: 0 (success), 1 (a failure,
//! e.g. an unreadable input or an error answer), 2 (bad usage or
//! configuration). The library's errors are typed; `anyhow` carries them
//! here, at the edge, with their context.

use clap::{Parser, Subcommand};
use fibregrasp::protocol::error::ErrorCode;

mod analyze;
mod annotate;
mod bench_remote;
mod bench_server;
mod calibrate;
mod cameras;
mod docs;
mod eval;
mod logging;
mod progress;
mod query;
mod report;
mod serve;
mod synth;
mod tune;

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
    /// Annotate a directory of images in the browser (fibres, statuses, grasp points).
    Annotate(annotate::Args),
    /// Fit the `[analysis]` parameters to annotated images or scenes, cross-validated.
    Tune(tune::Args),
    /// Run the grasp-target service.
    Serve(serve::Args),
    /// Measure the service (latency, `latest` throughput, subscribers, memory) and print figures.
    BenchServer(bench_server::Args),
    /// Ask a running service (latest, status, subscribe, params, ...).
    Query(query::Args),
    /// List reachable GigE Vision cameras (broadcasts discovery on every interface).
    Cameras(cameras::Args),
    /// Fit `[calibration] px_to_stage_um` while the stage is jogged to known positions.
    Calibrate(calibrate::Args),
    /// Turn attempt and pair logs into the experiment record: attempts.csv, fibres.csv, pairs.csv, report.html.
    Report(report::Args),
    /// Print the shell completion script (bash, zsh, fish, ...).
    Completions(docs::CompletionsArgs),
    /// Print the manual page (or write every page with --dir).
    Man(docs::ManArgs),
    /// Write the protocol's JSON Schemas (docs/schema), or check them with --check.
    Schema(docs::SchemaArgs),
    /// Write the book's reference pages (docs/reference), or check them with --check.
    Reference(docs::ReferenceArgs),
}

/// How a subcommand failed.
#[derive(Debug)]
pub enum Failure {
    /// Bad usage or configuration: the message says what to change. Exit 2.
    Usage(anyhow::Error),
    /// Something went wrong (an unreadable file, an unreachable service). Exit 1.
    Failed(anyhow::Error),
    /// The failure was already reported on the output (e.g. a file's error
    /// among the results, or the missed targets in the report). Exit 1.
    Reported,
    /// The service answered with an error, printed as the answer; its code
    /// when this build knows it. Exit 1.
    Answered(Option<ErrorCode>),
}

impl Failure {
    /// A usage or configuration error with this message.
    pub fn usage(message: impl std::fmt::Display) -> Failure {
        Failure::Usage(anyhow::anyhow!("{message}"))
    }

    /// The exit code, and the message to print (if not printed already).
    fn exit(self) -> (i32, Option<anyhow::Error>) {
        match self {
            Failure::Usage(e) => (2, Some(e)),
            Failure::Failed(e) => (1, Some(e)),
            Failure::Answered(Some(ErrorCode::Unauthorized)) => (
                1,
                Some(anyhow::anyhow!(
                    "the service needs its token (`[server] token`): give it with --token"
                )),
            ),
            Failure::Reported | Failure::Answered(_) => (1, None),
        }
    }
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Failure {
        Failure::Failed(e.into())
    }
}

/// What every subcommand returns.
pub type CliResult = Result<(), Failure>;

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
    // The service sets up its log from its configuration; every other
    // subcommand shows its warnings.
    if !matches!(cli.command, Command::Serve(_)) {
        logging::init(logging::TOOL_LEVEL, fibregrasp::config::LogFormat::Text);
    }
    let result = match cli.command {
        Command::Analyze(a) => analyze::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Annotate(a) => annotate::run(a),
        Command::Tune(a) => tune::run(a),
        Command::Serve(a) => serve::run(a),
        Command::BenchServer(a) => bench_server::run(a),
        Command::Query(a) => query::run(a),
        Command::Cameras(a) => cameras::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Report(a) => report::run(a),
        Command::Completions(a) => docs::completions(a),
        Command::Man(a) => docs::man(a),
        Command::Schema(a) => docs::schema(a),
        Command::Reference(a) => docs::reference(a),
    };
    match result {
        Ok(()) => 0,
        Err(failure) => {
            let (code, message) = failure.exit();
            if let Some(e) = message {
                eprintln!("fibregrasp: {}", one_line(&e));
            }
            code
        }
    }
}

/// An error and its causes in one line, each cause said once: an error
/// whose message already quotes its cause (`{path}: {source}`) is not
/// followed by that cause again.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !line.contains(&cause) {
            line.push_str(": ");
            line.push_str(&cause);
        }
    }
    line
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_reference_lists_every_subcommand() {
        use clap::CommandFactory as _;
        let page = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/docs/reference/cli.md"
        ))
        .expect("docs/reference/cli.md is committed");
        for sub in super::Cli::command().get_subcommands() {
            let heading = format!("## fibregrasp {}\n", sub.get_name());
            assert!(
                page.contains(&heading),
                "docs/reference/cli.md lacks `fibregrasp {}`: run `cargo run -- reference`",
                sub.get_name()
            );
        }
    }

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let quoting = fibregrasp::eval::EvalError::Io {
            path: "/nonexistent".into(),
            source: io,
        };
        assert_eq!(
            super::one_line(&anyhow::Error::from(quoting)),
            "/nonexistent: No such file or directory"
        );
        let wrapped = anyhow::anyhow!("inner").context("outer");
        assert_eq!(super::one_line(&wrapped), "outer: inner");
    }
}
