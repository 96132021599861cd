//! `fibregrasp cameras`.

/// Arguments of `fibregrasp cameras`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the subcommand; returns the exit code.
pub fn run(_args: Args) -> anyhow::Result<i32> {
    anyhow::bail!("`cameras` is not available yet")
}
