//! The command line's own documents and manners: shell completions and
//! manual pages made from its definition name every subcommand, the
//! book's reference pages are what this build makes (`reference --check`),
//! and long work shows no progress bar (nor any escape code) when standard
//! error is a pipe.

use crate::{run, stderr, stdout};

/// The subcommands `fibregrasp --help` lists.
fn subcommands() -> Vec<String> {
    let help = stdout(&run(["--help"]));
    let names: Vec<String> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| *n != "help")
        .map(str::to_string)
        .collect();
    for expected in ["serve", "query", "bench-server", "completions", "man"] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} not in {names:?}"
        );
    }
    names
}

#[test]
fn completions_and_manual_pages_name_every_subcommand() {
    let subcommands = subcommands();
    for shell in ["bash", "zsh", "fish"] {
        let out = run(["completions", shell]);
        assert!(out.status.success(), "{shell}: {}", stderr(&out));
        let script = stdout(&out);
        for sub in &subcommands {
            assert!(
                script.contains(sub.as_str()),
                "{shell} completions lack {sub}"
            );
        }
    }
    let out = run(["man"]);
    assert!(out.status.success(), "{}", stderr(&out));
    // roff spells a hyphen `\-`.
    let page = stdout(&out).replace("\\-", "-");
    assert!(
        page.starts_with(".ie") || page.contains(".TH"),
        "not a man page: {page:.200}"
    );
    for sub in &subcommands {
        assert!(page.contains(sub.as_str()), "the man page lacks {sub}");
    }
    let dir = tempfile::tempdir().unwrap();
    let out = run(["man", "--dir", dir.path().to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    for page in std::iter::once("fibregrasp".to_string())
        .chain(subcommands.iter().map(|s| format!("fibregrasp-{s}")))
    {
        let path = dir.path().join(format!("{page}.1"));
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(text.contains(".TH"), "{} missing or empty", path.display());
    }
}

/// The repository's `docs/reference`.
fn committed_reference() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/reference")
}

#[test]
fn the_committed_reference_pages_are_what_this_build_makes() {
    let dir = committed_reference();
    let out = run(["reference", "--check", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "docs/reference is not what the code makes; regenerate with \
         `cargo run -- reference` and commit it:\n{}",
        stderr(&out)
    );
}

#[test]
fn a_reference_page_that_drifts_fails_the_check_and_is_named() {
    let copy = tempfile::tempdir().unwrap();
    let out = run(["reference", "--out", copy.path().to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ok = run([
        "reference",
        "--check",
        "--out",
        copy.path().to_str().unwrap(),
    ]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let errors = copy.path().join("errors.md");
    let page = std::fs::read_to_string(&errors).unwrap();
    let stale = page.replace("| `busy` |", "| `busy_once` |");
    assert_ne!(stale, page, "errors.md lists `busy`");
    std::fs::write(&errors, stale).unwrap();
    std::fs::remove_file(copy.path().join("cli.md")).unwrap();
    let drifted = run([
        "reference",
        "--check",
        "--out",
        copy.path().to_str().unwrap(),
    ]);
    assert_eq!(drifted.status.code(), Some(1), "{}", stderr(&drifted));
    let err = stderr(&drifted);
    assert!(err.contains("errors.md differs from the code"), "{err}");
    assert!(err.contains("cli.md is missing"), "{err}");
}

#[test]
fn long_work_with_standard_error_a_pipe_shows_no_bar_and_no_escape_codes() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = dir.path().join("scenes");
    let out = run([
        "synth",
        "--count",
        "3",
        "--size",
        "400x300",
        "--no-ring",
        "--out",
        scenes.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(stdout(&out).lines().count(), 3, "{}", stdout(&out));
    let images: Vec<String> = (0..3)
        .map(|i| {
            scenes
                .join(format!("scene_{i:04}.png"))
                .display()
                .to_string()
        })
        .collect();
    let analyze = run(["analyze"]
        .into_iter()
        .chain(images.iter().map(String::as_str)));
    assert!(analyze.status.success(), "{}", stderr(&analyze));
    let eval = run(["eval", "--scenes", scenes.to_str().unwrap()]);
    // Three scenes may miss the evaluation's targets (exit 1); they were read.
    assert!(
        matches!(eval.status.code(), Some(0 | 1)),
        "{}",
        stderr(&eval)
    );
    for (what, out) in [("synth", &out), ("analyze", &analyze), ("eval", &eval)] {
        let err = stderr(out);
        assert!(
            !err.contains('\u{1b}') && !err.contains('\r'),
            "{what} wrote terminal codes to a pipe: {err:?}"
        );
        assert!(!err.contains("/3"), "{what} drew a bar on a pipe: {err:?}");
    }
}
