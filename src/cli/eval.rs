//! `fibregrasp eval`.

/// Arguments of `fibregrasp eval`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the subcommand; returns the exit code.
pub fn run(_args: Args) -> anyhow::Result<i32> {
    anyhow::bail!("`eval` is not available yet")
}
