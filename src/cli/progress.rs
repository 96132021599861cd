//! A progress bar on standard error for long work (`synth`, `analyze` of
//! many files, `eval`), only when standard error is a terminal: a pipe, a
//! file or the journal gets no bar and no escape codes, only the output.

use std::io::IsTerminal as _;

use indicatif::{ProgressBar, ProgressStyle};

/// The bar, or nothing when standard error is not a terminal (or there is
/// only one item).
pub struct Progress(Option<ProgressBar>);

impl Progress {
    /// A bar counting `len` items of `what` (e.g. "scenes").
    pub fn new(len: u64, what: &str) -> Progress {
        let shown = len > 1 && std::io::stderr().is_terminal();
        Progress(shown.then(|| {
            let style = ProgressStyle::with_template(&format!(
                "{{bar:40}} {{pos}}/{{len}} {what}  {{elapsed}} (about {{eta}} left)"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            ProgressBar::new(len).with_style(style)
        }))
    }

    /// One more item done.
    pub fn inc(&self) {
        if let Some(bar) = &self.0 {
            bar.inc(1);
        }
    }

    /// Runs `f` (which prints) with the bar out of the way.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        match &self.0 {
            Some(bar) => bar.suspend(f),
            None => f(),
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}
