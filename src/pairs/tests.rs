//! The plan against what the result does not list: the foreground given
//! beside it keeps A's put-down pose away.

use super::geometry;
use super::plan::plan;
use crate::analysis::foreground::Foreground;
use crate::analysis::label::Run;
use crate::calibration::Calibration;
use crate::config::PairsParams;
use crate::contract::{AnalysisResult, FibreObject, Grasp, Status, Timing, SCHEMA};

const UM: f64 = 11.0;

/// A straight single fibre from `a` to `b` (px), 30 µm wide.
fn fibre(id: u32, status: Status, a: [u32; 2], b: [u32; 2]) -> FibreObject {
    let n = a[0].abs_diff(b[0]).max(a[1].abs_diff(b[1]));
    let at = |i: u32| {
        let t = i as f64 / n as f64;
        let x = a[0] as f64 + t * (b[0] as f64 - a[0] as f64);
        let y = a[1] as f64 + t * (b[1] as f64 - a[1] as f64);
        [x.round() as u32, y.round() as u32]
    };
    let skeleton: Vec<[u32; 2]> = (0..=n).map(at).collect();
    let bbox = [
        a[0].min(b[0]),
        a[1].min(b[1]),
        a[0].max(b[0]),
        a[1].max(b[1]),
    ];
    let mut o = FibreObject::new(id, status, bbox, 3 * n, skeleton);
    o.width_um = Some(30.0);
    o.length_um = Some(n as f64 * UM);
    o.track_id = Some(id as u64 + 1);
    if status == Status::Graspable {
        let (g0, g1) = (at(n / 5), at(4 * n / 5));
        o.grasp = Some(Grasp {
            points_px: [g0, g1].map(|p| [p[0] as f64, p[1] as f64]),
            span_um: 0.6 * n as f64 * UM,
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
        width: 900,
        height: 900,
        um_per_px: UM,
        params: serde_json::Value::Null,
        ring: None,
        objects,
        timing_ms: Timing::default(),
        width_reference: None,
    }
}

/// A square of foreground `side` px wide centred on `c`.
fn square(c: [f64; 2], side: u32) -> Vec<Run> {
    let (x0, y0) = (
        c[0].round() as u32 - side / 2,
        c[1].round() as u32 - side / 2,
    );
    (y0..y0 + side)
        .map(|y| Run {
            y,
            x0,
            x1: x0 + side - 1,
        })
        .collect()
}

#[test]
fn a_pose_that_would_lay_a_on_unlisted_foreground_is_refused_for_one_clear_of_it() {
    let r = result(vec![
        fibre(0, Status::Graspable, [100, 700], [300, 700]),
        fibre(1, Status::NoGraspPoints, [300, 300], [600, 300]),
    ]);
    let params = PairsParams::default();
    let cal = Calibration::default();
    let free = plan(&r, None, &params, &cal);
    assert!(!free.is_empty(), "a clear frame has a pair");
    let first = &free[0];
    // Foreground no object is made of, where A's first end was to go.
    let end = first.placement.apply(first.lift_line.points()[0]);
    let fg = Foreground {
        width: 900,
        height: 900,
        runs: square(end, 5),
        owner: vec![None; 5],
    };
    let seen = plan(&r, Some(&fg), &params, &cal);
    assert!(!seen.is_empty(), "another pose or crossing point fits");
    let clear = params.clearance_um / UM;
    for p in &seen {
        let line = geometry::moved(&p.lift_line, &p.placement);
        let least = line
            .points()
            .iter()
            .flat_map(|q| {
                fg.runs.iter().flat_map(move |run| {
                    (run.x0..=run.x1).map(move |x| (q[0] - x as f64).hypot(q[1] - run.y as f64))
                })
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            least - p.lift_half_px >= clear,
            "A put down at {:?} comes {least:.1} px from the foreground",
            p.pair.place_px
        );
        assert_ne!(p.pair.place_px, first.pair.place_px);
    }
}

#[test]
fn a_crossing_point_within_the_clearance_of_unlisted_foreground_is_not_proposed() {
    let r = result(vec![
        fibre(0, Status::Graspable, [100, 700], [300, 700]),
        fibre(1, Status::NoGraspPoints, [300, 300], [600, 300]),
    ]);
    let params = PairsParams::default();
    let cal = Calibration::default();
    // A fine lying beside B all along its straight middle.
    let fg = Foreground {
        width: 900,
        height: 900,
        runs: (0..3)
            .map(|k| Run {
                y: 306 + k,
                x0: 300,
                x1: 600,
            })
            .collect(),
        owner: vec![None; 3],
    };
    assert!(!plan(&r, None, &params, &cal).is_empty());
    assert!(plan(&r, Some(&fg), &params, &cal).is_empty());
}
