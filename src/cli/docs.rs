//! `fibregrasp completions SHELL` and `fibregrasp man`: shell completions
//! and manual pages made from the command line's own definition, so they
//! name every subcommand and option this build has. `make install` puts
//! them where the shells and `man` look. `fibregrasp schema`: the
//! protocol's JSON Schemas, made from the server's types
//! ([`fibregrasp::protocol::schema`]). `fibregrasp reference`: the book's
//! reference pages ([`fibregrasp::reference`]), with the two made here
//! from the command line's definition: every subcommand and option, and
//! the exit codes.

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

/// Arguments of `fibregrasp reference`.
#[derive(Debug, clap::Args)]
pub struct ReferenceArgs {
    /// The directory to write the pages into (the repository keeps them in
    /// `docs/reference`).
    #[arg(long, value_name = "DIR", default_value = fibregrasp::reference::DIR)]
    pub out: PathBuf,
    /// Write nothing: list how the pages in --out differ from this build's,
    /// and fail if they do.
    #[arg(long)]
    pub check: bool,
}

/// Writes the reference pages into `--out`, or checks them.
pub fn reference(args: ReferenceArgs) -> CliResult {
    use fibregrasp::reference;
    let pages = reference_pages();
    if args.check {
        let drift = reference::drift(&args.out, &pages)
            .with_context(|| format!("cannot read {}", args.out.display()))?;
        return drifted(&args.out, &drift, "reference pages", reference::REGENERATE);
    }
    let written = reference::write(&args.out, &pages)
        .with_context(|| format!("cannot write the pages into {}", args.out.display()))?;
    println!("{} pages written to {}", written.len(), args.out.display());
    Ok(())
}

/// Every page of the reference: the command line's, the exit codes', the
/// library's, and the index.
fn reference_pages() -> Vec<fibregrasp::reference::Page> {
    use fibregrasp::reference::Page;
    let mut pages = vec![
        Page::new(
            "cli.md",
            "every subcommand and option, with its default",
            cli_page(),
        ),
        Page::new(
            "exit-codes.md",
            "what each exit status of `fibregrasp` means",
            exit_codes_page(),
        ),
    ];
    pages.extend(fibregrasp::reference::pages());
    let index = fibregrasp::reference::index(&pages);
    pages.push(index);
    pages
}

/// `cli.md`: every subcommand and its options, from clap's definition.
fn cli_page() -> String {
    use fibregrasp::reference::table;
    let cli = Cli::command();
    let mut out = String::from(
        "# Command line\n\n\
         `fibregrasp SUBCOMMAND [OPTIONS]`; `fibregrasp help SUBCOMMAND` (or `--help`) says the\n\
         same, `man fibregrasp-SUBCOMMAND` after `make install`. Exit codes: [exit-codes.md](exit-codes.md).\n\n",
    );
    let subs: Vec<&clap::Command> = cli.get_subcommands().filter(|s| !s.is_hide_set()).collect();
    out.push_str(&table(
        &["subcommand", "what it does"],
        &subs
            .iter()
            .map(|s| {
                vec![
                    format!("[`{0}`](#fibregrasp-{0})", s.get_name()),
                    help_of(s.get_about()),
                ]
            })
            .collect::<Vec<_>>(),
    ));
    for sub in subs {
        out.push_str(&format!("## fibregrasp {}\n\n", sub.get_name()));
        let about = sub
            .get_long_about()
            .or(sub.get_about())
            .map(|a| a.to_string())
            .unwrap_or_default();
        out.push_str(&format!("{}\n\n", about.trim()));
        let usage = sub
            .clone()
            .bin_name(format!("fibregrasp {}", sub.get_name()))
            .render_usage()
            .to_string();
        let usage = usage.trim_start_matches("Usage: ").trim();
        out.push_str(&format!("```text\n{usage}\n```\n\n"));
        let rows: Vec<Vec<String>> = sub
            .get_arguments()
            .filter(|a| !a.is_hide_set() && a.get_id() != "help" && a.get_id() != "version")
            .map(argument_row)
            .collect();
        if rows.is_empty() {
            out.push_str("No options.\n\n");
        } else {
            out.push_str(&table(&["argument", "default", "meaning"], &rows));
        }
    }
    out.trim_end().to_string() + "\n"
}

/// An argument as a row: how it is written, its default, its help (with
/// its choices and its environment variable).
fn argument_row(a: &clap::Arg) -> Vec<String> {
    let values: Vec<String> = a
        .get_value_names()
        .map(|v| v.iter().map(|n| n.to_string()).collect())
        .unwrap_or_else(|| vec![a.get_id().to_string().to_uppercase()]);
    let takes_value = a.get_action().takes_values();
    let written = if a.is_positional() {
        values.join(" ")
    } else {
        let mut names = Vec::new();
        if let Some(s) = a.get_short() {
            names.push(format!("-{s}"));
        }
        if let Some(l) = a.get_long() {
            names.push(format!("--{l}"));
        }
        for alias in a.get_visible_aliases().unwrap_or_default() {
            names.push(format!("--{alias}"));
        }
        let mut w = names.join(", ");
        if takes_value {
            w.push(' ');
            w.push_str(&values.join(" "));
        }
        w
    };
    let default = a
        .get_default_values()
        .iter()
        .map(|v| format!("`{}`", v.to_string_lossy()))
        .collect::<Vec<_>>()
        .join(", ");
    let mut meaning = sentence(help_of(a.get_long_help().or(a.get_help())));
    let choices: Vec<String> = a
        .get_possible_values()
        .iter()
        .filter(|p| !p.is_hide_set())
        .map(|p| format!("`{}`", p.get_name()))
        .collect();
    if takes_value && !choices.is_empty() {
        meaning.push_str(&format!(" One of {}.", choices.join(", ")));
    }
    if let Some(env) = a.get_env() {
        meaning.push_str(&format!(" Environment: `{}`.", env.to_string_lossy()));
    }
    if a.is_required_set() && !a.is_positional() {
        meaning.push_str(" Required.");
    }
    vec![format!("`{written}`"), default, meaning.trim().to_string()]
}

/// `text` ending as a sentence (with a full stop, unless it is empty or
/// ends with other punctuation), so that more can follow it.
fn sentence(mut text: String) -> String {
    if !text.is_empty() && !text.ends_with(['.', ':', '!', '?']) {
        text.push('.');
    }
    text
}

/// A help text on one line.
fn help_of(help: Option<&clap::builder::StyledStr>) -> String {
    help.map(|h| fibregrasp::reference::cell(&h.to_string()))
        .unwrap_or_default()
}

/// `exit-codes.md`: the exit status of each kind of [`Failure`], as
/// `run` decides it.
fn exit_codes_page() -> String {
    use super::Failure;
    use fibregrasp::protocol::error::ErrorCode;
    use fibregrasp::reference::table;
    // Every kind of failure, with what it is; the match makes a new kind
    // a compile error here until it is described.
    let kinds = [
        Failure::Usage(anyhow::anyhow!("")),
        Failure::Failed(anyhow::anyhow!("")),
        Failure::Reported,
        Failure::Answered(Some(ErrorCode::Unauthorized)),
        Failure::Answered(None),
    ];
    let mut rows = vec![vec![
        "`0`".to_string(),
        "success (also `--help` and `--version`)".to_string(),
    ]];
    for kind in kinds {
        let what = match &kind {
            Failure::Usage(_) => {
                "bad usage or configuration: a missing or malformed option (clap's own usage \
                 errors included), a configuration key out of range, no source chosen; the \
                 message names the option or the key"
            }
            Failure::Failed(_) => {
                "a failure: an unreadable input, an unreachable service, a port in use, a \
                 pipeline thread that died; the message says which"
            }
            Failure::Reported => {
                "a failure already reported on the output: a file's error among the \
                 results, a missed target of `eval --check`, a calibration over its tolerance"
            }
            Failure::Answered(Some(ErrorCode::Unauthorized)) => {
                "the service answered `unauthorized`: the message says to give `--token`"
            }
            Failure::Answered(_) => "the service answered an error, printed as the answer",
        };
        let (code, _) = kind.exit();
        rows.push(vec![format!("`{code}`"), what.to_string()]);
    }
    let mut out = String::from(
        "# Exit codes\n\n\
         The same for every subcommand; decided in one place from the kind of failure.\n\n",
    );
    out.push_str(&table(&["status", "when"], &rows));
    out.trim_end().to_string() + "\n"
}

/// The end of a `--check`: success when nothing drifted, else each
/// difference on standard error and a failure saying how to regenerate
/// `what` in `dir`.
fn drifted(dir: &std::path::Path, drift: &[String], what: &str, regenerate: &str) -> CliResult {
    if drift.is_empty() {
        return Ok(());
    }
    for line in drift {
        eprintln!("{}: {line}", dir.display());
    }
    Err(super::Failure::Failed(anyhow::anyhow!(
        "the {what} in {} are not this build's; regenerate with `{regenerate}`",
        dir.display()
    )))
}

/// Writes the protocol's schemas into `--out`, or checks them.
pub fn schema(args: SchemaArgs) -> CliResult {
    use fibregrasp::protocol::schema;
    if args.check {
        let drift = schema::drift(&args.out)
            .with_context(|| format!("cannot read {}", args.out.display()))?;
        return drifted(&args.out, &drift, "schemas", schema::REGENERATE);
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
