//! The book's reference pages (`docs/reference/`), made from the code so
//! that they say what this build does: the protocol (from the schemas of
//! [`crate::protocol::schema`]), the result's fields and its reason and note
//! codes (from [`crate::contract`]), the error codes
//! ([`crate::protocol::error::ErrorCode`]), the metrics (from what
//! [`crate::metrics::render`] writes) and the configuration's keys
//! ([`crate::config::reference`]). One file per page.
//!
//! [`pages`] are the pages the library can make; the binary adds the
//! command line's and the exit codes' (the command line is defined there)
//! and writes or checks them all with `fibregrasp reference [--check]`,
//! through [`write`](fn@write) and [`drift`], as `fibregrasp schema` does the
//! schemas. A test runs the check against the committed pages, so a page
//! that no longer says what the code does fails the build.

use std::path::Path;

mod errors;
mod fields;
mod markdown;
mod metrics;
mod protocol;
mod result;

pub use markdown::{cell, table};

/// Where the pages are kept, from the crate's root.
pub const DIR: &str = "docs/reference";

/// How to regenerate them, for messages.
pub const REGENERATE: &str = "cargo run -- reference --out docs/reference";

/// One page of the reference.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Page {
    /// Its file name in [`DIR`], e.g. `protocol.md`.
    pub name: String,
    /// What it holds, in a few words (for the index).
    pub about: String,
    /// Its Markdown text.
    pub text: String,
}

impl Page {
    /// A page called `name` about `about`.
    pub fn new(name: &str, about: &str, text: String) -> Page {
        Page {
            name: name.into(),
            about: about.into(),
            text,
        }
    }
}

/// The pages the library makes, in the order of the index.
pub fn pages() -> Vec<Page> {
    vec![
        Page::new(
            "configuration.md",
            "every key of the configuration file: type, default, range, meaning",
            crate::config::reference::page(),
        ),
        Page::new(
            "protocol.md",
            "every command of the TCP protocol, its options and its answer's fields",
            protocol::page(),
        ),
        Page::new(
            "result.md",
            "the result document's fields, its statuses, reason codes and note codes",
            result::page(),
        ),
        Page::new(
            "errors.md",
            "every error code of the protocol and the pages",
            errors::page(),
        ),
        Page::new(
            "metrics.md",
            "every metric of `GET /metrics`",
            metrics::page(),
        ),
    ]
}

/// The directory's `README.md`: what each page holds, `pages` in order.
pub fn index(pages: &[Page]) -> Page {
    let mut text = String::from(
        "# Reference\n\n\
         Made from the code; do not edit: regenerate with\n`",
    );
    text.push_str(REGENERATE);
    text.push_str(
        "`.\nA test fails when a page and the code differ.\n\n\
         | page | what it holds |\n| --- | --- |\n",
    );
    for p in pages {
        let title = p
            .text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# "))
            .unwrap_or(&p.name);
        text.push_str(&format!("| [{title}]({}) | {} |\n", p.name, p.about));
    }
    text.push_str(
        "| [JSON Schemas](../schema/README.md) | the protocol's schemas, \
         made from the same types (`fibregrasp schema`) |\n",
    );
    Page::new("README.md", "this index", text)
}

/// Writes `pages` into `dir` (made if missing), each atomically, and
/// removes Markdown files of `dir` that are no longer made; returns the
/// names written.
pub fn write(dir: &Path, pages: &[Page]) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir)?;
    for p in pages {
        crate::atomic_write::write_atomically(&dir.join(&p.name), p.text.as_bytes())?;
    }
    for stale in extra_files(dir, pages)? {
        std::fs::remove_file(dir.join(stale))?;
    }
    Ok(pages.iter().map(|p| p.name.clone()).collect())
}

/// How the pages in `dir` differ from `pages`: one line per page missing,
/// different or left over; empty when they agree.
pub fn drift(dir: &Path, pages: &[Page]) -> std::io::Result<Vec<String>> {
    let mut found = Vec::new();
    for p in pages {
        match std::fs::read_to_string(dir.join(&p.name)) {
            Ok(text) if text == p.text => {}
            Ok(text) => found.push(format!(
                "{} differs from the code{}",
                p.name,
                first_difference(&text, &p.text)
            )),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                found.push(format!("{} is missing", p.name))
            }
            Err(e) => return Err(e),
        }
    }
    for stale in extra_files(dir, pages)? {
        found.push(format!("{stale} is not made by the code any more"));
    }
    Ok(found)
}

/// Where two texts first part, as `: line N` (empty when one is the
/// other's beginning beyond its last line).
fn first_difference(committed: &str, made: &str) -> String {
    let mut a = committed.lines();
    let mut b = made.lines();
    let mut n = 1;
    loop {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => n += 1,
            (None, None) => return String::new(),
            _ => return format!(" from line {n}"),
        }
    }
}

/// The `.md` files of `dir` that are none of `pages`.
fn extra_files(dir: &Path, pages: &[Page]) -> std::io::Result<Vec<String>> {
    let mut extra = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if name.ends_with(".md") && !pages.iter().any(|p| p.name == name) {
            extra.push(name);
        }
    }
    extra.sort();
    Ok(extra)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_page_that_differs_is_named_with_its_line_and_one_left_over_too() {
        let dir = tempfile::tempdir().unwrap();
        let pages = vec![
            Page::new("a.md", "a", "# A\n\none\ntwo\n".into()),
            Page::new("b.md", "b", "# B\n".into()),
        ];
        write(dir.path(), &pages).unwrap();
        assert_eq!(drift(dir.path(), &pages).unwrap(), Vec::<String>::new());
        std::fs::write(dir.path().join("a.md"), "# A\n\none\nthree\n").unwrap();
        std::fs::write(dir.path().join("old.md"), "# Old\n").unwrap();
        std::fs::remove_file(dir.path().join("b.md")).unwrap();
        assert_eq!(
            drift(dir.path(), &pages).unwrap(),
            [
                "a.md differs from the code from line 4",
                "b.md is missing",
                "old.md is not made by the code any more",
            ]
        );
        write(dir.path(), &pages).unwrap();
        assert!(
            !dir.path().join("old.md").exists(),
            "a stale page is removed"
        );
        assert_eq!(drift(dir.path(), &pages).unwrap(), Vec::<String>::new());
    }

    #[test]
    fn every_page_is_titled_and_the_index_links_each() {
        let pages = pages();
        let index = index(&pages);
        for p in &pages {
            assert!(p.text.starts_with("# "), "{} has no title", p.name);
            assert!(p.text.ends_with('\n'), "{} does not end a line", p.name);
            assert!(
                index.text.contains(&format!("]({})", p.name)),
                "the index lacks {}",
                p.name
            );
        }
    }
}
