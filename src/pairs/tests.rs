//! The plan against what the result does not list: the foreground given
//! beside it keeps A's put-down pose away.

use super::geometry;
use super::plan::plan;
use crate::analysis::foreground::Foreground;
use crate::analysis::label::Run;
use crate::calibration::Calibration;
use crate::config::PairsParams;
use crate::contract::{
    AnalysisResult, FibreObject, Grasp, Note, NoteRule, Reason, Rule, Status, Timing, SCHEMA,
};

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

#[test]
fn a_fibre_with_a_tip_bridged_across_a_dim_stretch_is_not_lifted() {
    let pair = || {
        vec![
            fibre(0, Status::Graspable, [100, 700], [300, 700]),
            fibre(1, Status::NoGraspPoints, [300, 300], [600, 300]),
        ]
    };
    let params = PairsParams::default();
    let cal = Calibration::default();
    let plain = plan(&result(pair()), None, &params, &cal);
    assert!(plain.iter().any(|p| p.pair.lift.object == 0));
    // The same A, with a tip beyond a dim stretch at its end that its
    // centreline does not hold: lifted, the tip would land where the plan
    // cannot say.
    let mut objects = pair();
    let mut reason = Reason::new(Rule::Graspable, "graspable".into(), None, None, Vec::new());
    reason.notes.push(Note {
        rule: NoteRule::TipBridged,
        message: "a tip cut off by a dim stretch".into(),
        where_px: vec![[300.0, 700.0], [320.0, 700.0]],
    });
    objects[0].reason = Some(reason);
    let bridged = plan(&result(objects), None, &params, &cal);
    assert!(bridged.iter().all(|p| p.pair.lift.object != 0));
}

/// A drawn frame: fibres from a seed (straight, of every status a plan
/// looks at, some crowded), their foreground painted as bands 3 px wide
/// and specks beside them, each run with its fibre or none.
fn drawn(seed: u64, fibres: usize, specks: usize) -> (AnalysisResult, Foreground) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let statuses = [Status::Graspable, Status::Graspable, Status::NoGraspPoints];
    let objects: Vec<FibreObject> = (0..fibres)
        .map(|i| {
            let a = [rng.gen_range(40..860u32), rng.gen_range(40..860u32)];
            let t: f64 = rng.gen_range(0.0..std::f64::consts::PI);
            let len = rng.gen_range(120.0..320.0);
            let b = [
                (a[0] as f64 + len * t.cos()).clamp(5.0, 894.0) as u32,
                (a[1] as f64 + len * t.sin()).clamp(5.0, 894.0) as u32,
            ];
            fibre(i as u32, statuses[i % statuses.len()], a, b)
        })
        .collect();
    // 0: background; else the owner + 2, or 1 for none.
    let (w, h) = (900i64, 900i64);
    let mut mask = vec![0u32; (w * h) as usize];
    let mut disc = |c: [f64; 2], r: f64, code: u32| {
        for y in ((c[1] - r).floor() as i64).max(0)..=((c[1] + r).ceil() as i64).min(h - 1) {
            for x in ((c[0] - r).floor() as i64).max(0)..=((c[0] + r).ceil() as i64).min(w - 1) {
                if (x as f64 - c[0]).hypot(y as f64 - c[1]) <= r {
                    let m = &mut mask[(y * w + x) as usize];
                    *m = (*m).max(code);
                }
            }
        }
    };
    for o in &objects {
        for p in &o.skeleton_px {
            disc([p[0] as f64, p[1] as f64], 1.5, o.id + 2);
        }
    }
    for _ in 0..specks {
        let c = [rng.gen_range(0.0..900.0), rng.gen_range(0.0..900.0)];
        disc(c, rng.gen_range(0.5..4.0), 1);
    }
    (result(objects), foreground_of(&mask, w, h))
}

/// The foreground of a drawn `w`×`h` code mask: 0 background, 1 foreground
/// no object is made of, `2 + k` object `k`'s pixels.
pub(super) fn foreground_of(mask: &[u32], w: i64, h: i64) -> Foreground {
    let (mut runs, mut owner) = (Vec::new(), Vec::new());
    for y in 0..h {
        let mut x = 0;
        while x < w {
            let code = mask[(y * w + x) as usize];
            if code > 0 {
                let x0 = x;
                while x + 1 < w && mask[(y * w + x + 1) as usize] == code {
                    x += 1;
                }
                runs.push(Run {
                    y: y as u32,
                    x0: x0 as u32,
                    x1: x as u32,
                });
                owner.push(code.checked_sub(2));
            }
            x += 1;
        }
    }
    Foreground {
        width: w as u32,
        height: h as u32,
        runs,
        owner,
    }
}

proptest::proptest! {
    #![proptest_config(crate::property_cases::config(24))]

    /// The plan on its grid of cells proposes exactly what it proposes
    /// asking every point of the frame (same pairs, poses, clearances and
    /// scores), on frames crowded enough that many poses do not fit, with
    /// and without the foreground; and the frame's edge points are the
    /// foreground's own edge samples.
    #[test]
    fn the_fast_footprint_check_agrees_with_asking_every_point(
        seed in 0u64..1_000_000,
        fibres in 4usize..24,
        specks in 0usize..60,
        with_foreground in proptest::bool::ANY,
    ) {
        let (r, fg) = drawn(seed, fibres, specks);
        let samples: Vec<(usize, [f64; 2])> = fg
            .edge_samples(2)
            .into_iter()
            .map(|(p, o)| (o.map_or(r.objects.len(), |o| o as usize), [p[0] as f64, p[1] as f64]))
            .collect();
        proptest::prop_assert_eq!(geometry::edge_points(&fg, 2, r.objects.len()), samples);
        let fg = with_foreground.then_some(&fg);
        let params = PairsParams::default();
        let cal = Calibration::default();
        let fast = plan(&r, fg, &params, &cal);
        let exact = super::plan::plan_exact(&r, fg, &params, &cal);
        proptest::prop_assert_eq!(fast, exact);
    }

    /// The footprint's first pass visits each of its points once, however
    /// A's points are spaced and wherever C lies on it (or beyond it), the
    /// farthest from C first: the pose it refuses is the one the index
    /// order refuses.
    #[test]
    fn the_first_pass_visits_every_point_once_farthest_from_c_first(
        steps in proptest::collection::vec(0.0f64..3.0, 0..60),
        s_at in -0.2f64..1.2,
        stride in 1usize..10,
    ) {
        let cum: Vec<f64> = std::iter::once(0.0)
            .chain(steps.iter().scan(0.0, |c, d| { *c += d; Some(*c) }))
            .collect();
        let s = s_at * cum.last().copied().unwrap_or(0.0);
        let order: Vec<usize> = super::plan::farthest_first(&cum, s, stride).collect();
        let mut sorted = order.clone();
        sorted.sort_unstable();
        let every: Vec<usize> = (0..cum.len()).step_by(stride).collect();
        proptest::prop_assert_eq!(sorted, every);
        for w in order.windows(2) {
            proptest::prop_assert!(
                (cum[w[0]] - s).abs() >= (cum[w[1]] - s).abs(),
                "{} before {} (C at {s})", w[0], w[1]
            );
        }
    }
}

#[test]
fn drawn_frames_have_pairs_and_poses_refused() {
    // The property above means something only if its frames have pairs
    // to agree on, and crowded ones where some do not fit.
    let params = PairsParams::default();
    let cal = Calibration::default();
    let counts: Vec<usize> = (0..12)
        .map(|seed| {
            let (r, fg) = drawn(seed, 16, 30);
            plan(&r, Some(&fg), &params, &cal).len()
        })
        .collect();
    assert!(counts.iter().any(|&n| n > 0), "{counts:?}");
    let (r, fg) = drawn(3, 23, 59);
    let lifts = r
        .objects
        .iter()
        .filter(|o| o.status == Status::Graspable)
        .count();
    assert!(plan(&r, Some(&fg), &params, &cal).len() < lifts * (r.objects.len() - 1));
}
