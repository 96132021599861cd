//! `fibregrasp cameras`: lists reachable GigE Vision (and USB3 Vision) cameras.

/// Arguments of `fibregrasp cameras`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON (one array) instead of a table.
    #[arg(long)]
    json: bool,
}

use super::CliResult;

/// Runs the subcommand.
#[cfg(feature = "gige")]
pub fn run(args: Args) -> CliResult {
    // Discovery broadcasts on every interface: this is the one place it runs.
    let cameras = fibregrasp::source::gige::list_cameras();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&cameras)?);
        return Ok(());
    }
    if cameras.is_empty() {
        return Err(anyhow::anyhow!(
            "no camera answered (check the cabling, the camera's IP configuration and the firewall; see the README)"
        )
        .into());
    }
    let rows: Vec<[String; 5]> = cameras
        .into_iter()
        .map(|c| [c.id, c.vendor, c.model, c.serial, c.address])
        .collect();
    let header = ["id", "vendor", "model", "serial", "address"].map(String::from);
    let mut widths = header.clone().map(|h| h.chars().count());
    for r in &rows {
        for (w, cell) in widths.iter_mut().zip(r) {
            *w = (*w).max(cell.chars().count());
        }
    }
    for r in std::iter::once(&header).chain(&rows) {
        let line: Vec<String> = r
            .iter()
            .zip(widths)
            .map(|(cell, w)| format!("{cell:<w$}"))
            .collect();
        println!("{}", line.join("  ").trim_end());
    }
    Ok(())
}

/// Runs the subcommand.
#[cfg(not(feature = "gige"))]
pub fn run(_args: Args) -> CliResult {
    Err(
        anyhow::anyhow!("this build has no GigE Vision support (build with the `gige` feature)")
            .into(),
    )
}
