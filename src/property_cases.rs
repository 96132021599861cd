//! How every property test picks its cases (test builds only; the
//! integration tests include this same file).
//!
//! In `make test` a property runs its cases from one fixed seed, so a fresh
//! clone passes or fails the same way every time, and it writes nothing: the
//! cases kept in `tests/proptest-regressions/` run first, and a failure is
//! printed with the line that would keep it, not written into the tree.
//!
//! `make explore` (the environment variable `FIBREGRASP_EXPLORE=N`) runs `N`
//! cases per property from a new seed each run (or `FIBREGRASP_SEED`, to
//! repeat one) and appends each failure found to the property's file in
//! `tests/proptest-regressions/`, where committing it keeps the case for
//! every later `make test`.

use std::any::Any;
use std::fmt;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use proptest::test_runner::{Config, FailurePersistence, PersistedSeed, RngAlgorithm, RngSeed};

/// The seed of every property's cases in `make test`. Any fixed value would
/// do; changing it draws other cases, so it changes only with a reason.
pub const FIXED_SEED: u64 = 0x5eed_f1b2_e9a5_0034;

/// The variable that turns exploring on, with the number of cases per property.
pub const EXPLORE_VAR: &str = "FIBREGRASP_EXPLORE";

/// The variable that repeats an exploration's seed.
pub const SEED_VAR: &str = "FIBREGRASP_SEED";

/// The configuration of a property of `cases` cases: fixed seed and cases,
/// the committed regressions read and never written; or, under `make
/// explore`, that many cases from a new seed, a failure kept in the file.
pub fn config(cases: u32) -> Config {
    let explore = std::env::var(EXPLORE_VAR)
        .ok()
        .and_then(|v| v.trim().parse::<u32>().ok())
        .filter(|&n| n > 0);
    let (cases, seed, keep) = match explore {
        None => (cases, FIXED_SEED, false),
        Some(n) => {
            let seed = std::env::var(SEED_VAR)
                .ok()
                .and_then(|v| v.trim().parse::<u64>().ok())
                .unwrap_or_else(new_seed);
            eprintln!("property cases: {n} from seed {seed} ({SEED_VAR}={seed} repeats them)");
            (n, seed, true)
        }
    };
    Config {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: Some(Box::new(Regressions { keep })),
        ..Config::default()
    }
}

/// A seed nobody chose: the clock's nanoseconds mixed with the process id.
fn new_seed() -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    (nanos ^ (u64::from(std::process::id()) << 32)).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// The committed regressions of a test file: `tests/integration/X.rs` keeps
/// its cases in `tests/proptest-regressions/X.txt`, `src/X.rs` in
/// `tests/proptest-regressions/src/X.txt`.
pub fn regressions_file(source_file: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let source = Path::new(source_file);
    let relative = source.strip_prefix(root).unwrap_or(source);
    let relative = relative
        .strip_prefix("tests/integration")
        .unwrap_or(relative);
    root.join("tests/proptest-regressions")
        .join(relative)
        .with_extension("txt")
}

/// Reads a property's committed cases; writes a new one only when exploring.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Regressions {
    /// Whether a failure found is appended to the file (`make explore`) or
    /// only printed (`make test`, which writes nothing into the tree).
    keep: bool,
}

impl FailurePersistence for Regressions {
    fn load_persisted_failures2(&self, source_file: Option<&'static str>) -> Vec<PersistedSeed> {
        let Some(path) = source_file.map(regressions_file) else {
            return Vec::new();
        };
        let Ok(text) = fs::read_to_string(&path) else {
            return Vec::new();
        };
        text.lines()
            .filter_map(|line| {
                let seed = line.split('#').next().unwrap_or("").trim();
                if seed.is_empty() {
                    return None;
                }
                let parsed = seed.parse::<PersistedSeed>().ok();
                if parsed.is_none() {
                    eprintln!("{}: unreadable case `{seed}`, ignored", path.display());
                }
                parsed
            })
            .collect()
    }

    fn save_persisted_failure2(
        &mut self,
        source_file: Option<&'static str>,
        seed: PersistedSeed,
        shrunken_value: &dyn fmt::Debug,
    ) {
        let value = format!("{shrunken_value:?}").replace(['\n', '\r'], " ");
        let line = format!("{seed} # shrinks to {value}");
        let Some(path) = source_file.map(regressions_file) else {
            eprintln!("keep this case with the line: {line}");
            return;
        };
        if !self.keep {
            eprintln!(
                "to keep this case, add this line to {}:\n{line}",
                path.display()
            );
            return;
        }
        let appended = path
            .parent()
            .map_or(Ok(()), fs::create_dir_all)
            .and_then(|()| {
                let new = !path.exists();
                let mut f = fs::OpenOptions::new().create(true).append(true).open(&path)?;
                if new {
                    writeln!(f, "# Cases proptest found that once failed; each runs first in every test run.")?;
                }
                writeln!(f, "{line}")?;
                f.sync_all()
            });
        match appended {
            Ok(()) => eprintln!(
                "case kept in {} (commit the file to keep it for every run):\n{line}",
                path.display()
            ),
            Err(e) => eprintln!(
                "could not append to {}: {e}; keep the case with the line:\n{line}",
                path.display()
            ),
        }
    }

    fn box_clone(&self) -> Box<dyn FailurePersistence> {
        Box::new(self.clone())
    }

    fn eq(&self, other: &dyn FailurePersistence) -> bool {
        other.as_any().downcast_ref::<Self>() == Some(self)
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_integration_test_keeps_its_cases_where_they_were_committed() {
        let p = regressions_file("tests/integration/analysis/properties.rs");
        assert!(p.ends_with("tests/proptest-regressions/analysis/properties.txt"));
        assert!(p.is_file(), "{} is committed", p.display());
        let q = regressions_file("src/calibration/fit/tests.rs");
        assert!(q.ends_with("tests/proptest-regressions/src/calibration/fit/tests.txt"));
    }

    #[test]
    fn the_committed_cases_are_read() {
        let r = Regressions { keep: false };
        assert!(!r
            .load_persisted_failures2(Some("tests/integration/analysis/properties.rs"))
            .is_empty());
    }
}
