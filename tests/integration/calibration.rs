//! `fibregrasp calibrate` against the simulated camera on a simulated stage
//! of known map: the tool jogs the stage (`--jog-sim`) to five positions
//! spanning ±1.5 mm (the centre and the corners of a square), follows the
//! fibres, and the `[calibration]` section it prints recovers the true map
//! within 0.5 µm per mm, and puts the stage back where it stood. Also: `sim_jog` is
//! refused by a source without a simulated stage, and a bad positions file
//! is named with its line.

use std::path::Path;
use std::time::Duration;

use fibregrasp::config::{Config, SimConfig, SimMode, SourceConfig, SourceKind};
use fibregrasp::mat2::{self, Mat2};
use fibregrasp::synth::SceneSpec;
use serde_json::json;

use crate::helpers::{code, scenes, wait_until, Service, Setup};
use crate::{run, stderr, stdout};

/// The true map: 11 µm/px along x, 11.05 along y (pixels not quite
/// square), the camera turned by 2° against the stage, the stage's +Y up
/// the image (mirrored).
fn true_map() -> Mat2 {
    let (s, c) = 2f64.to_radians().sin_cos();
    mat2::mul([[c, -s], [s, c]], [[11.0, 0.0], [0.0, -11.05]])
}

/// A still scene (no drift, turns or churn) at the bench camera's size,
/// 2452×2056 px, with 40 to 55 fibres and no ring, on the simulated stage
/// of [`true_map`]. (On seeds 1–8 the map is recovered within 0.06–0.12 µm
/// per mm: `cargo run --release --example calibration_accuracy`.)
fn sim_service() -> Service {
    let sim = SimConfig {
        mode: SimMode::Drift,
        seed: 3,
        fps: 10.0,
        drift_um_per_s: 0.0,
        turn_every_s: 0.0,
        churn_every_s: 0.0,
        stage_px_to_um: Some(true_map()),
        spec: SceneSpec {
            width: 2452,
            height: 2056,
            ring: false,
            fibres_min: 40,
            fibres_max: 55,
            fines: false,
            hard_cases: false,
            ..SceneSpec::default()
        },
        ..SimConfig::default()
    };
    let mut setup = Setup {
        tracking: true,
        analyze: None,
        ..Setup::default()
    };
    setup.config.analysis = sim.spec.oracle_params();
    setup.config.source = SourceConfig {
        kind: Some(SourceKind::Sim),
        sim,
        ..SourceConfig::default()
    };
    Service::configured(setup)
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn calibrate_recovers_the_simulated_stages_map() {
    let svc = sim_service();
    let dir = tempfile::tempdir().unwrap();
    let positions = write(
        dir.path(),
        "square.txt",
        "# the centre and the corners of ±1.5 mm\n0 0\n1500 1500\n-1500 1500\n\
         1500 -1500\n-1500 -1500\n",
    );
    // The stage stands somewhere of its own before; calibrate puts it back.
    let start = [250.0, -400.0];
    let jogged = svc
        .client()
        .ask(json!({"cmd": "sim_jog", "position_stage_um": start}));
    assert_eq!(jogged["ok"], true, "{jogged}");
    let out = run([
        "calibrate",
        "--addr",
        &svc.addr.to_string(),
        "--positions",
        &positions,
        "--jog-sim",
    ]);
    let (text, err) = (stdout(&out), stderr(&out));
    assert!(out.status.success(), "{text}\n{err}");
    // The residuals, one line per position, and the progress.
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("# ") && l[2..].trim_start().starts_with(char::is_numeric))
        .collect();
    assert_eq!(rows.len(), 5, "{text}");
    assert!(err.contains("position 5: (-1500, -1500) µm"), "{err}");
    // The printed section is the configuration's [calibration].
    let cfg = Config::from_toml_str(&text, "calibrate's output").unwrap();
    let m = cfg.calibration.px_to_stage_um.expect("px_to_stage_um");
    let fitted = [[m[0][0], m[0][1]], [m[1][0], m[1][1]]];
    // A stage move of 1 mm in any direction, seen through the true map and
    // measured back through the fitted one, is 1 mm within 0.5 µm.
    let seen = mat2::inverse(true_map()).unwrap();
    let mut worst: f64 = 0.0;
    for deg in (0..360).step_by(15) {
        let (s, c) = (deg as f64).to_radians().sin_cos();
        let v = [1000.0 * c, 1000.0 * s];
        let back = mat2::mul_vec(fitted, mat2::mul_vec(seen, v));
        let err = (back[0] - v[0]).hypot(back[1] - v[1]);
        assert!(err <= 0.5, "{deg}°: {err:.3} µm per mm off\n{text}");
        worst = worst.max(err);
    }
    eprintln!("calibrate on the simulated stage: {worst:.3} µm per mm off at worst\n{text}");
    // The default offset: the image's centre is the first position (0, 0).
    let centre = [1225.5, 1027.5];
    let at = mat2::mul_vec(fitted, centre);
    assert!(
        (at[0] + m[0][2]).abs() < 0.01 && (at[1] + m[1][2]).abs() < 0.01,
        "{m:?}"
    );
    assert!(text.contains("mirrored (det A < 0)"), "{text}");
    // Back where it started, five jogs and the one home later (the source
    // moves the stage when it renders its next frame, after the answer).
    let status = wait_until(Duration::from_secs(30), "the stage's last jog", || {
        let s = svc.client().ask(json!({"cmd": "status"}));
        match s["source"]["stats"]["stage_jogs"].as_u64() >= Some(7) {
            true => Ok(s),
            false => Err(s.to_string()),
        }
    });
    let stats = &status["source"]["stats"];
    assert_eq!(stats["stage_um"], json!(start), "{status}");
    assert_eq!(stats["stage_jogs"], 7, "{status}");
    assert!(err.contains("back at (250, -400) µm"), "{err}");
}

#[test]
fn jogging_a_source_without_a_simulated_stage_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 2, (320, 256));
    let svc = Service::replay(files, 20.0, false, Setup::default());
    svc.wait_for_results(1);
    let refused = svc
        .client()
        .ask(json!({"cmd": "sim_jog", "position_stage_um": [0, 0]}));
    assert_eq!(code(&refused), "not_simulated", "{refused}");
    let positions = write(dir.path(), "p.txt", "0 0\n100 0\n0 100\n");
    let out = run([
        "calibrate",
        "--addr",
        &svc.addr.to_string(),
        "--positions",
        &positions,
        "--jog-sim",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(
        err.contains("not_simulated") && err.contains("`replay`"),
        "{err}"
    );
}

#[test]
fn a_bad_positions_file_is_named_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "bad.txt", "0 0\n1500 0\n1500\n");
    // Read before anything is asked: no service needed.
    let out = run(["calibrate", "--addr", "127.0.0.1:9", "--positions", &bad]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains(&format!("{bad}:3: ")), "{err}");
    assert!(err.contains("two numbers"), "{err}");
    let line = write(dir.path(), "line.txt", "0 0\n1000 0\n2000 0\n");
    let out = run(["calibrate", "--addr", "127.0.0.1:9", "--positions", &line]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("one line"), "{}", stderr(&out));
}
