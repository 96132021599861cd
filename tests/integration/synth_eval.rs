//! Synthetic scenes through the real analysis, scored against their ground
//! truth: the project's targets (README, "Synthetic scenes and evaluation")
//! on a small fixed set, so a regression in the analysis fails here.

use std::process::Command;

use fibregrasp::eval::{evaluate_scene, Report, Strictness, Tally};
use fibregrasp::synth::{render, SceneSpec};

/// The test suite's fixed set: full frames with the ring, and smaller
/// frames without it, where more fibres are isolated enough to grasp.
fn small_set() -> Vec<(String, SceneSpec, u64)> {
    let mut set = Vec::new();
    let ring = SceneSpec {
        fibres_min: 8,
        fibres_max: 25,
        ..SceneSpec::default()
    };
    for seed in [101, 102, 103] {
        set.push((format!("ring_{seed}"), ring.clone(), seed));
    }
    let open = SceneSpec {
        width: 1100,
        height: 900,
        ring: false,
        fibres_min: 4,
        fibres_max: 12,
        ..SceneSpec::default()
    };
    for seed in [201, 202, 203, 204, 205, 206] {
        set.push((format!("open_{seed}"), open.clone(), seed));
    }
    set
}

fn small_set_report() -> Report {
    let mut total = Tally::default();
    for (name, spec, seed) in small_set() {
        let scene = render(&spec, seed);
        let (t, _) = evaluate_scene(&name, &scene.image, &scene.truth, &scene.truth.params, true);
        total.merge(t);
    }
    let report = Report::new(total, Strictness::SmallSet);
    assert!(report.expected_objects >= 60, "{}", report.expected_objects);
    assert!(report.graspability.confusion.tp + report.graspability.confusion.fn_ >= 15);
    report
}

/// Every target of the README, with the small set's margins.
#[test]
fn the_analysis_meets_the_targets_on_the_small_set() {
    let report = small_set_report();
    let missed: Vec<String> = report
        .targets
        .iter()
        .filter(|t| !t.met)
        .map(|t| format!("{} = {:?} (bound {})", t.figure, t.value, t.target))
        .collect();
    assert!(
        missed.is_empty(),
        "targets missed: {missed:#?}\n{report}\ncases: {:#?}",
        report.cases.iter().take(30).collect::<Vec<_>>()
    );
}

#[test]
fn synth_writes_the_same_bytes_for_the_same_seed_and_eval_reads_them() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_fibregrasp");
    let synth = |out: &std::path::Path| {
        let s = Command::new(bin)
            .args(["synth", "--seed", "5", "--count", "2", "--fibres", "3..6"])
            .args(["--size", "700x500", "--no-ring", "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    synth(&a);
    synth(&b);
    for f in [
        "scene_0000.png",
        "scene_0000.json",
        "scene_0001.png",
        "scene_0001.json",
    ] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs");
    }
    let img = image::open(a.join("scene_0000.png")).unwrap();
    assert_eq!((img.width(), img.height()), (700, 500));

    let out = Command::new(bin)
        .args(["eval", "--no-rotation", "--json", "--scenes"])
        .arg(&a)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["schema"], "fibregrasp.eval/1");
    assert_eq!(doc["scenes"], 2);
    assert!(doc["expected_objects"].as_u64().unwrap() >= 1);
}

#[test]
fn bad_arguments_are_usage_errors() {
    let bin = env!("CARGO_BIN_EXE_fibregrasp");
    let dir = tempfile::tempdir().unwrap();
    let s = Command::new(bin)
        .args(["synth", "--fibres", "9..3", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(s.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&s.stderr).contains("empty range"));
    let s = Command::new(bin)
        .args(["synth", "--um-per-px", "0", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(s.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&s.stderr).contains("um_per_px"));
    let s = Command::new(bin)
        .args(["eval", "--scenes"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(s.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&s.stderr).contains("no scene_*.json"));
}
