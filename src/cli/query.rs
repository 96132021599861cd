//! `fibregrasp query`.

/// Arguments of `fibregrasp query`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the subcommand; returns the exit code.
pub fn run(_args: Args) -> anyhow::Result<i32> {
    anyhow::bail!("`query` is not available yet")
}
