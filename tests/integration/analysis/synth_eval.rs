//! Synthetic scenes through the real analysis, scored against their ground
//! truth: the project's targets (README, "Synthetic scenes and evaluation")
//! on a small fixed set, so a regression in the analysis fails here; and
//! the same set drawn with the hard preset, held to what the analysis
//! reaches on it.

use std::process::Command;

use fibregrasp::eval::{evaluate_scene, Report, Strictness, Tally};
use fibregrasp::synth::{render, SceneSpec};

/// The test suite's fixed set: full frames with the ring, and smaller
/// frames without it, where more fibres are isolated enough to grasp.
fn small_set() -> Vec<(String, SceneSpec, u64)> {
    small_set_of(SceneSpec::default())
}

/// The same scenes drawn with the hard preset (`synth --preset hard`).
fn hard_small_set() -> Vec<(String, SceneSpec, u64)> {
    small_set_of(SceneSpec::hard())
}

fn small_set_of(preset: SceneSpec) -> Vec<(String, SceneSpec, u64)> {
    let mut set = Vec::new();
    let ring = SceneSpec {
        fibres_min: 8,
        fibres_max: 25,
        ..preset.clone()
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
        ..preset
    };
    for seed in [201, 202, 203, 204, 205, 206] {
        set.push((format!("open_{seed}"), open.clone(), seed));
    }
    set
}

fn report_of(set: Vec<(String, SceneSpec, u64)>) -> Report {
    let mut total = Tally::default();
    for (name, spec, seed) in set {
        let scene = render(&spec, seed);
        let (t, _) = evaluate_scene(&name, &scene.image, &scene.truth, &scene.truth.params, true);
        total.merge(t);
    }
    Report::new(total, Strictness::SmallSet)
}

fn small_set_report() -> Report {
    let report = report_of(small_set());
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

/// The hard small set: what the analysis reaches today, with a margin, so
/// that it cannot get worse unnoticed. 9 scenes, 84 expected objects.
/// Measured with the paper's single threshold (`hysteresis_low = 1`): not
/// detected 11.9 %, fused 9.5 %, overlap 0.846 / 0.750, graspability
/// 0.727 / 0.986 (11 graspable in truth), 1 graspable object of two fibres,
/// grasp points 7.2 µm, length error 0.53 %. With the hysteresis (the
/// default): not detected 2.4 %, fused 11.9 %, overlap 0.852 / 0.789,
/// graspability 1.000 / 0.973, 1 graspable object of two fibres (an
/// entangled pair), grasp points 7.0 µm, rotation confidence 1.00 for all,
/// length error 0.40 %. With the valley division too (the default): fused
/// 4.8 %, overlap 0.852 / 0.905, the rest as with the hysteresis alone. The
/// README's targets for fused pairs and overlaps are not met here: some
/// near-touching pairs are still one blob.
#[test]
fn the_analysis_holds_its_figures_on_the_hard_small_set() {
    let r = report_of(hard_small_set());
    let shown = format!("{r}");
    assert!(r.expected_objects >= 60, "{shown}");
    let g = &r.graspability.confusion;
    assert!(g.tp + g.fn_ >= 8, "{shown}");
    assert!(r.detection.not_detected_pct <= 5.0, "{shown}");
    assert!(r.detection.fused_pct <= 7.0, "{shown}");
    assert!(r.overlap.sensitivity.is_some_and(|v| v >= 0.8), "{shown}");
    assert!(r.overlap.specificity.is_some_and(|v| v >= 0.85), "{shown}");
    assert!(
        r.graspability.sensitivity.is_some_and(|v| v >= 0.9),
        "{shown}"
    );
    assert!(
        r.graspability.specificity.is_some_and(|v| v >= 0.95),
        "{shown}"
    );
    assert!(r.multi_fibre_graspable <= 1, "{shown}");
    assert!(r.grasp_points_um.mean <= 10.0, "{shown}");
    assert!(r.length_error_pct.median_abs <= 1.0, "{shown}");
}

#[test]
fn synth_hard_preset_writes_the_same_bytes_for_the_same_seed() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_fibregrasp");
    let synth = |out: &std::path::Path, preset: &str| {
        let s = Command::new(bin)
            .args(["synth", "--preset", preset, "--seed", "9", "--count", "1"])
            .args([
                "--fibres",
                "12..16",
                "--size",
                "1400x1100",
                "--no-ring",
                "--out",
            ])
            .arg(out)
            .output()
            .unwrap();
        assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    };
    let (a, b, d) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("d"),
    );
    synth(&a, "hard");
    synth(&b, "hard");
    synth(&d, "default");
    for f in ["scene_0000.png", "scene_0000.json"] {
        let x = std::fs::read(a.join(f)).unwrap();
        assert!(x == std::fs::read(b.join(f)).unwrap(), "{f} differs");
        assert!(
            x != std::fs::read(d.join(f)).unwrap(),
            "{f} as the default's"
        );
    }
    // The library's preset is the command's.
    let truth: fibregrasp::synth::GroundTruth =
        serde_json::from_slice(&std::fs::read(a.join("scene_0000.json")).unwrap()).unwrap();
    let spec = SceneSpec {
        width: 1400,
        height: 1100,
        ring: false,
        fibres_min: 12,
        fibres_max: 16,
        ..SceneSpec::hard()
    };
    assert!(truth == render(&spec, 9).truth);
    assert!(!truth.near_touching.is_empty());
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
