//! Where the log goes, and how it looks: set up once per process, for every
//! subcommand, so that the warnings of `eval`, `analyze` and `synth` reach
//! the user as the service's do.
//!
//! - On a terminal: coloured lines with a timestamp.
//! - Under systemd (standard error is the stream `JOURNAL_STREAM` names):
//!   to journald, each event with its priority and its fields as journal
//!   fields (`F_SCENE=...`), through `tracing-journald`; if the journal's
//!   socket cannot be reached, plain lines without a timestamp (the journal
//!   stamps each line itself).
//! - Anywhere else (a pipe, a file): plain lines with a timestamp, never a
//!   colour code.
//! - `--log-format json` (`[log] format = "json"`): JSON lines on standard
//!   error wherever it goes.
//!
//! `RUST_LOG` overrides the level.

use std::io::IsTerminal;
use std::os::fd::AsFd;

use fibregrasp::config::LogFormat;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::EnvFilter;

/// The level of the tools that are not the service: their warnings, not
/// their progress.
pub const TOOL_LEVEL: &str = "warn";

/// Where standard error leads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Destination {
    /// A person's terminal: colours and timestamps.
    Terminal,
    /// systemd's journal: it keeps priorities, fields and its own timestamps.
    Journal,
    /// A pipe or a file: plain text.
    Plain,
}

/// Where standard error leads, from `JOURNAL_STREAM` (systemd's
/// `device:inode` of the stream it connected), standard error's own
/// `(device, inode)`, and whether it is a terminal. The journal is chosen
/// only when the two streams are the same, as systemd's documentation asks
/// (a child that inherited the variable but writes elsewhere is not under
/// the journal).
pub fn destination(
    journal_stream: Option<&str>,
    stderr_id: Option<(u64, u64)>,
    is_terminal: bool,
) -> Destination {
    let journal = journal_stream
        .and_then(|v| {
            let (dev, ino) = v.trim().split_once(':')?;
            Some((dev.parse::<u64>().ok()?, ino.parse::<u64>().ok()?))
        })
        .is_some_and(|id| Some(id) == stderr_id);
    if journal {
        Destination::Journal
    } else if is_terminal {
        Destination::Terminal
    } else {
        Destination::Plain
    }
}

/// Standard error's `(device, inode)`.
fn stderr_id() -> Option<(u64, u64)> {
    use std::os::fd::AsRawFd;
    let fd = std::io::stderr();
    // SAFETY: `stat` is plain data, for which all-zero is a valid value.
    let mut st: libc::stat = unsafe { std::mem::zeroed() };
    // SAFETY: fstat writes into `st`, which lives for the call; the
    // descriptor is standard error's, borrowed for the call.
    let rc = unsafe { libc::fstat(fd.as_fd().as_raw_fd(), &mut st) };
    (rc == 0).then_some((st.st_dev, st.st_ino))
}

/// Sets up `tracing` for this process: `level` unless `RUST_LOG` is set,
/// `format` as configured. A second call does nothing.
pub fn init(level: &str, format: LogFormat) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    let stderr = std::io::stderr();
    let dest = destination(
        std::env::var("JOURNAL_STREAM").ok().as_deref(),
        stderr_id(),
        stderr.is_terminal(),
    );
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(dest == Destination::Terminal);
    let _ = match (format, dest) {
        (LogFormat::Json, _) => tracing_subscriber::registry()
            .with(filter)
            .with(fmt.json())
            .try_init(),
        (LogFormat::Text, Destination::Journal) => match tracing_journald::layer() {
            Ok(journal) => tracing_subscriber::registry()
                .with(filter)
                .with(journal.with_syslog_identifier("fibregrasp".into()))
                .try_init(),
            Err(_) => tracing_subscriber::registry()
                .with(filter)
                .with(fmt.without_time())
                .try_init(),
        },
        (LogFormat::Text, _) => tracing_subscriber::registry()
            .with(filter)
            .with(fmt)
            .try_init(),
    };
}

#[cfg(test)]
mod tests {
    use super::{destination, Destination};

    #[test]
    fn the_journal_only_when_standard_error_is_the_stream_systemd_names() {
        assert_eq!(
            destination(Some("8:1234"), Some((8, 1234)), false),
            Destination::Journal
        );
        // Even on a terminal: systemd connected this very stream.
        assert_eq!(
            destination(Some("8:1234"), Some((8, 1234)), true),
            Destination::Journal
        );
        // Inherited by a process whose standard error was redirected.
        assert_eq!(
            destination(Some("8:1234"), Some((8, 99)), false),
            Destination::Plain
        );
        assert_eq!(
            destination(Some("8:1234"), Some((8, 99)), true),
            Destination::Terminal
        );
        assert_eq!(
            destination(Some("garbage"), Some((8, 1234)), false),
            Destination::Plain
        );
        assert_eq!(
            destination(None, Some((8, 1234)), true),
            Destination::Terminal
        );
        assert_eq!(destination(None, None, false), Destination::Plain);
    }
}
