//! The check against put-downs drawn by hand: A slid along itself past B,
//! A joined to what no object is made of, A across B in one blob.

use super::check::{check, PairVerdict};
use super::geometry;
use super::plan::{plan, Planned};
use crate::analysis::foreground::Foreground;
use crate::calibration::Calibration;
use crate::config::PairsParams;
use crate::contract::{AnalysisResult, FibreObject, Grasp, Status, Timing, SCHEMA};
use crate::geom::dist;
use crate::track::Rigid;

const UM: f64 = 11.0;
const SIZE: u32 = 900;

/// A straight fibre's skeleton from `a` to `b` (px), a pixel a step.
fn skeleton(a: [f64; 2], b: [f64; 2]) -> Vec<[u32; 2]> {
    let n = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).round() as u32;
    let mut out: Vec<[u32; 2]> = Vec::new();
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let p = [
            (a[0] + t * (b[0] - a[0])).round() as u32,
            (a[1] + t * (b[1] - a[1])).round() as u32,
        ];
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    out
}

fn object(id: u32, status: Status, skeleton: Vec<[u32; 2]>) -> FibreObject {
    let b = skeleton.iter().fold([u32::MAX, u32::MAX, 0, 0], |b, p| {
        [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ]
    });
    let n = skeleton.len();
    let mut o = FibreObject::new(id, status, b, 3 * n as u32, skeleton);
    if status.is_single_fibre() {
        o.width_um = Some(30.0);
        o.length_um = Some(n as f64 * UM);
    }
    o.track_id = Some(id as u64 + 1);
    if status == Status::Graspable {
        let s = &o.skeleton_px;
        let g = [s[n / 5], s[4 * n / 5]].map(|p| [p[0] as f64, p[1] as f64]);
        o.grasp = Some(Grasp {
            points_px: g,
            span_um: dist(g[0], g[1]) * UM,
            axis_deg: 0.0,
            points_stage_um: None,
            table_rotation_deg: None,
        });
    }
    o
}

fn result(objects: Vec<FibreObject>) -> AnalysisResult {
    AnalysisResult {
        schema: SCHEMA.into(),
        width: SIZE,
        height: SIZE,
        um_per_px: UM,
        params: serde_json::Value::Null,
        ring: None,
        objects,
        timing_ms: Timing::default(),
        width_reference: None,
    }
}

/// The foreground of straight bands 3 px wide from `a` to `b` (tips
/// rounded), each with its owner.
fn foreground(bands: &[([f64; 2], [f64; 2], Option<u32>)]) -> Foreground {
    let (w, h) = (SIZE as i64, SIZE as i64);
    // 0: background; else the owner + 2, or 1 for none.
    let mut mask = vec![0u32; (w * h) as usize];
    for &(a, b, owner) in bands {
        let code = owner.map_or(1, |o| o + 2);
        let n = (dist(a, b) * 2.0).ceil() as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let c = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            for y in (c[1] - 2.0) as i64..=(c[1] + 2.0) as i64 {
                for x in (c[0] - 2.0) as i64..=(c[0] + 2.0) as i64 {
                    if (x as f64 - c[0]).hypot(y as f64 - c[1]) <= 1.5 {
                        let m = &mut mask[(y * w + x) as usize];
                        *m = (*m).max(code);
                    }
                }
            }
        }
    }
    super::tests::foreground_of(&mask, w, h)
}

const A: ([f64; 2], [f64; 2]) = ([100.0, 700.0], [300.0, 700.0]);
const B: ([f64; 2], [f64; 2]) = ([300.0, 300.0], [600.0, 300.0]);

/// The first pair of a frame with A (object 0) and B (object 1), planned
/// on its foreground.
fn planned() -> Planned {
    let r = result(vec![
        object(0, Status::Graspable, skeleton(A.0, A.1)),
        object(1, Status::NoGraspPoints, skeleton(B.0, B.1)),
    ]);
    let fg = foreground(&[(A.0, A.1, Some(0)), (B.0, B.1, Some(1))]);
    let mut pairs = plan(
        &r,
        Some(&fg),
        &PairsParams::default(),
        &Calibration::default(),
    );
    assert!(!pairs.is_empty(), "a clear frame has a pair");
    let p = pairs.swap_remove(0);
    assert!(p.lift_reach_px.is_some(), "A's tips are measured");
    p
}

/// A's ends moved by the plan's pose, then by `along` px along A.
fn a_put_down(p: &Planned, along: f64) -> ([f64; 2], [f64; 2], Rigid) {
    let (a, b) = (p.placement.apply(A.0), p.placement.apply(A.1));
    let d = dist(a, b);
    let u = [(b[0] - a[0]) / d, (b[1] - a[1]) / d];
    let m = Rigid {
        angle_rad: p.placement.angle_rad,
        translation: [
            p.placement.translation[0] + along * u[0],
            p.placement.translation[1] + along * u[1],
        ],
    };
    (m.apply(A.0), m.apply(A.1), m)
}

/// How far (px) the check puts A's grasp points from where `m` took them.
fn grasp_error(p: &Planned, got: &super::PairCheck, m: &Rigid) -> f64 {
    let now = got.lift_grasp_px.expect("A found");
    (0..2)
        .map(|k| dist(now[k], m.apply(p.pair.grasp_px[k])))
        .fold(0.0, f64::max)
}

/// The distance along A (px) from C to the end of A put down that lies
/// beyond it, past which A no longer crosses B.
fn past_b(p: &Planned) -> f64 {
    let line = geometry::moved(&p.lift_line, &p.placement);
    let s = geometry::arc_of_nearest(&line, p.pair.crossing_px);
    s + 15.0
}

/// The check of `p` on the frame after `r` with its foreground `fg`, at the
/// default parameters.
fn check_by_default(p: &Planned, r: &AnalysisResult, fg: &Foreground) -> super::PairCheck {
    check(
        p,
        r,
        Some(fg),
        &PairsParams::default(),
        &Calibration::default(),
    )
}

#[test]
fn a_slid_past_b_into_what_no_object_is_made_of_is_found_by_the_foreground() {
    let p = planned();
    let (a0, a1, m) = a_put_down(&p, past_b(&p));
    // A joined something no object is made of: no object of the frame.
    let r = result(vec![object(0, Status::NoGraspPoints, skeleton(B.0, B.1))]);
    let fg = foreground(&[(B.0, B.1, Some(0)), (a0, a1, None)]);
    let params = PairsParams::default();
    let got = check(&p, &r, Some(&fg), &params, &Calibration::default());
    assert_eq!(got.outcome, PairVerdict::NotCrossed, "{}", got.message);
    assert!(grasp_error(&p, &got, &m) <= 1.5, "{got:?}");
    // Without the foreground it cannot be found.
    let blind = check(&p, &r, None, &params, &Calibration::default());
    assert_eq!(blind.outcome, PairVerdict::Lost, "{}", blind.message);
}

#[test]
fn a_slid_along_itself_is_placed_by_its_tips() {
    let p = planned();
    let params = PairsParams::default();
    for along in [-past_b(&p), past_b(&p), 3.0, -3.0] {
        let (a0, a1, m) = a_put_down(&p, along);
        let crosses = along.abs() < 10.0;
        let (r, fg) = if crosses {
            // A across B: one blob, one object.
            let mut s = skeleton(B.0, B.1);
            s.extend(skeleton(a0, a1));
            (
                result(vec![object(0, Status::Overlapping, s)]),
                foreground(&[(B.0, B.1, Some(0)), (a0, a1, Some(0))]),
            )
        } else {
            (
                result(vec![
                    object(0, Status::NoGraspPoints, skeleton(B.0, B.1)),
                    object(1, Status::TooClose, skeleton(a0, a1)),
                ]),
                foreground(&[(B.0, B.1, Some(0)), (a0, a1, Some(1))]),
            )
        };
        let got = check(&p, &r, Some(&fg), &params, &Calibration::default());
        let want = if crosses {
            PairVerdict::Crossed
        } else {
            PairVerdict::NotCrossed
        };
        assert_eq!(got.outcome, want, "A slid {along:.1} px: {}", got.message);
        assert!(
            grasp_error(&p, &got, &m) <= 1.5,
            "A slid {along:.1} px: {got:?}"
        );
        if crosses {
            let c = got.crossing_px.expect("crossed");
            // Where A's centreline meets B's (y = 300).
            let t = (300.0 - a0[1]) / (a1[1] - a0[1]);
            let want = [a0[0] + t * (a1[0] - a0[0]), 300.0];
            assert!(dist(c, want) <= 1.0, "C at {c:?}, {want:?} made");
        }
    }
}

/// A's line where the plan put it down: a point on it at B's line
/// (y = 300) and its direction.
fn a_at_b(p: &Planned) -> ([f64; 2], [f64; 2]) {
    let (a0, a1) = (p.placement.apply(A.0), p.placement.apply(A.1));
    let d = dist(a0, a1);
    let u = [(a1[0] - a0[0]) / d, (a1[1] - a0[1]) / d];
    let t = (300.0 - a0[1]) / u[1];
    ([a0[0] + t * u[0], 300.0], u)
}

/// A put down slid `slide` px along itself from the plan's pose, the part
/// the plan saw ending short of B, and A's rest beyond a dim gap of 8 px
/// (no object: too short to be one) turned by `turn_deg` from it, lying
/// across B and 40 px beyond: A's ends put down, where the rest crosses B,
/// and the check of that frame.
fn rest_across_b(
    p: &Planned,
    slide: f64,
    turn_deg: f64,
) -> ([f64; 2], [f64; 2], [f64; 2], super::PairCheck) {
    let (a0, a1, _) = a_put_down(p, slide);
    let (c0, _) = a_at_b(p);
    // From the end of the part seen (nearest B) on: a dim gap, then the rest.
    let near_end = if dist(a0, c0) < dist(a1, c0) { a0 } else { a1 };
    let towards = {
        let d = dist(near_end, c0);
        [(c0[0] - near_end[0]) / d, (c0[1] - near_end[1]) / d]
    };
    let turn = turn_deg.to_radians();
    let dir = [
        towards[0] * turn.cos() - towards[1] * turn.sin(),
        towards[0] * turn.sin() + towards[1] * turn.cos(),
    ];
    let rest0 = [
        near_end[0] + 8.0 * towards[0],
        near_end[1] + 8.0 * towards[1],
    ];
    // Where the rest crosses B (y = 300), and 40 px beyond.
    let t = (300.0 - rest0[1]) / dir[1];
    let c = [rest0[0] + t * dir[0], 300.0];
    let rest1 = [c[0] + 40.0 * dir[0], c[1] + 40.0 * dir[1]];
    let mut s = skeleton(B.0, B.1);
    s.extend(skeleton(rest0, rest1));
    let r = result(vec![
        object(0, Status::Overlapping, s),
        object(1, Status::TooClose, skeleton(a0, a1)),
    ]);
    let fg = foreground(&[
        (B.0, B.1, Some(0)),
        (rest0, rest1, Some(0)),
        (a0, a1, Some(1)),
    ]);
    (a0, a1, c, check_by_default(p, &r, &fg))
}

#[test]
fn a_whose_part_beyond_a_dim_stretch_lies_across_b_is_crossed() {
    // The plan saw A up to a dim stretch; the bench put A down slid so that
    // this part ends short of B, and A's part beyond the dim stretch lies
    // across B.
    let p = planned();
    let (a0, a1, c, got) = rest_across_b(&p, past_b(&p), 0.0);
    assert_eq!(got.outcome, PairVerdict::Crossed, "{}", got.message);
    let at = got.crossing_px.expect("crossed");
    assert!(dist(at, c) <= 1.0, "C at {at:?}, {c:?} made");
    let angle = got.angle_deg.expect("crossed");
    assert!((angle - 90.0).abs() <= 2.0, "angle {angle}");
    // A part of A ending short of B, with nothing beyond B, is no crossing.
    let r = result(vec![
        object(0, Status::NoGraspPoints, skeleton(B.0, B.1)),
        object(1, Status::TooClose, skeleton(a0, a1)),
    ]);
    let fg = foreground(&[(B.0, B.1, Some(0)), (a0, a1, Some(1))]);
    let got = check_by_default(&p, &r, &fg);
    assert_eq!(got.outcome, PairVerdict::NotCrossed, "{}", got.message);
}

#[test]
fn a_whose_part_beyond_a_dim_stretch_turns_a_little_is_crossed() {
    // As above, with the part of A the plan saw slid 30 px farther from
    // B, and the rest beyond the dim stretch turned by 5° from it (as
    // placement 145 of the fifth set's check: 26 px short, 3.3°): the
    // seen part's line, extended, lies a few pixels off the rest at B and
    // beyond, where the frame's A is looked for.
    let p = planned();
    let (_, _, c, got) = rest_across_b(&p, past_b(&p) + 30.0, 5.0);
    assert_eq!(got.outcome, PairVerdict::Crossed, "{}", got.message);
    let at = got.crossing_px.expect("crossed");
    assert!(dist(at, c) <= 1.0, "C at {at:?}, {c:?} made");
}

#[test]
fn c_is_measured_from_the_fibres_near_it() {
    // B bent by A's put-down: 2 px across over 60 px around C, where the
    // rest of it lies as before. The fit of B's whole shape stays where B
    // lay; C is where B lies now.
    let p = planned();
    let (a0, a1, _) = a_put_down(&p, 0.0);
    let (c, u) = a_at_b(&p);
    let y = 302.0;
    let x = c[0] + (y - 300.0) / u[1] * u[0];
    let bent = [
        (B.0, [x - 45.0, 300.0]),
        ([x - 45.0, 300.0], [x - 30.0, y]),
        ([x - 30.0, y], [x + 30.0, y]),
        ([x + 30.0, y], [x + 45.0, 300.0]),
        ([x + 45.0, 300.0], B.1),
    ];
    let mut s = Vec::new();
    for (from, to) in bent {
        s.extend(skeleton(from, to));
    }
    s.extend(skeleton(a0, a1));
    let r = result(vec![object(0, Status::Overlapping, s)]);
    let mut bands: Vec<([f64; 2], [f64; 2], Option<u32>)> =
        bent.iter().map(|&(f, t)| (f, t, Some(0))).collect();
    bands.push((a0, a1, Some(0)));
    let fg = foreground(&bands);
    let got = check_by_default(&p, &r, &fg);
    assert_eq!(got.outcome, PairVerdict::Crossed, "{}", got.message);
    let at = got.crossing_px.expect("crossed");
    assert!(dist(at, [x, y]) <= 1.0, "C at {at:?}, {:?} made", [x, y]);
    let angle = got.angle_deg.expect("crossed");
    let made = geometry::line_angle_deg(u, [1.0, 0.0]);
    assert!((angle - made).abs() <= 2.0, "angle {angle}, {made} made");
}

#[test]
fn b_pushed_off_what_lay_under_it_is_moved() {
    // A fine lay along B, under it: B pushed 15 px across leaves it where B
    // lay, along 60 % of B's length, part of the blob A makes with both.
    let p = planned();
    let (a0, a1, _) = a_put_down(&p, 0.0);
    let push = 15.0;
    let (b0, b1) = ([B.0[0], B.0[1] + push], [B.1[0], B.1[1] + push]);
    let (f0, f1) = ([360.0, 300.0], [540.0, 300.0]);
    let mut s = skeleton(b0, b1);
    s.extend(skeleton(f0, f1));
    s.extend(skeleton(a0, a1));
    let r = result(vec![object(0, Status::Overlapping, s)]);
    let fg = foreground(&[(b0, b1, Some(0)), (f0, f1, Some(0)), (a0, a1, Some(0))]);
    let params = PairsParams::default();
    let got = check(&p, &r, Some(&fg), &params, &Calibration::default());
    assert_eq!(got.outcome, PairVerdict::Moved, "{}", got.message);
    let moved = got.base_moved_um.expect("B found");
    assert!(
        (moved - push * UM).abs() <= 2.0 * UM,
        "B moved {moved} µm, {} µm made",
        push * UM
    );
}

#[test]
fn a_fit_across_b_where_the_frame_shows_a_on_one_side_only_is_not_crossed() {
    // The skeletons put A across B (a fit that slid onto B would), but the
    // foreground shows A only far from B: the frame, not the fit, tells.
    let p = planned();
    let (a0, a1, _) = a_put_down(&p, 0.0);
    let (c, _) = a_at_b(&p);
    let far = if dist(a0, c) > dist(a1, c) { a0 } else { a1 };
    let part = [
        far[0] + 0.3 * (c[0] - far[0]),
        far[1] + 0.3 * (c[1] - far[1]),
    ];
    let mut s = skeleton(B.0, B.1);
    s.extend(skeleton(a0, a1));
    let r = result(vec![object(0, Status::Overlapping, s)]);
    let fg = foreground(&[(B.0, B.1, Some(0)), (far, part, Some(0))]);
    let got = check_by_default(&p, &r, &fg);
    assert_eq!(got.outcome, PairVerdict::NotCrossed, "{}", got.message);
}
