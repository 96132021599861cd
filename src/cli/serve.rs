//! `fibregrasp serve`.

/// Arguments of `fibregrasp serve`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the subcommand; returns the exit code.
pub fn run(_args: Args) -> anyhow::Result<i32> {
    anyhow::bail!("`serve` is not available yet")
}
