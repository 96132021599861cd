//! Accepting the analysis' own suggestions: a person who confirms every
//! suggestion of the annotation page unchanged has annotated the lengths
//! and curls the analysis measured, so `eval --annotations` scores no
//! length error and no curl error, and says the targets are met.

use fibregrasp::annotate::Workspace;
use serde_json::Value;

#[test]
fn accepting_every_suggestion_unchanged_scores_the_analysis_own_length_and_curl() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    // Four frames of the evaluation set (ring, many fibres, some touching).
    let s = crate::run(
        ["synth", "--seed", "11", "--count", "4", "--out"]
            .iter()
            .map(std::ffi::OsStr::new)
            .chain([set.as_os_str()]),
    );
    assert!(s.status.success(), "{}", crate::stderr(&s));
    // Not the truth synth writes beside: the page suggests where there is none.
    for e in std::fs::read_dir(&set).unwrap() {
        let p = e.unwrap().path();
        if p.to_string_lossy().ends_with(".annotation.json") {
            std::fs::remove_file(p).unwrap();
        }
    }
    let config = dir.path().join("defaults.toml");
    std::fs::write(&config, "").unwrap();
    let cfg = fibregrasp::config::load(Some(&config)).unwrap();
    let (ws, refused) = Workspace::open(&set, cfg.analysis.clone(), cfg.image.clone()).unwrap();
    assert!(refused.is_empty(), "{refused:?}");
    assert_eq!(ws.images().len(), 4);
    // What the page shows, each fibre confirmed (Enter) and nothing else.
    for i in 0..ws.images().len() {
        let mut a = (*ws.suggestion(i).unwrap()).clone();
        for f in &mut a.fibres {
            f.confirmed = Some(true);
        }
        std::fs::write(ws.annotation_path(i), serde_json::to_string(&a).unwrap()).unwrap();
    }
    let out = crate::run(
        ["eval", "--json", "--no-rotation", "--config"]
            .iter()
            .map(std::ffi::OsStr::new)
            .chain([
                config.as_os_str(),
                "--annotations".as_ref(),
                set.as_os_str(),
            ]),
    );
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (length, curl) = (&v["length_error_pct"], &v["curl_error"]);
    assert!(length["n"].as_u64().unwrap() >= 10, "{length}");
    // Every fibre's, not only the median's.
    assert!(length["p95_abs"].as_f64().unwrap() <= 0.01, "{length}");
    assert!(curl["median_abs"].as_f64().unwrap() <= 0.001, "{curl}");
    for figure in ["length error, median |%|", "curl error, median |Δ|"] {
        let t = v["targets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["figure"] == figure)
            .unwrap_or_else(|| panic!("no target {figure} in {}", v["targets"]));
        assert_eq!(t["met"], true, "{t}");
    }
}
