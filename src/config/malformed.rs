//! A corpus of malformed configuration files, made from the shipped ones
//! (`config/demo.toml`, `config/fibregrasp.toml`) by fixed rules: control
//! characters (CR, DEL, NUL, SOH) in comments, keys and values; the file
//! cut off at many points; every value replaced by one of the wrong type,
//! a huge number, a fraction, a negative number or nothing; unknown and
//! repeated keys; bytes that are not UTF-8. Every error must name the file,
//! its line and column, and say in words what is wrong.

use super::*;
use crate::validate::comment_start;

/// The shipped configurations the corpus is made from.
const SHIPPED: [(&str, &str); 2] = [
    ("demo.toml", include_str!("../../config/demo.toml")),
    (
        "fibregrasp.toml",
        include_str!("../../config/fibregrasp.toml"),
    ),
];

/// The control characters put into the files.
const CONTROLS: [(char, &str); 4] = [
    ('\r', "cr"),
    ('\u{7f}', "del"),
    ('\0', "nul"),
    ('\u{1}', "soh"),
];

/// The values each key's value is replaced by.
const WRONG_VALUES: [(&str, &str); 10] = [
    ("string", "\"x\""),
    ("huge float", "1e999"),
    ("huge integer", "99999999999999999999999"),
    ("1e300", "1e300"),
    ("negative", "-1"),
    ("fraction", "70.5"),
    ("boolean", "true"),
    ("array", "[1, 2]"),
    ("table", "{ a = 1 }"),
    ("nothing", ""),
];

/// Every malformed variant of the shipped files: (name, text).
fn corpus() -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (name, text) in SHIPPED {
        let lines: Vec<&str> = text.lines().collect();
        let with_line = |i: usize, new: String| {
            let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            v[i] = new;
            v.join("\n") + "\n"
        };
        // Cut off at 97 points, on character boundaries.
        let step = (text.len() / 97).max(1);
        for cut in (step..text.len()).step_by(step) {
            let cut = (cut..text.len())
                .find(|&c| text.is_char_boundary(c))
                .unwrap_or(text.len());
            out.push((format!("{name} cut at byte {cut}"), text[..cut].to_string()));
        }
        for (c, tag) in CONTROLS {
            // Inside each of the first 20 comments, and at the start, the
            // middle and the end of every 7th line.
            let comments = lines
                .iter()
                .enumerate()
                .filter_map(|(i, l)| comment_start(l).map(|c| (i, c)));
            for (i, at) in comments.take(20) {
                let l = lines[i];
                let j = at + 1 + l[at + 1..].chars().next().map_or(0, char::len_utf8);
                out.push((
                    format!("{name} {tag} in the comment of line {}", i + 1),
                    with_line(i, format!("{}{c}{}", &l[..j], &l[j..])),
                ));
            }
            for i in (0..lines.len()).step_by(7) {
                let l = lines[i];
                let mid = (l.len() / 2..=l.len())
                    .find(|&m| l.is_char_boundary(m))
                    .unwrap_or(l.len());
                for (where_, j) in [("start", 0), ("middle", mid), ("end", l.len())] {
                    out.push((
                        format!("{name} {tag} at the {where_} of line {}", i + 1),
                        with_line(i, format!("{}{c}{}", &l[..j], &l[j..])),
                    ));
                }
            }
        }
        let settings: Vec<usize> = (0..lines.len())
            .filter(|&i| {
                let t = lines[i].trim_start();
                !t.starts_with('#') && !t.starts_with('[') && t.contains('=')
            })
            .collect();
        for &i in &settings {
            let (key, _) = lines[i].split_once('=').expect("a setting");
            for (what, value) in WRONG_VALUES {
                out.push((
                    format!("{name} line {} set to {what}", i + 1),
                    with_line(i, format!("{key}= {value}")),
                ));
            }
            out.push((
                format!("{name} line {} misspelt", i + 1),
                with_line(i, format!("bogus_{}", lines[i].trim_start())),
            ));
            let mut twice: Vec<&str> = lines.clone();
            twice.insert(i + 1, lines[i]);
            out.push((format!("{name} line {} twice", i + 1), twice.join("\n")));
        }
        // An unknown table, and a table twice.
        out.push((
            format!("{name} unknown table"),
            format!("{text}\n[nosuch]\nx = 1\n"),
        ));
        out.push((format!("{name} table twice"), format!("{text}\n[server]\n")));
    }
    out
}

#[test]
fn every_error_of_the_malformed_corpus_names_its_line_and_says_what_is_wrong() {
    let corpus = corpus();
    assert!(corpus.len() > 1000, "{} variants", corpus.len());
    let mut errors = 0;
    for (name, text) in &corpus {
        let Err(e) = Config::from_toml_str(text, "f.toml") else {
            continue;
        };
        errors += 1;
        let (path, key, message) = match &e {
            ConfigError::Parse { path, key, message }
            | ConfigError::Invalid { path, key, message } => (path, key, message),
            other => panic!("{name}: {other}"),
        };
        let place: Vec<&str> = path.splitn(3, ':').collect();
        assert!(
            place.len() == 3
                && place[0] == "f.toml"
                && place[1..]
                    .iter()
                    .all(|n| n.parse::<usize>().is_ok_and(|n| n > 0)),
            "{name}: no line and column: {e}"
        );
        assert!(message.trim().len() > 8, "{name}: no message: {e}");
        assert!(
            !key.contains('#') && !key.chars().any(char::is_control),
            "{name}: key {key:?}: {e}"
        );
        assert!(!e.to_string().contains("`(config)`"), "{name}: {e}");
    }
    // Most variants are errors (not all: a file cut at the end of a line,
    // a CR before a line feed, a number in range still pass).
    assert!(
        errors * 2 > corpus.len(),
        "{errors} errors of {}",
        corpus.len()
    );
}

#[test]
fn bytes_that_are_not_utf8_are_named_by_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("latin1.toml");
    std::fs::write(&path, b"[server]\n# caf\xe9\nmax_clients = 8\n").unwrap();
    let e = load(Some(&path)).unwrap_err().to_string();
    let origin = path.display().to_string();
    assert!(
        e.starts_with(&format!("{origin}:2:6: the file is not UTF-8")),
        "{e}"
    );
}

#[test]
fn the_issues_cases_say_what_is_wrong() {
    for (text, want) in [
        (
            "[server]\n# a\rcomment\n",
            "f.toml:2:4: a carriage return (CR)",
        ),
        (
            "[server]\n# a\u{7f}comment\n",
            "f.toml:2:4: the control character U+007F (DEL)",
        ),
        (
            "[web]\nlisten =",
            "f.toml:2:9: `web.listen`: the file ends here",
        ),
        (
            "[source]\nkind = \"gige\"\n",
            "f.toml:1:1: `source.gige.address`: required",
        ),
        (
            "[analysis]\nthreshold = 70.5\n",
            "f.toml:2:13: `analysis.threshold`: threshold must be a whole number 1..=255",
        ),
    ] {
        let e = Config::from_toml_str(text, "f.toml")
            .and_then(|c| c.source_kind().map(|_| c))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(want), "{text:?}: {e}");
    }
}
