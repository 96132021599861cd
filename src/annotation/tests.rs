//! The annotation format: what is refused (and how it is named), what is
//! kept, and the conversion from and to synthetic truth.

use std::path::Path;

use serde_json::{Map, Value};

use super::*;
use crate::contract::Status;
use crate::eval::tally_scene;
use crate::synth::{render, SceneSpec};

fn doc(fibres: &str) -> String {
    format!(
        r#"{{"schema": "fibregrasp.annotation/1", "image": "a.png", "width": 100,
            "height": 80, "complete": true, "fibres": [{fibres}]}}"#
    )
}

fn read_text(text: &str, size: Option<(u32, u32)>) -> Result<Annotation, AnnotationError> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.annotation.json");
    std::fs::write(&path, text).unwrap();
    read(&path, size)
}

#[test]
fn bad_annotations_are_refused_naming_the_file_and_the_field() {
    let fibre = |poly: &str, status: &str, grasp: &str| {
        format!(
            r#"{{"id": 0, "polyline_px": {poly}, "status": "{status}", "grasp_px": {grasp}, "group": null}}"#
        )
    };
    for (text, size, says) in [
        (
            doc(""),
            Some((101, 80)),
            "width, height: the annotation is of a 100×80 image, a.png is 101×80",
        ),
        (
            doc(&fibre("[[1, 1], [5, 5]]", "broken", "null")),
            None,
            "unknown status \"broken\"",
        ),
        (
            doc(&fibre("[[1, 1]]", "too_short", "null")),
            None,
            "fibres[0].polyline_px: 1 vertices",
        ),
        (
            doc(&fibre("[[1, 1], [5, 90]]", "too_short", "null")),
            None,
            "fibres[0].polyline_px[1]: [5, 90] is outside",
        ),
        (
            doc(&fibre("[[1, 1], [5, 5]]", "too_close", "[[1, 1], [5, 5]]")),
            None,
            "fibres[0].grasp_px: grasp points on a fibre that is too_close",
        ),
        (
            doc(&fibre("[[1, 1], [5, 5]]", "graspable", "[[1, 1], [-5, 5]]")),
            None,
            "fibres[0].grasp_px[1]",
        ),
        (
            doc(&fibre("[[1, 1], [5]]", "graspable", "null")),
            None,
            "expected an array of length 2 at line 2 column",
        ),
        (
            doc(&format!(
                "{}, {}",
                fibre("[[1, 1], [5, 5]]", "too_short", "null"),
                fibre("[[1, 1], [5, 5]]", "too_short", "null")
            )),
            None,
            "fibres[1].id: 0 is used twice",
        ),
        (
            doc("").replace("annotation/1", "annotation/2"),
            None,
            "schema: \"fibregrasp.annotation/2\"",
        ),
    ] {
        let e = read_text(&text, size).unwrap_err().to_string();
        assert!(
            e.contains("a.annotation.json: ") && e.contains(says),
            "{says:?} not in {e:?}"
        );
    }
    let e = read(Path::new("/nonexistent/x.annotation.json"), None).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/x.annotation.json: "),
        "{e}"
    );
}

#[test]
fn a_valid_annotation_is_read_and_unknown_fields_survive_a_rewrite() {
    let text = doc(
        r#"{"id": 3, "polyline_px": [[10, 10], [60, 12.5]], "status": "graspable",
            "grasp_px": [[20, 10.4], [50, 12]], "group": null, "note": "curly tip"},
           {"id": 4, "polyline_px": [[0, 79], [99, 0]], "status": "not_object",
            "grasp_px": null, "group": 2}"#,
    )
    .replace("\"complete\"", "\"tool\": {\"name\": \"x\"}, \"complete\"");
    let a = read_text(&text, Some((100, 80))).unwrap();
    assert_eq!(a.fibres[0].status, Judgement::Object(Status::Graspable));
    assert_eq!(a.fibres[1].status, Judgement::NotObject);
    assert_eq!(a.fibres[1].group, Some(2));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.annotation.json");
    write(&path, &a).unwrap();
    let back: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(back["tool"]["name"], "x");
    assert_eq!(back["fibres"][0]["note"], "curly tip");
    assert_eq!(back["fibres"][1]["status"], "not_object");
    assert_eq!(read(&path, Some((100, 80))).unwrap(), a);
    // Nothing but the file itself is left in the directory.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn the_annotation_of_an_image_is_beside_it_and_found_in_its_directory() {
    assert_eq!(
        path_for(Path::new("d/frame_0042.png")),
        Path::new("d/frame_0042.annotation.json")
    );
    let dir = tempfile::tempdir().unwrap();
    for f in ["b.annotation.json", "a.annotation.json", "a.json", "a.png"] {
        std::fs::write(dir.path().join(f), "").unwrap();
    }
    let names: Vec<String> = files(dir.path())
        .unwrap()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["a.annotation.json", "b.annotation.json"]);
}

#[test]
fn a_resampled_polyline_has_a_vertex_at_least_every_pixel_and_keeps_its_own() {
    let a = Annotation {
        schema: ANNOTATION_SCHEMA.into(),
        image: "a.png".into(),
        width: 100,
        height: 100,
        um_per_px: Some(10.0),
        annotator: None,
        complete: true,
        fibres: vec![AnnotatedFibre {
            id: 0,
            polyline_px: vec![[10.0, 10.0], [40.0, 50.0], [40.0, 52.5]],
            status: Judgement::Object(Status::Graspable),
            grasp_px: Some([[13.0, 14.0], [40.0, 51.0]]),
            group: None,
            fine: None,
            confirmed: None,
            extra: Map::new(),
        }],
        extra: Map::new(),
    };
    let t = to_truth(&a, &crate::analysis::params::AnalysisParams::default());
    let f = &t.fibres[0];
    assert!(f
        .centreline_px
        .windows(2)
        .all(|w| crate::geom::dist(w[0], w[1]) <= 1.0 + 1e-9));
    assert_eq!(
        f.centreline_px.len(),
        50 + 3 + 1,
        "the short last segment kept"
    );
    for v in &a.fibres[0].polyline_px {
        assert!(f.centreline_px.contains(v), "{v:?}");
    }
    assert!((f.length_um - 525.0).abs() < 1e-9, "{}", f.length_um);
    assert!(f.is_fine(), "525 µm is a fine");
    let g = f.oracle.grasp.as_ref().unwrap();
    // 5 px along the first segment to (13, 14), to (40, 51): 50 − 5 + 1.
    assert!((g.span_um - 460.0).abs() < 1e-6, "{}", g.span_um);
}

/// Synthetic truth written as an annotation and read back scores the
/// analysis exactly as the truth itself.
#[test]
fn truth_as_an_annotation_scores_as_the_truth() {
    for (spec, seed) in [
        (
            SceneSpec {
                width: 1100,
                height: 900,
                ring: false,
                fibres_min: 6,
                fibres_max: 12,
                ..SceneSpec::default()
            },
            7,
        ),
        (
            SceneSpec {
                fibres_min: 15,
                fibres_max: 25,
                ..SceneSpec::default()
            },
            8,
        ),
    ] {
        let scene = render(&spec, seed);
        let truth = &scene.truth;
        let a = from_truth(truth, "scene.png");
        validate(&a, Some((truth.width, truth.height))).unwrap();
        let back = to_truth(&a, &truth.params);
        for (f, g) in truth.fibres.iter().zip(&back.fibres) {
            // Only what is inside the frame can be annotated.
            let (w, h) = (truth.width as f64 - 0.5, truth.height as f64 - 0.5);
            let inside: Vec<[f64; 2]> = f
                .centreline_px
                .iter()
                .copied()
                .filter(|p| p[0] >= -0.5 && p[1] >= -0.5 && p[0] <= w && p[1] <= h)
                .collect();
            assert_eq!(inside, g.centreline_px, "fibre {}", f.id);
            assert_eq!(
                f.is_fine(),
                g.is_fine(),
                "fibre {}: {} µm",
                f.id,
                f.length_um
            );
            if inside.len() == f.centreline_px.len() {
                assert!(
                    (f.length_um - g.length_um).abs() < 1e-6 * f.length_um,
                    "fibre {}",
                    f.id
                );
            }
            assert_eq!(
                (f.oracle.object, f.oracle.status),
                (g.oracle.object, g.oracle.status)
            );
            assert_eq!(
                f.oracle.grasp.as_ref().map(|x| x.points_px),
                g.oracle.grasp.as_ref().map(|x| x.points_px)
            );
            for (h, k) in truth.fibres.iter().zip(&back.fibres) {
                assert_eq!(
                    f.blob == h.blob,
                    g.blob == k.blob,
                    "fibres {} and {}",
                    f.id,
                    h.id
                );
            }
        }
        let result = crate::analysis::analyze(&scene.image, &truth.params);
        let (x, y) = (
            tally_scene("s", truth, &result),
            tally_scene("s", &back, &result),
        );
        assert!(x.expected > 3, "{}", x.expected);
        assert_eq!(
            (
                x.expected,
                x.not_detected,
                x.cut,
                x.cut_in_tip,
                x.fused,
                x.spurious_graspable
            ),
            (
                y.expected,
                y.not_detected,
                y.cut,
                y.cut_in_tip,
                y.fused,
                y.spurious_graspable
            )
        );
        assert_eq!((x.overlap, x.graspability), (y.overlap, y.graspability));
        assert_eq!(x.grasp_dist_um, y.grasp_dist_um);
    }
}

#[test]
fn x_png_and_x_tif_share_one_annotation_file_and_each_names_the_other() {
    let dir = tempfile::tempdir().unwrap();
    let (png, tif, y) = (
        dir.path().join("x.png"),
        dir.path().join("x.tif"),
        dir.path().join("y.png"),
    );
    let shared = shared_annotations(&[tif.clone(), y.clone(), png.clone()]);
    assert_eq!(
        shared.into_iter().collect::<Vec<_>>(),
        vec![(
            dir.path().join("x.annotation.json"),
            vec![png.clone(), tif.clone()]
        )]
    );
    let others = [png.clone(), tif.clone()];
    let why_png = shared_reason(&png, &others);
    assert!(
        why_png.contains("x.tif") && !why_png.contains("x.png"),
        "{why_png}"
    );
    assert!(why_png.contains("x.annotation.json"), "{why_png}");
    let why_tif = shared_reason(&tif, &others);
    assert!(
        why_tif.contains("x.png") && !why_tif.contains("x.tif"),
        "{why_tif}"
    );
}

#[test]
fn a_fifo_under_an_annotations_name_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.annotation.json");
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let e = read(&path, None).unwrap_err().to_string();
    assert!(e.ends_with("not a regular file (a FIFO)"), "{e}");
}

#[test]
fn polylines_beyond_the_bounds_of_the_image_are_refused_naming_the_fibre() {
    let b = Bounds::of(100, 80);
    let zigzag = |n: usize| -> String {
        let pts: Vec<String> = (0..n)
            .map(|k| format!("[{}, {}]", if k % 2 == 0 { 1 } else { 98 }, 1 + (k % 70)))
            .collect();
        format!("[{}]", pts.join(", "))
    };
    let fibre = |id: u32, poly: &str| {
        format!(
            r#"{{"id": {id}, "polyline_px": {poly}, "status": "too_short", "grasp_px": null, "group": null}}"#
        )
    };
    // Too many vertices (each segment short, so the count decides).
    let many: Vec<String> = (0..=b.fibre_vertices)
        .map(|k| format!("[{}, 1]", k % 2))
        .collect();
    let e = read_text(&doc(&fibre(41, &format!("[{}]", many.join(", ")))), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("fibres[0].polyline_px: fibre 41: 361 vertices; at most 360 for a 100×80 image"),
        "{e}"
    );
    // Too long: a few vertices zig-zagging across the frame.
    let e = read_text(&doc(&fibre(5, &zigzag(5))), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("fibre 5:") && e.contains("px long; at most 360 px"),
        "{e}"
    );
    // Every fibre within its bound, too many together.
    let fibres: Vec<String> = (0..40).map(|i| fibre(i, &zigzag(3))).collect();
    let e = read_text(&doc(&fibres.join(", ")), None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("polylines have") && e.contains("together for a 100×80 image"),
        "{e}"
    );
    // Within the bounds: read.
    read_text(&doc(&fibre(1, &zigzag(3))), None).unwrap();
}
