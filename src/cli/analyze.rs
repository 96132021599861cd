//! `fibregrasp analyze`.

/// Arguments of `fibregrasp analyze`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the subcommand; returns the exit code.
pub fn run(_args: Args) -> anyhow::Result<i32> {
    anyhow::bail!("`analyze` is not available yet")
}
