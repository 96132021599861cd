//! The command line's own documents: shell completions and manual pages
//! made from its definition name every subcommand.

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
