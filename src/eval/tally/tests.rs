//! Tests of the tally (`tally.rs`): the cases and counts of matched scenes.

use image::GrayImage;

use super::*;
use crate::analysis::analyze;
use crate::analysis::params::AnalysisParams;
use crate::contract::{FibreObject, Grasp};
use crate::eval::{Report, Strictness};
use crate::synth::{render_layout, FibreKind, FibreShape, Layout, SceneSpec};

fn spec() -> SceneSpec {
    SceneSpec {
        width: 800,
        height: 600,
        ring: false,
        ..SceneSpec::default()
    }
}

/// The truth of hand-placed straight fibres, 3 px wide.
fn truth_of(lines: &[([f64; 2], [f64; 2])]) -> GroundTruth {
    let kinds: Vec<_> = lines
        .iter()
        .map(|&(a, b)| (FibreKind::Straight, a, b))
        .collect();
    truth_of_kinds(&kinds)
}

/// The same, each fibre of its kind.
fn truth_of_kinds(lines: &[(FibreKind, [f64; 2], [f64; 2])]) -> GroundTruth {
    let s = spec();
    let mut l = Layout::empty(&s);
    for &(kind, a, b) in lines {
        l.fibres.push(FibreShape::along(kind, &[a, b], 3.0, 150.0));
    }
    render_layout(&s, &l, 0, 0).truth
}

/// An object whose skeleton runs along the given points of centrelines.
fn object(id: u32, pts: &[[f64; 2]], status: Status, grasp: Option<Grasp>) -> FibreObject {
    let mut sk: Vec<[u32; 2]> = pts
        .iter()
        .map(|p| [p[0].round() as u32, p[1].round() as u32])
        .collect();
    sk.dedup();
    let single = status.is_single_fibre();
    let length = crate::analysis::polyline::Polyline::new(pts.to_vec()).length() * 11.0;
    FibreObject {
        id,
        status,
        bbox_px: [0, 0, 1, 1],
        area_px: 1,
        skeleton_px: sk,
        length_um: single.then_some(length),
        curl: single.then_some(0.0),
        clearance_um: None,
        width_um: None,
        grasp,
        morphology: None,
        reason: None,
        track_id: None,
        stable_frames: None,
    }
}

fn result(objects: Vec<FibreObject>) -> AnalysisResult {
    let mut r = analyze(&GrayImage::new(8, 8), &AnalysisParams::default());
    r.width = 800;
    r.height = 600;
    r.objects = objects;
    r
}

const LONE: ([f64; 2], [f64; 2]) = ([100.0, 300.0], [350.0, 300.0]);

#[test]
fn a_perfect_result_scores_perfectly() {
    let t = truth_of(&[LONE]);
    let f = &t.fibres[0];
    assert_eq!(f.oracle.status, Some(Status::Graspable));
    let r = result(vec![object(
        0,
        &f.centreline_px,
        Status::Graspable,
        f.oracle.grasp.clone(),
    )]);
    let tally = tally_scene("s", &t, &r);
    let rep = Report::new(tally, Strictness::Targets);
    assert_eq!(rep.expected_objects, 1);
    assert_eq!(rep.detection.not_detected, 0);
    assert_eq!(rep.detection.cut, 0);
    assert_eq!(rep.graspability.confusion.tp, 1);
    assert_eq!(rep.grasp_points_um.n, 2);
    assert!(rep.grasp_points_um.mean < 1e-9);
    assert!(rep.length_error_pct.median_abs < 1e-9);
    assert!(rep.cases.is_empty(), "{:?}", rep.cases);
}

#[test]
fn a_missed_fine_counts_as_not_detected_but_not_as_a_missed_long_fibre() {
    // A fine 250 µm long across the middle of a long fibre: one blob,
    // overlapping. The object's skeleton runs along the long fibre only.
    let t = truth_of_kinds(&[
        (FibreKind::Straight, LONE.0, LONE.1),
        (FibreKind::Fine, [225.0, 288.0], [225.0, 311.0]),
    ]);
    assert!(t.fibres.iter().all(|f| f.oracle.object));
    let long = &t.fibres[0];
    let r = result(vec![object(
        0,
        &long.centreline_px,
        Status::Overlapping,
        None,
    )]);
    let rep = Report::new(tally_scene("s", &t, &r), Strictness::Targets);
    assert_eq!(rep.expected_objects, 2);
    assert_eq!(rep.detection.not_detected, 1);
    assert_eq!(rep.detection.not_detected_pct, 50.0);
    assert_eq!(rep.detection.not_detected_long_pct, 0.0);
}

#[test]
fn a_case_names_the_rule_that_decided_the_object() {
    let t = truth_of(&[LONE]);
    let f = &t.fibres[0];
    let mut o = object(0, &f.centreline_px, Status::TooClose, None);
    let why = crate::contract::Reason::new(
        Rule::ClearanceUnderDMin,
        "clearance 300 µm from the skeleton to trash is less than d_min_um = 500 µm".into(),
        Some(300.0),
        Some(500.0),
        vec![[200.0, 300.0], [200.0, 273.0]],
    );
    o.status = why.rule.status();
    o.reason = Some(why);
    let rep = Report::new(tally_scene("s", &t, &result(vec![o])), Strictness::Targets);
    let c = rep
        .cases
        .iter()
        .find(|c| c.kind == CaseKind::GraspableMissed)
        .expect("a missed graspable fibre");
    assert_eq!(c.rule, Some(Rule::ClearanceUnderDMin));
    let json = serde_json::to_value(c).unwrap();
    assert_eq!(json["rule"], "clearance_under_d_min");
    // An object with no reason (older documents) has none.
    let r = result(vec![object(0, &f.centreline_px, Status::TooClose, None)]);
    let rep = Report::new(tally_scene("s", &t, &r), Strictness::Targets);
    assert!(rep.cases.iter().all(|c| c.rule.is_none()));
}

#[test]
fn no_objects_means_missed_and_a_false_negative() {
    let t = truth_of(&[LONE]);
    let rep = Report::new(tally_scene("s", &t, &result(vec![])), Strictness::Targets);
    assert_eq!(rep.detection.not_detected, 1);
    assert_eq!(rep.detection.not_detected_pct, 100.0);
    assert_eq!(rep.detection.not_detected_long_pct, 100.0);
    assert_eq!(rep.graspability.confusion.fn_, 1);
    assert_eq!(rep.cases[0].kind, CaseKind::Missed);
    assert!(!rep.all_met());
}

#[test]
fn the_ring_row_has_the_circle_errors_and_misses_a_ring_not_found() {
    let mut t = truth_of(&[LONE]);
    t.ring = Some(crate::synth::RingTruth {
        center_px: [400.0, 300.0],
        inner_radius_px: 250.0,
        outer_radius_px: 280.0,
    });
    let mut r = result(vec![]);
    r.ring = Some(crate::contract::Ring {
        center_px: [400.3, 299.6],
        inner_radius_px: 249.8,
    });
    let mut tally = tally_scene("a", &t, &r);
    r.ring.as_mut().unwrap().center_px = [400.0, 300.1];
    r.ring.as_mut().unwrap().inner_radius_px = 250.4;
    tally.merge(tally_scene("b", &t, &r));
    let rep = Report::new(tally.clone(), Strictness::Targets);
    assert_eq!((rep.ring.scenes, rep.ring.missed), (2, 0));
    assert!((rep.ring.center_err_max_px - 0.5).abs() < 1e-9);
    assert!((rep.ring.center_err_mean_px - 0.3).abs() < 1e-9);
    assert!((rep.ring.radius_err_max_px - 0.4).abs() < 1e-9);
    assert!((rep.ring.radius_bias_px - 0.1).abs() < 1e-9);
    let row = |rep: &Report, name: &str| {
        rep.targets
            .iter()
            .find(|x| x.figure.starts_with(name))
            .cloned()
            .unwrap()
    };
    assert!(row(&rep, "ring: centre").met && row(&rep, "ring: inner radius").met);
    assert!(format!("{rep}").contains("centre error: max 0.500 px"));
    // A ring not found leaves the figures undefined, and the targets missed.
    r.ring = None;
    tally.merge(tally_scene("c", &t, &r));
    let rep = Report::new(tally, Strictness::Targets);
    assert_eq!((rep.ring.scenes, rep.ring.missed), (3, 1));
    assert!(!row(&rep, "ring: centre").met);
    // Without a ring in the truth there is no ring row.
    let rep = Report::new(
        tally_scene("d", &truth_of(&[LONE]), &r),
        Strictness::Targets,
    );
    assert!(rep.targets.iter().all(|x| !x.figure.starts_with("ring")));
}

#[test]
fn two_pieces_are_a_cut_and_a_lost_end_is_a_cut_in_the_tip() {
    let t = truth_of(&[LONE]);
    let c = &t.fibres[0].centreline_px;
    let n = c.len();
    // Split in the middle: a cut, not in the tip.
    let r = result(vec![
        object(0, &c[..n / 2 - 2], Status::TooShort, None),
        object(1, &c[n / 2 + 2..], Status::TooShort, None),
    ]);
    let m = &matching::match_scene(&t, &r).fibres[0];
    assert!(m.detected && m.cut && !m.cut_in_tip, "{m:?}");
    // The last 8% missing: cut in the tip.
    let keep = n - n * 8 / 100;
    let r = result(vec![object(0, &c[..keep], Status::Graspable, None)]);
    let m = &matching::match_scene(&t, &r).fibres[0];
    assert!(m.cut && m.cut_in_tip, "{m:?}");
    // Only the last 2 px missing (the skeleton stopping short): no cut.
    let r = result(vec![object(0, &c[..n - 2], Status::Graspable, None)]);
    assert!(!matching::match_scene(&t, &r).fibres[0].cut);
    // A third only: not detected.
    let r = result(vec![object(0, &c[..n / 3], Status::Graspable, None)]);
    assert!(!matching::match_scene(&t, &r).fibres[0].detected);
}

#[test]
fn one_object_over_two_apart_fibres_is_fused_and_dangerous_if_graspable() {
    // Two parallel fibres 40 px apart: separate blobs.
    let t = truth_of(&[LONE, ([100.0, 340.0], [350.0, 340.0])]);
    assert_ne!(t.fibres[0].blob, t.fibres[1].blob);
    let mut pts = t.fibres[0].centreline_px.clone();
    pts.extend(t.fibres[1].centreline_px.iter().rev());
    let r = result(vec![object(
        0,
        &pts,
        Status::Graspable,
        t.fibres[0].oracle.grasp.clone(),
    )]);
    let rep = Report::new(tally_scene("s", &t, &r), Strictness::Targets);
    assert_eq!(rep.detection.fused, 2);
    assert_eq!(rep.multi_fibre_graspable, 1);
    // Both too close in truth: one false positive (the owner), one true negative.
    assert_eq!(rep.graspability.confusion.fp, 1);
    assert_eq!(rep.graspability.confusion.tn, 1);
}

/// Two parallel fibres 3 px wide whose edges are `gap` px apart, laid
/// as a near-touching pair.
fn near_pair(gap: f64) -> GroundTruth {
    let s = spec();
    let mut l = Layout::empty(&s);
    for y in [300.0, 303.0 + gap] {
        l.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[100.0, y], [350.0, y]],
            3.0,
            150.0,
        ));
    }
    l.near_touching.push([0, 1]);
    render_layout(&s, &l, 0, 0).truth
}

/// One object whose skeleton runs along both fibres of `t`.
fn merged(t: &GroundTruth, status: Status, grasp: Option<Grasp>) -> AnalysisResult {
    let mut pts = t.fibres[0].centreline_px.clone();
    pts.extend(t.fibres[1].centreline_px.iter().rev());
    result(vec![object(0, &pts, status, grasp)])
}

#[test]
fn a_near_touching_pair_below_1_5_px_may_stay_one_object_but_never_a_graspable_one() {
    let t = near_pair(1.0);
    assert_ne!(t.fibres[0].blob, t.fibres[1].blob);
    assert_eq!(t.fibres[0].oracle.status, Some(Status::TooClose));
    // One object, called overlapping: neither fused nor a false overlap.
    let rep = Report::new(
        tally_scene("s", &t, &merged(&t, Status::Overlapping, None)),
        Strictness::Targets,
    );
    assert_eq!(rep.detection.fused, 0);
    assert_eq!(rep.overlap.confusion.fp + rep.overlap.confusion.tn, 0);
    assert_eq!(rep.graspability.confusion.tn, 2);
    assert_eq!(rep.multi_fibre_graspable, 0);
    // Called graspable: made of two fibres, and a false positive.
    let g = t.fibres[0].oracle.grasp.clone();
    let rep = Report::new(
        tally_scene("s", &t, &merged(&t, Status::Graspable, g)),
        Strictness::Targets,
    );
    assert_eq!(rep.detection.fused, 0);
    assert_eq!(rep.multi_fibre_graspable, 1);
    assert_eq!(rep.graspability.confusion.fp, 1);
    assert!(!rep.all_met());
}

#[test]
fn a_near_touching_pair_from_1_5_px_on_merged_into_one_object_is_fused() {
    let t = near_pair(2.0);
    let rep = Report::new(
        tally_scene("s", &t, &merged(&t, Status::Overlapping, None)),
        Strictness::Targets,
    );
    assert_eq!(rep.detection.fused, 2);
    assert_eq!(rep.overlap.confusion.fp, 2);
    // Seen apart, the close pair is neither fused nor merged.
    let t = near_pair(1.0);
    let apart = result(vec![
        object(0, &t.fibres[0].centreline_px, Status::TooClose, None),
        object(1, &t.fibres[1].centreline_px, Status::TooClose, None),
    ]);
    let sm = matching::match_scene(&t, &apart);
    assert!(sm
        .fibres
        .iter()
        .all(|m| m.merged_with.is_empty() && m.fused_with.is_empty()));
    let rep = Report::new(tally_scene("s", &t, &apart), Strictness::Targets);
    assert_eq!(rep.overlap.confusion.tn, 2);
}

#[test]
fn overlap_detection_counts_crossing_fibres() {
    let t = truth_of(&[LONE, ([220.0, 200.0], [230.0, 420.0])]);
    assert_eq!(t.fibres[0].oracle.status, Some(Status::Overlapping));
    let mut pts = t.fibres[0].centreline_px.clone();
    pts.extend(t.fibres[1].centreline_px.iter());
    let said = result(vec![object(0, &pts, Status::Overlapping, None)]);
    let rep = Report::new(tally_scene("s", &t, &said), Strictness::Targets);
    assert_eq!(rep.overlap.confusion.tp, 2);
    let missed = result(vec![object(0, &pts, Status::NoGraspPoints, None)]);
    let rep = Report::new(tally_scene("s", &t, &missed), Strictness::Targets);
    assert_eq!(rep.overlap.confusion.fn_, 2);
    assert_eq!(rep.overlap.sensitivity, Some(0.0));
}

#[test]
fn rotation_confidence_and_distances() {
    let t = truth_of(&[LONE]);
    let f = &t.fibres[0];
    let g = f.oracle.grasp.clone().unwrap();
    let mut shifted = g.clone();
    shifted.points_px[0][0] += 1.0;
    let ok = result(vec![object(
        0,
        &f.centreline_px,
        Status::Graspable,
        Some(g),
    )]);
    let moved = result(vec![object(
        0,
        &f.centreline_px,
        Status::Graspable,
        Some(shifted),
    )]);
    let no = result(vec![object(
        0,
        &f.centreline_px,
        Status::NoGraspPoints,
        None,
    )]);
    let (rt, cases) = tally_rotation("s", &t, &[ok.clone(), moved, no, ok]);
    assert_eq!(rt.histogram, [0, 0, 1, 0]);
    assert_eq!(cases.len(), 1);
    // Three graspable orientations: three pairs, two distances each;
    // the moved point is 1 px = 11 µm off in two of the pairs.
    assert_eq!(rt.dist_um.len(), 6);
    let total: f64 = rt.dist_um.iter().sum();
    assert!((total - 22.0).abs() < 1e-9, "{:?}", rt.dist_um);
}
