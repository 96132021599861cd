//! `fibregrasp completions SHELL` and `fibregrasp man`: shell completions
//! and manual pages made from the command line's own definition, so they
//! name every subcommand and option this build has. `make install` puts
//! them where the shells and `man` look. `fibregrasp schema`: the
//! protocol's JSON Schemas, made from the server's types
//! ([`fibregrasp::protocol::schema`]).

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

/// Arguments of `fibregrasp schema`.
#[derive(Debug, clap::Args)]
pub struct SchemaArgs {
    /// The directory to write them into (the repository keeps them in
    /// `docs/schema`).
    #[arg(long, value_name = "DIR", default_value = fibregrasp::protocol::schema::DIR)]
    pub out: PathBuf,
    /// Write nothing: list how the files in --out differ from this build's
    /// schemas, and fail if they do.
    #[arg(long)]
    pub check: bool,
}

/// Writes the protocol's schemas into `--out`, or checks them.
pub fn schema(args: SchemaArgs) -> CliResult {
    use fibregrasp::protocol::schema;
    if args.check {
        let drift = schema::drift(&args.out)
            .with_context(|| format!("cannot read {}", args.out.display()))?;
        if drift.is_empty() {
            return Ok(());
        }
        for line in &drift {
            eprintln!("{}: {line}", args.out.display());
        }
        return Err(super::Failure::Failed(anyhow::anyhow!(
            "the schemas in {} are not this build's; regenerate with `{}`",
            args.out.display(),
            schema::REGENERATE
        )));
    }
    let written = schema::write(&args.out)
        .with_context(|| format!("cannot write the schemas into {}", args.out.display()))?;
    println!("{} files written to {}", written.len(), args.out.display());
    Ok(())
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
