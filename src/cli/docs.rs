//! `fibregrasp completions SHELL` and `fibregrasp man`: shell completions
//! and manual pages made from the command line's own definition, so they
//! name every subcommand and option this build has. `make install` puts
//! them where the shells and `man` look.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::CommandFactory as _;

use super::{Cli, CliResult};

/// Arguments of `fibregrasp completions`.
#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// Arguments of `fibregrasp man`.
#[derive(Debug, clap::Args)]
pub struct ManArgs {
    /// Write every page (`fibregrasp.1` and one per subcommand,
    /// `fibregrasp-serve.1`, ...) into this directory instead of printing
    /// the main page.
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
}

/// Prints the completion script for a shell.
pub fn completions(args: CompletionsArgs) -> CliResult {
    let mut cmd = Cli::command();
    let mut out = std::io::stdout().lock();
    clap_complete::generate(args.shell, &mut cmd, "fibregrasp", &mut out);
    out.flush()?;
    Ok(())
}

/// Prints the main manual page, or writes every page into `--dir`.
pub fn man(args: ManArgs) -> CliResult {
    let cmd = Cli::command();
    match args.dir {
        Some(dir) => {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            clap_mangen::generate_to(cmd, &dir)
                .with_context(|| format!("cannot write the pages into {}", dir.display()))?;
        }
        None => {
            let mut out = std::io::stdout().lock();
            clap_mangen::Man::new(cmd).render(&mut out)?;
            out.flush()?;
        }
    }
    Ok(())
}
