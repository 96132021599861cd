//! Every object says why: one drawn scene per rule code, each checked for
//! the code, the evidence in `where_px` (within 2 px of where the scene puts
//! it) and the message naming the parameter's config key.

use image::GrayImage;

use crate::analysis::params::AnalysisParams;
use crate::analysis::*;
use crate::contract::{FibreObject, Neighbour, NeighbourKind, NoteRule, Reason, Rule, Status};
use crate::geom::dist;
use crate::synth::draw::{arc, draw_fibre, draw_ring};

const UM: f64 = 11.0;

fn dark(w: u32, h: u32) -> GrayImage {
    GrayImage::from_pixel(w, h, image::Luma([12]))
}

/// The point `t` px along, and `off` px to the left of, the straight line
/// from (100.3, 150.2) at 12°.
fn along(t: f64, off: f64) -> [f64; 2] {
    let (start, dir) = ([100.3, 150.2], 12f64.to_radians());
    let (c, s) = (dir.cos(), dir.sin());
    [start[0] + t * c - off * s, start[1] + t * s + off * c]
}

/// The scene's only object and its reason, which must have `rule` and a
/// message naming `key`.
fn only(img: &GrayImage, p: &AnalysisParams, rule: Rule, key: &str) -> (FibreObject, Reason) {
    let r = analyze(img, p);
    let got: Vec<_> = r
        .objects
        .iter()
        .map(|o| (o.status, o.reason.as_ref().map(|x| x.rule)))
        .collect();
    assert_eq!(r.objects.len(), 1, "{got:?}");
    let o = r.objects[0].clone();
    let why = o.reason.clone().expect("a reason");
    assert_eq!(why.rule, rule, "{}", why.message);
    assert_eq!(o.status, rule.status());
    assert!(why.message.contains(key), "{key} missing: {}", why.message);
    (o, why)
}

/// Whether some point of `pts` lies within 2 px of `q`.
fn has_near(pts: &[[f64; 2]], q: [f64; 2]) -> bool {
    pts.iter().any(|&p| dist(p, q) <= 2.0)
}

/// The distance from `q` to the segment a–b.
fn to_segment(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    dist(q, [a[0] + t * dx, a[1] + t * dy])
}

#[test]
fn a_cluster_is_too_long_between_its_feret_ends() {
    let (a, b) = ([50.3, 100.2], [460.3, 130.2]);
    let mut img = dark(520, 240);
    draw_fibre(&mut img, &[a, b], 4.0, 200);
    let p = AnalysisParams::default();
    let (_, why) = only(&img, &p, Rule::FeretOverLMax, "l_max_um = 4000 µm");
    assert_eq!(why.limit, Some(4000.0));
    let v = why.value.unwrap();
    assert!((v / UM - dist(a, b)).abs() < 5.0, "{v}");
    assert!(
        has_near(&why.where_px, a) && has_near(&why.where_px, b),
        "{:?}",
        why.where_px
    );
}

#[test]
fn a_crossing_shows_its_branch_point() {
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[[100.3, 150.2], [300.3, 150.2]], 4.0, 200);
    draw_fibre(&mut img, &[[200.1, 60.4], [200.1, 240.4]], 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::BranchPoint,
        "lambda_um",
    );
    // One crossing, one junction.
    assert_eq!(why.where_px.len(), 1, "{why:?}");
    assert!(
        dist(why.where_px[0], [200.1, 150.2]) <= 2.0,
        "{:?}",
        why.where_px
    );
    assert!(
        why.message.contains("keeps 1 branch point "),
        "{}",
        why.message
    );
}

#[test]
fn a_loop_is_a_closed_loop() {
    let mut img = dark(300, 300);
    draw_fibre(&mut img, &arc([150.0, 90.0], 0.0, 360.0, 377.0), 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::ClosedLoop,
        "closing_radius_um",
    );
    assert!(why.where_px.is_empty());
}

#[test]
fn a_pair_along_part_of_a_fibre_is_double_width_there() {
    // A fibre 250 px long; a second one touches it along 100..180 px.
    let mut img = dark(500, 300);
    draw_fibre(&mut img, &[along(0.0, 0.0), along(250.0, 0.0)], 4.0, 200);
    draw_fibre(&mut img, &[along(100.0, 4.0), along(180.0, 4.0)], 4.0, 200);
    let (o, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::DoubleWidth,
        "double_width_ratio",
    );
    assert!(o.length_um.is_none());
    assert!(
        why.value.unwrap() >= 1.5 && why.limit == Some(1.5),
        "{why:?}"
    );
    // The union's middle runs 2 px off the fibre's axis along the pair.
    assert!(
        has_near(&why.where_px, along(100.0, 2.0)) && has_near(&why.where_px, along(180.0, 2.0)),
        "{:?} vs {:?}",
        why.where_px,
        [along(100.0, 2.0), along(180.0, 2.0)]
    );
}

#[test]
fn one_fibre_going_on_alone_from_a_pair_is_narrow_there() {
    // The pair covers 0..190 px of 250: the object's median is the pair's.
    let mut img = dark(500, 300);
    // 3 px each, 6 px (66 µm) together: within fibre_width_max_um.
    draw_fibre(&mut img, &[along(0.0, 0.0), along(250.0, 0.0)], 3.0, 200);
    draw_fibre(&mut img, &[along(0.0, 3.0), along(190.0, 3.0)], 3.0, 200);
    // Without the valley division, which would part the two.
    let p = AnalysisParams {
        valley_depth: 0.0,
        ..AnalysisParams::default()
    };
    let (_, why) = only(&img, &p, Rule::NarrowWidth, "double_width_ratio");
    assert!(why.value.unwrap() <= 1.0 / 1.5, "{why:?}");
    assert!(
        has_near(&why.where_px, along(190.0, 0.0)),
        "{:?} vs {:?}",
        why.where_px,
        along(190.0, 0.0)
    );
}

#[test]
fn a_pair_along_half_a_fibre_is_a_width_step_where_it_ends() {
    // As in `a_pair_side_by_side_along_half_the_object_is_overlapping`.
    let len = 250.0;
    let mut img = dark(500, 300);
    draw_fibre(&mut img, &[along(0.0, 0.0), along(len, 0.0)], 4.0, 200);
    draw_fibre(
        &mut img,
        &[along(0.0, 1.8), along(len / 2.0, 1.8)],
        4.0,
        200,
    );
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::WidthStep,
        "double_width_step_ratio = 1.4",
    );
    assert!(why.message.contains("double_width_step_um = 200 µm"));
    assert!(why.value.unwrap() >= 1.4, "{why:?}");
    assert!(
        has_near(&why.where_px, along(len / 2.0, 0.9)),
        "{:?} vs {:?}",
        why.where_px,
        along(len / 2.0, 0.9)
    );
}

#[test]
fn a_lone_hair_is_wider_than_the_configured_single_fibre() {
    // 9 px = 99 µm wide, uniformly, alone in its frame: too few single
    // fibres to measure one, so fibre_width_um = 35 µm is the reference,
    // and 2.3 times it (80.5 µm) the widest single fibre.
    let (a, b) = (along(0.0, 0.0), along(220.0, 0.0));
    let mut img = dark(500, 300);
    draw_fibre(&mut img, &[a, b], 9.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::WidthOverMax,
        "fibre_width_max_ratio = 2.3 times the single fibre's 35 µm",
    );
    let r = analyze(&img, &AnalysisParams::default());
    assert!(
        why.message.contains("fibre_width_um = 35 µm"),
        "{}",
        why.message
    );
    let v = why.value.unwrap();
    assert!((v - 99.0).abs() < 11.0, "{v}");
    assert!((why.limit.unwrap() - 80.5).abs() < 0.01, "{why:?}");
    let used = r.width_reference.unwrap();
    assert!(
        !used.reference_measured && used.reference_fibres == 0,
        "{used:?}"
    );
    assert_eq!(why.where_px.len(), 2);
    for q in &why.where_px {
        assert!(to_segment(*q, a, b) <= 2.0, "{q:?}");
    }
    // The stretch is most of the fibre.
    assert!(dist(why.where_px[0], why.where_px[1]) > 110.0, "{why:?}");
    // The single fibre configured as wide as hair: graspable.
    let hair = AnalysisParams {
        fibre_width_um: 100.0,
        ..AnalysisParams::default()
    };
    only(&img, &hair, Rule::Graspable, "alpha_min_deg");
    // The hard cap fires whatever the reference.
    let capped = AnalysisParams {
        fibre_width_um: 100.0,
        fibre_width_max_um: 80.0,
        ..AnalysisParams::default()
    };
    let (_, why) = only(
        &img,
        &capped,
        Rule::WidthOverMax,
        "the hard cap fibre_width_max_um = 80 µm",
    );
    assert_eq!(why.limit, Some(80.0));
}

#[test]
fn hair_among_hairs_is_a_single_fibre_and_says_what_it_was_held_against() {
    // Three hairs 9 px (99 µm) wide, far apart: the frame's own single
    // fibre is about 99 µm wide, and none of them is too wide.
    let mut img = dark(700, 600);
    for y in [60.0, 280.0, 500.0] {
        draw_fibre(&mut img, &[[100.3, y + 0.2], [330.3, y + 0.2]], 9.0, 200);
    }
    let r = analyze(&img, &AnalysisParams::default());
    assert_eq!(r.objects.len(), 3);
    for o in &r.objects {
        assert_eq!(o.status, Status::Graspable, "{:?}", o.reason);
    }
    let used = r.width_reference.unwrap();
    assert!(
        used.reference_measured && used.reference_fibres == 3,
        "{used:?}"
    );
    assert!((used.reference_width_um - 99.0).abs() < 11.0, "{used:?}");
    assert!(used.blur_measured, "{used:?}");
}

#[test]
fn too_close_names_the_neighbour_object_and_the_nearest_pixels() {
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[[60.3, 100.2], [280.3, 100.2]], 4.0, 200);
    draw_fibre(&mut img, &[[60.3, 125.2], [280.3, 125.2]], 4.0, 200);
    let r = analyze(&img, &AnalysisParams::default());
    assert_eq!(r.objects.len(), 2);
    for (o, other_y) in r.objects.iter().zip([125.2, 100.2]) {
        let why = o.reason.as_ref().unwrap();
        assert_eq!(why.rule, Rule::ClearanceUnderDMin);
        assert_eq!(o.status, Status::TooClose);
        let other = 1 - o.id;
        assert_eq!(why.neighbour, Some(Neighbour::Object(other)));
        assert!(
            why.message.contains(&format!("object {other}"))
                && why.message.contains("d_min_um = 500 µm"),
            "{}",
            why.message
        );
        let [from, to] = [why.where_px[0], why.where_px[1]];
        let own_y = if other_y > 110.0 { 100.2 } else { 125.2 };
        assert!((from[1] - own_y).abs() <= 2.0, "{from:?}");
        // The neighbour's edge, 2 px off its axis towards this fibre.
        let edge = if other_y > own_y {
            other_y - 2.0
        } else {
            other_y + 2.0
        };
        assert!((to[1] - edge).abs() <= 2.0, "{to:?}");
        let clear = o.clearance_um.unwrap();
        assert!((dist(from, to) * UM - clear).abs() < 1e-6);
        assert_eq!(why.value, Some(clear));
    }
}

#[test]
fn too_close_to_the_ring_names_the_ring() {
    let (w, h) = (1700u32, 1600u32);
    let mut img = dark(w, h);
    let (c, ri) = ([850.4, 800.7], 727.0);
    draw_ring(&mut img, c, ri, ri + 60.0, 180);
    // A fibre 30 px inside the ring's inner border at its top.
    let y = c[1] - ri + 30.0;
    draw_fibre(&mut img, &[[750.0, y], [950.0, y]], 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::ClearanceUnderDMin,
        "the ring",
    );
    assert_eq!(why.neighbour, Some(Neighbour::Other(NeighbourKind::Ring)));
    let to = why.where_px[1];
    assert!((dist(to, c) - ri).abs() <= 2.0, "{to:?}");
}

#[test]
fn too_close_to_trash_names_trash() {
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[[60.3, 100.2], [280.3, 100.2]], 4.0, 200);
    // A speck 20 px below the fibre's middle.
    draw_fibre(&mut img, &[[170.0, 122.0], [173.0, 122.0]], 3.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::ClearanceUnderDMin,
        "trash",
    );
    assert_eq!(why.neighbour, Some(Neighbour::Other(NeighbourKind::Trash)));
    assert!(
        has_near(&why.where_px[1..], [171.5, 121.0]),
        "{:?}",
        why.where_px
    );
    assert!(
        (why.where_px[0][1] - 100.2).abs() <= 2.0,
        "{:?}",
        why.where_px
    );
}

#[test]
fn a_short_fibre_says_its_length_against_the_minimum() {
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &arc([100.0, 150.0], 30.0, 0.0, 130.0), 4.0, 200);
    let (o, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::LengthUnderMinimum,
        "grasp_l_min_um + 2·e_min_um = 1750 µm",
    );
    assert_eq!(why.limit, Some(1750.0));
    assert_eq!(why.value, o.length_um);
    assert!(why.where_px.is_empty());
}

#[test]
fn a_hairpin_has_no_straight_jaw_sections() {
    let pts = arc([150.0, 100.0], 0.0, 300.0, 300.0);
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &pts, 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::AngleUnderAlphaMin,
        "alpha_min_deg = 145°",
    );
    assert!(
        why.value.unwrap() < 145.0 && why.limit == Some(145.0),
        "{why:?}"
    );
    // The closest pair lies on the fibre.
    assert_eq!(why.where_px.len(), 2);
    for q in &why.where_px {
        assert!(pts.iter().any(|p| dist(*p, *q) <= 2.0), "{q:?}");
    }
}

#[test]
fn endings_folded_back_over_the_grasp_points() {
    // A straight 200 px with both ends turned back by 90 px, 12 px apart.
    let mut pts: Vec<[f64; 2]> = vec![[190.0, 212.0], [100.0, 212.0]];
    let u = |cx: f64, from: f64, to: f64| -> Vec<[f64; 2]> {
        (0..=12)
            .map(|k| {
                let t = (from + (to - from) * k as f64 / 12.0).to_radians();
                [cx + 6.0 * t.cos(), 206.0 + 6.0 * t.sin()]
            })
            .collect()
    };
    pts.extend(u(100.0, 90.0, 270.0));
    pts.push([300.0, 200.0]);
    pts.extend(u(300.0, -90.0, 90.0));
    pts.push([210.0, 212.0]);
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &pts, 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::EndingFoldedBack,
        "90°",
    );
    assert!(why.value.unwrap() <= 90.0, "{why:?}");
    assert!(why.message.contains("alpha_min_deg"));
    for q in &why.where_px {
        assert!(
            pts.windows(2).any(|s| to_segment(*q, s[0], s[1]) <= 2.0),
            "{q:?}"
        );
    }
}

#[test]
fn hooks_longer_than_e_max_leave_no_grasp_points() {
    // ⊔: 140 px up at either end of 180 px, round corners of 10 px.
    let mut pts: Vec<[f64; 2]> = vec![[100.0, 50.0], [100.0, 190.0]];
    let corner = |c: [f64; 2], from: f64, to: f64| -> Vec<[f64; 2]> {
        (1..=8)
            .map(|k| {
                let t = (from + (to - from) * k as f64 / 8.0).to_radians();
                [c[0] + 10.0 * t.cos(), c[1] + 10.0 * t.sin()]
            })
            .collect()
    };
    pts.extend(corner([110.0, 190.0], 180.0, 90.0));
    pts.push([290.0, 200.0]);
    pts.extend(corner([290.0, 190.0], 90.0, 0.0));
    pts.push([300.0, 50.0]);
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &pts, 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::EndingOverEMax,
        "e_max_um = 1500 µm",
    );
    assert!(why.value.unwrap() > 1500.0, "{why:?}");
    // The closest pair sits on the straight bottom, past the corners.
    for q in &why.where_px {
        assert!(
            (q[1] - 200.0).abs() <= 2.0 && (110.0..=290.0).contains(&q[0]),
            "{q:?}"
        );
    }
}

#[test]
fn a_graspable_fibre_gives_its_smallest_margin() {
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[[80.3, 150.2], [300.3, 160.2]], 4.0, 200);
    let (o, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::Graspable,
        "alpha_min_deg = 145°",
    );
    let g = o.grasp.unwrap();
    assert_eq!(why.where_px, g.points_px.to_vec());
    assert!(why.message.contains("Condition I:"), "{}", why.message);
    let v = why.value.unwrap();
    assert!(
        (175.0..=180.0).contains(&v) && why.limit == Some(145.0),
        "{why:?}"
    );
}

#[test]
fn a_bridged_tip_that_spared_too_close_is_noted() {
    // As in `a_tip_cut_off_by_a_dim_stretch_is_still_the_fibres`.
    let at = |s: f64| along(s, 0.0);
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[at(0.0), at(150.0)], 4.0, 200);
    draw_fibre(&mut img, &[at(150.0), at(165.0)], 3.0, 40);
    draw_fibre(&mut img, &[at(165.0), at(200.0)], 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::Graspable,
        "alpha_min_deg",
    );
    assert_eq!(why.notes.len(), 1, "{why:?}");
    let n = &why.notes[0];
    assert_eq!(n.rule, NoteRule::TipBridged);
    assert!(n.message.contains("tip_bridge_um = 300 µm") && n.message.contains("d_min_um"));
    // The gap runs from the end of the main piece into the tip.
    assert!(n.where_px.len() == 2 && dist(n.where_px[0], n.where_px[1]) < 25.0);
    assert!(
        n.where_px
            .iter()
            .all(|&q| to_segment(q, at(140.0), at(172.0)) <= 2.0),
        "{:?}",
        n.where_px
    );
}

#[test]
fn pieces_joined_into_one_fibre_are_noted() {
    // As in `a_fibre_cut_into_pieces_shorter_than_l_min_is_still_one_fibre`.
    let at = |s: f64| along(s, 0.0);
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[at(0.0), at(70.0)], 4.0, 200);
    draw_fibre(&mut img, &[at(70.0), at(85.0)], 3.0, 40);
    draw_fibre(&mut img, &[at(85.0), at(120.0)], 4.0, 200);
    let (_, why) = only(
        &img,
        &AnalysisParams::default(),
        Rule::LengthUnderMinimum,
        "e_min_um",
    );
    assert_eq!(why.notes.len(), 1, "{why:?}");
    let n = &why.notes[0];
    assert_eq!(n.rule, NoteRule::CutPiecesJoined);
    assert!(n.message.starts_with("2 pieces") && n.message.contains("l_min_um = 1000 µm"));
    assert!(n
        .where_px
        .iter()
        .all(|&q| to_segment(q, at(60.0), at(95.0)) <= 2.0));
}
