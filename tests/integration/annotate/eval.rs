//! A person's annotations through `eval --annotations`: on a synthetic set
//! (whose truth `synth` also writes as annotations) the figures are those of
//! `eval --scenes`; bad annotation files are named errors.

use serde_json::Value;

fn eval_json(flag: &str, dir: &std::path::Path, config: &std::path::Path) -> Value {
    let out = crate::run(
        ["eval", "--json", "--config"]
            .iter()
            .map(std::ffi::OsStr::new)
            .chain([config.as_os_str(), flag.as_ref(), dir.as_os_str()]),
    );
    assert!(out.status.success(), "{flag}: {}", crate::stderr(&out));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn eval_of_the_annotations_synth_writes_gives_the_figures_of_eval_of_its_scenes() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    crate::synth_small_set(&set, 31);
    let config = dir.path().join("defaults.toml");
    std::fs::write(&config, "").unwrap();
    let scenes = eval_json("--scenes", &set, &config);
    let annotations = eval_json("--annotations", &set, &config);
    assert_eq!(annotations["schema"], "fibregrasp.eval/1");
    assert_eq!(annotations["scenes"], 3);
    assert!(
        scenes["expected_objects"].as_u64().unwrap() >= 10,
        "{scenes}"
    );
    // Tables 2 and 6, the overlap detection, the grasp points, the rotation
    // study and the cases: everything but what an annotation cannot hold
    // (the curl, measured on the person's polyline).
    for key in [
        "expected_objects",
        "detection",
        "overlap",
        "graspability",
        "grasp_points_um",
        "multi_fibre_graspable",
        "rotation",
        "spurious_graspable",
    ] {
        assert!(scenes.get(key).is_some(), "no {key} in {scenes}");
        assert_eq!(scenes[key], annotations[key], "{key}");
    }
    let kinds = |v: &Value| -> Vec<(String, String)> {
        v["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c["scene"].to_string(), c["kind"].to_string()))
            .collect()
    };
    assert_eq!(kinds(&scenes), kinds(&annotations));
}

#[test]
fn eval_names_the_annotation_file_and_field_that_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    crate::synth_small_set(&set, 31);
    let path = set.join("scene_0001.annotation.json");
    let mut a: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    a["width"] = Value::from(999);
    std::fs::write(&path, a.to_string()).unwrap();
    let out = crate::run(
        ["eval", "--no-rotation", "--annotations"]
            .iter()
            .map(std::ffi::OsStr::new)
            .chain([set.as_os_str()]),
    );
    let err = crate::stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(
            "scene_0001.annotation.json: width, height: the annotation is of a 999×800 image"
        ),
        "{err}"
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = crate::run(
        ["eval", "--annotations"]
            .iter()
            .map(std::ffi::OsStr::new)
            .chain([empty.as_os_str()]),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(
        crate::stderr(&out).contains("no *.annotation.json files"),
        "{}",
        crate::stderr(&out)
    );
}

#[test]
fn suggestions_nobody_confirmed_are_not_scored_as_the_persons_judgement() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    crate::synth_small_set(&set, 31);
    let config = dir.path().join("defaults.toml");
    std::fs::write(&config, "").unwrap();
    let all = eval_json("--annotations", &set, &config);
    // One image's fibres left as unconfirmed suggestions.
    let path = set.join("scene_0001.annotation.json");
    let mut a: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let marked = a["fibres"].as_array().unwrap().len();
    assert!(marked > 0);
    for f in a["fibres"].as_array_mut().unwrap() {
        f["confirmed"] = Value::Bool(false);
    }
    std::fs::write(&path, a.to_string()).unwrap();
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
    let err = crate::stderr(&out);
    assert!(
        err.contains("scene_0001.annotation.json") && err.contains("not yet confirmed"),
        "{err}"
    );
    let fewer: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(fewer["scenes"], all["scenes"]);
    assert!(
        fewer["fibres"].as_u64().unwrap() + marked as u64 == all["fibres"].as_u64().unwrap(),
        "{} + {marked} != {}",
        fewer["fibres"],
        all["fibres"]
    );
}
