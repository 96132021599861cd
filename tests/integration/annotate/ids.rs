//! Fibres are addressed by their id, whatever the ids are: a person deletes
//! a fibre on the page (a gap in the ids), leaves a suggestion unconfirmed
//! (eval leaves it out), or another tool numbers them its own way; `eval`
//! and `tune` score such annotations as they score ids `0..n`.

use serde_json::Value;

fn eval_json(dir: &std::path::Path, config: &std::path::Path) -> Value {
    let out = crate::run(
        ["eval", "--json", "--config"]
            .iter()
            .map(std::ffi::OsStr::new)
            .chain([
                config.as_os_str(),
                "--annotations".as_ref(),
                dir.as_os_str(),
            ]),
    );
    assert!(out.status.success(), "{}", crate::stderr(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn edit(path: &std::path::Path, change: impl FnOnce(&mut Value)) {
    let mut a: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    change(&mut a);
    std::fs::write(path, a.to_string()).unwrap();
}

fn annotations(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".annotation.json"))
        .collect();
    v.sort();
    v
}

/// `v` with every number rounded to 9 digits: sums taken in another
/// order differ in the last bit.
fn rounded(v: &Value) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => Value::from((n.as_f64().unwrap() * 1e9).round() / 1e9),
        Value::Array(a) => Value::Array(a.iter().map(rounded).collect()),
        Value::Object(o) => Value::Object(o.iter().map(|(k, x)| (k.clone(), rounded(x))).collect()),
        other => other.clone(),
    }
}

/// The figures of a report that do not name fibres.
fn figures(v: &Value) -> Vec<(String, Value)> {
    [
        "scenes",
        "fibres",
        "expected_objects",
        "detection",
        "overlap",
        "graspability",
        "grasp_points_um",
        "length_error_pct",
        "curl_error",
        "multi_fibre_graspable",
        "spurious_graspable",
        "rotation",
    ]
    .iter()
    .map(|k| (k.to_string(), rounded(&v[*k])))
    .collect()
}

#[test]
fn random_ids_score_as_ids_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    crate::synth_small_set(&set, 31);
    let config = dir.path().join("defaults.toml");
    std::fs::write(&config, "").unwrap();
    let in_order = eval_json(&set, &config);
    // A fixed permutation of large, scattered ids (groups untouched).
    for (k, path) in annotations(&set).iter().enumerate() {
        edit(path, |a| {
            for f in a["fibres"].as_array_mut().unwrap() {
                let id = f["id"].as_u64().unwrap();
                f["id"] = Value::from((id * 7919 + 104_729 * (k as u64 + 1)) % 4_000_000_007);
            }
            a["fibres"].as_array_mut().unwrap().reverse();
        });
    }
    let scattered = eval_json(&set, &config);
    assert_eq!(figures(&in_order), figures(&scattered));
    assert_eq!(
        in_order["cases"].as_array().unwrap().len(),
        scattered["cases"].as_array().unwrap().len()
    );
}

#[test]
fn a_deleted_fibre_and_an_unconfirmed_one_leave_gaps_that_eval_and_tune_read() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    crate::synth_small_set(&set, 31);
    let config = dir.path().join("defaults.toml");
    std::fs::write(&config, "").unwrap();
    let paths = annotations(&set);
    // The first image: its first fibre deleted (ids start at 1).
    edit(&paths[0], |a| {
        a["fibres"].as_array_mut().unwrap().remove(0);
    });
    // The second: every suggestion confirmed but the first one; the ids
    // kept are 1..n, one short of what indexing by id could reach.
    edit(&paths[1], |a| {
        a["fibres"][0]["confirmed"] = Value::Bool(false);
    });
    // The third: a fibre in the middle deleted.
    edit(&paths[2], |a| {
        let f = a["fibres"].as_array_mut().unwrap();
        let mid = f.len() / 2;
        f.remove(mid);
    });
    let report = eval_json(&set, &config);
    assert_eq!(report["scenes"], 3);
    // tune reads the same set (a short search of one key).
    let out = crate::run(
        [
            "tune",
            "--keys",
            "threshold",
            "--budget-s",
            "60",
            "--json",
            "--config",
        ]
        .iter()
        .map(std::ffi::OsStr::new)
        .chain([
            config.as_os_str(),
            "--annotations".as_ref(),
            set.as_os_str(),
        ]),
    );
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let tuned: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(tuned["before"]["scenes"], 3);
}
