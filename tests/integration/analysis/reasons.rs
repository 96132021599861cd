//! Every object says why, on the scene generator's random scenes (crossings,
//! entangled pairs, fibres closer than d_min, fibres at the ring, fines and
//! trash): a reason whose rule belongs to the object's status, evidence
//! inside the image, a message naming a parameter of the result by its key,
//! and, for `too_close`, a neighbour that exists. And `analyze --explain`
//! shows the messages in the table.

use fibregrasp::analysis::analyze;
use fibregrasp::contract::{AnalysisResult, Neighbour, Rule, Status};
use fibregrasp::synth::{render, SceneSpec};
use proptest::prelude::*;

/// The reason invariants of one result.
fn check_reasons(r: &AnalysisResult) {
    let keys: Vec<&String> = r.params.as_object().expect("params").keys().collect();
    let (w, h) = (r.width as f64, r.height as f64);
    for o in &r.objects {
        let why = o.reason.as_ref().expect("every object has a reason");
        assert_eq!(why.rule.status(), o.status, "object {}: {why:?}", o.id);
        assert!(
            keys.iter().any(|k| why.message.contains(k.as_str())),
            "object {}: no parameter named in {:?}",
            o.id,
            why.message
        );
        for q in &why.where_px {
            assert!(
                q[0] > -2.0 && q[1] > -2.0 && q[0] < w + 2.0 && q[1] < h + 2.0,
                "object {}: evidence {q:?} outside the image",
                o.id
            );
        }
        match why.rule {
            Rule::ClearanceUnderDMin => {
                assert_eq!(why.where_px.len(), 2, "{why:?}");
                assert!(why.value.unwrap() < why.limit.unwrap());
                match why.neighbour.expect("a neighbour") {
                    Neighbour::Object(id) => {
                        assert!((id as usize) < r.objects.len() && id != o.id, "{why:?}")
                    }
                    Neighbour::Other(_) => {}
                }
            }
            Rule::Graspable => {
                let g = o.grasp.as_ref().expect("a grasp");
                assert_eq!(why.where_px, g.points_px.to_vec());
            }
            _ => assert!(why.neighbour.is_none(), "{why:?}"),
        }
        if o.status == Status::TooLong {
            assert!(why.value.unwrap() > why.limit.unwrap());
        }
    }
}

proptest! {
    #![proptest_config(crate::property_cases::config(12))]

    /// Random generated scenes: every object says why.
    #[test]
    fn every_object_of_a_generated_scene_has_a_reason_of_its_status(
        seed in any::<u64>(),
        ring in any::<bool>(),
    ) {
        let spec = SceneSpec {
            width: 900,
            height: 800,
            ring,
            ring_inner_diameter_um: 8_000.0,
            fibres_min: 4,
            fibres_max: 14,
            ..SceneSpec::default()
        };
        let scene = render(&spec, seed);
        let r = analyze(&scene.image, &spec.oracle_params());
        check_reasons(&r);
    }
}

#[test]
fn a_full_generated_frame_gives_every_status_a_reason() {
    // A few full frames, whose hard cases give most statuses.
    let spec = SceneSpec::default();
    let mut seen = std::collections::BTreeSet::new();
    for seed in 0..3 {
        let scene = render(&spec, seed);
        let r = analyze(&scene.image, &spec.oracle_params());
        check_reasons(&r);
        seen.extend(r.objects.iter().map(|o| o.reason.as_ref().unwrap().rule));
    }
    for s in [Status::Overlapping, Status::TooClose, Status::Graspable] {
        assert!(seen.iter().any(|r| r.status() == s), "{s}: {seen:?}");
    }
}

#[test]
fn analyze_explains_each_object_in_its_table() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = crate::dark_frame(500, 300);
    fibregrasp::synth::draw::draw_fibre(&mut img, &[[60.3, 100.2], [280.3, 100.2]], 4.0, 200);
    fibregrasp::synth::draw::draw_fibre(&mut img, &[[60.3, 125.2], [280.3, 125.2]], 4.0, 200);
    let path = crate::write_image(dir.path(), "pair.png", &img);
    let out = crate::run(["analyze".as_ref(), path.as_os_str()]);
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let t = crate::stdout(&out);
    let rows: Vec<&str> = t.lines().filter(|l| l.contains("too_close")).collect();
    assert_eq!(rows.len(), 2, "{t}");
    assert!(t.lines().any(|l| l.trim_end().ends_with("why")), "{t}");
    for row in &rows {
        assert!(row.trim_end().ends_with("clearance_under_d_min"), "{row}");
    }
    let out = crate::run(["analyze".as_ref(), path.as_os_str(), "--explain".as_ref()]);
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let t = crate::stdout(&out);
    for (row, other) in t.lines().filter(|l| l.contains("too_close")).zip([1, 0]) {
        assert!(
            row.contains(&format!("to object {other} is less than d_min_um = 500 µm")),
            "{row}"
        );
    }
}

#[test]
fn analyze_overlay_explain_draws_each_objects_evidence() {
    use fibregrasp::overlay::EVIDENCE_COLOUR;
    // Full generated frames, whose hard cases include fibres too close.
    let dir = tempfile::tempdir().unwrap();
    let spec = SceneSpec::default();
    let paths: Vec<_> = (0..3)
        .map(|seed| {
            crate::write_image(
                dir.path(),
                &format!("f{seed}.png"),
                &render(&spec, seed).image,
            )
        })
        .collect();
    let analyse = |out: &std::path::Path, explain: bool| {
        let mut args: Vec<std::ffi::OsString> = vec![
            "analyze".into(),
            "--json".into(),
            "--overlay".into(),
            out.into(),
        ];
        if explain {
            args.push("--explain".into());
        }
        args.extend(paths.iter().map(|p| p.clone().into_os_string()));
        let run = crate::run(&args);
        assert!(run.status.success(), "{}", crate::stderr(&run));
        crate::stdout(&run)
            .lines()
            .map(|l| serde_json::from_str::<AnalysisResult>(l).unwrap())
            .collect::<Vec<_>>()
    };
    let (plain, explained) = (dir.path().join("plain"), dir.path().join("explained"));
    let results = analyse(&explained, true);
    assert_eq!(analyse(&plain, false).len(), results.len());
    let mut checked = 0;
    for (i, r) in results.iter().enumerate() {
        let name = format!("f{i}.png");
        let pic = image::open(explained.join(&name)).unwrap().to_rgb8();
        let before = image::open(plain.join(&name)).unwrap().to_rgb8();
        // Without --explain, today's overlay: no evidence anywhere.
        assert!(
            before.pixels().all(|p| *p != EVIDENCE_COLOUR),
            "{name}: evidence without --explain"
        );
        let near = |q: [f64; 2]| {
            let (x, y) = (q[0].round() as i64, q[1].round() as i64);
            (y - 3..=y + 3).any(|yy| {
                (x - 3..=x + 3).any(|xx| {
                    xx >= 0
                        && yy >= 0
                        && (xx as u32) < pic.width()
                        && (yy as u32) < pic.height()
                        && pic[(xx as u32, yy as u32)] == EVIDENCE_COLOUR
                })
            })
        };
        for o in r.objects.iter().filter(|o| o.status == Status::TooClose) {
            let why = o.reason.as_ref().unwrap();
            let [from, to] = [why.where_px[0], why.where_px[1]];
            let mid = [(from[0] + to[0]) / 2.0, (from[1] + to[1]) / 2.0];
            // The line from the skeleton point to the neighbour's pixel (a
            // label drawn later may cover one of its points, never all).
            let seen = [from, mid, to].into_iter().filter(|&q| near(q)).count();
            assert!(seen >= 2, "{name}: object {} {why:?}: {seen} of 3", o.id);
            checked += 1;
        }
    }
    assert!(checked > 0, "no too_close object in the generated frames");
}
