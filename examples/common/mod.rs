//! What the examples that read a set of synthetic scenes and its eval
//! document share: their arguments, and the document's cases.

use std::path::PathBuf;
use std::process::ExitCode;

/// Runs `run` and turns its error into a message on stderr and exit code 2.
pub fn main_of(name: &str, run: impl FnOnce() -> Result<(), String>) -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e}");
            ExitCode::from(2)
        }
    }
}

/// The arguments `--scenes DIR --eval EVAL.json`, and any other
/// `--key value` pairs `more` accepts (it returns false for a key it does
/// not know).
pub fn scenes_and_eval(
    mut more: impl FnMut(&str, String) -> Result<bool, String>,
) -> Result<(PathBuf, PathBuf), String> {
    let (mut scenes, mut eval) = (None, None);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next().ok_or(format!("{a} needs a value"))?;
        match a.as_str() {
            "--scenes" => scenes = Some(PathBuf::from(value)),
            "--eval" => eval = Some(PathBuf::from(value)),
            _ if more(&a, value)? => {}
            _ => return Err(format!("unknown argument {a:?}")),
        }
    }
    Ok((
        scenes.ok_or("--scenes DIR is required")?,
        eval.ok_or("--eval EVAL.json is required")?,
    ))
}

/// The cases of kind `kind` of an eval document (`fibregrasp eval --json`).
pub fn cases_of_kind(path: &PathBuf, kind: &str) -> Result<Vec<serde_json::Value>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let cases = doc["cases"].as_array().ok_or(format!(
        "{}: no `cases` list (not an eval document?)",
        path.display()
    ))?;
    Ok(cases
        .iter()
        .filter(|c| c["kind"] == kind)
        .cloned()
        .collect())
}
