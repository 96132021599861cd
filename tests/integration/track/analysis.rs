//! Tracking through the real analysis: one synthetic scene rendered again
//! after drift and turns of the table, analysed, tracked, and the ids checked
//! against the scene's ground truth.

use fibregrasp::analysis::analyze;
use fibregrasp::eval::matching::match_scene;
use fibregrasp::synth::{generate, render_layout, Layout, SceneSpec};
use fibregrasp::track::{MotionSource, StageMove, Tracker, TrackingParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every fibre moves on its own by up to `max_px` and turns a little.
fn drifted(layout: &Layout, rng: &mut ChaCha8Rng, max_px: f64) -> Layout {
    let mut l = layout.clone();
    for f in &mut l.fibres {
        let (d, a): (f64, f64) = (
            rng.gen_range(0.0..=max_px),
            rng.gen_range(0.0..std::f64::consts::TAU),
        );
        let mid = f.points[f.points.len() / 2];
        *f = f.transformed(d * a.cos(), d * a.sin(), rng.gen_range(-0.5..0.5), mid);
    }
    l
}

/// The whole scene turned by `deg` about the ring's centre (the table's
/// axis), as a turn of the rotary table moves it.
pub(super) fn turned(layout: &Layout, deg: f64) -> Layout {
    let centre = layout.ring.as_ref().expect("a ring").center;
    let mut l = layout.clone();
    for f in &mut l.fibres {
        *f = f.transformed(0.0, 0.0, deg, centre);
    }
    let (s, c) = deg.to_radians().sin_cos();
    for sp in &mut l.specks {
        let (x, y) = (sp.center[0] - centre[0], sp.center[1] - centre[1]);
        sp.center = [centre[0] + c * x - s * y, centre[1] + s * x + c * y];
    }
    l
}

/// Renders seven frames of scene `seed` — drift, an unannounced 30° turn,
/// an announced −90° turn about the table's axis, an announced 45° turn about
/// the ring found in the image — analyses and tracks them; returns (correct,
/// total) frame-to-frame associations.
fn track_sequence(spec: &SceneSpec, seed: u64) -> (usize, usize) {
    let params = spec.oracle_params();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();

    let l0 = generate(spec, seed);
    let centre = l0.ring.as_ref().unwrap().center;
    let l1 = drifted(&l0, &mut rng, 3.0);
    let l2 = drifted(&turned(&l1, 30.0), &mut rng, 2.0);
    let l3 = drifted(&l2, &mut rng, 3.0);
    let l4 = drifted(&turned(&l3, -90.0), &mut rng, 2.0);
    let l5 = drifted(&l4, &mut rng, 3.0);
    let l6 = drifted(&turned(&l5, 45.0), &mut rng, 2.0);
    // The bench knows the table's axis in pixels (its calibration) ...
    let minus_90 = StageMove {
        rotation_deg: -90.0,
        center_px: Some(centre),
        translation_px: [0.0, 0.0],
    };
    // ... or leaves it to the ring found in the image.
    let plus_45 = StageMove {
        rotation_deg: 45.0,
        center_px: None,
        translation_px: [0.0, 0.0],
    };
    // (layout, announced move, turn in degrees if unannounced)
    let frames: Vec<(Layout, Option<StageMove>, Option<f64>)> = vec![
        (l0, None, None),
        (l1, None, None),
        (l2, None, Some(30.0)),
        (l3, None, None),
        (l4, Some(minus_90), None),
        (l5, None, None),
        (l6, Some(plus_45), None),
    ];

    let mut previous: Option<Vec<Option<u64>>> = None;
    let (mut associations, mut correct) = (0, 0);
    for (k, (layout, announced, unannounced_turn)) in frames.into_iter().enumerate() {
        let scene = render_layout(spec, &layout, seed, 1000 + k as u64);
        let mut result = analyze(&scene.image, &params);
        let summary = tracker.update(&mut result, announced.as_ref()).unwrap();
        let what = format!("seed {seed}, frame {k}: {summary:?}");
        if let Some(deg) = unannounced_turn {
            assert_eq!(summary.motion.source, MotionSource::Searched, "{what}");
            assert!(
                (summary.motion.motion.angle_deg() - deg).abs() < 1.0,
                "{what}"
            );
        } else if k > 0 {
            // Drift is within the tolerance of "no motion" and the announced
            // moves are right; the one about the ring's centre as found in
            // the image may need correcting by the search.
            if k != 6 {
                assert_ne!(summary.motion.source, MotionSource::Searched, "{what}");
            }
            let deg = announced.map_or(0.0, |m| m.rotation_deg);
            assert!(
                (summary.motion.motion.angle_deg() - deg).abs() < 1.0,
                "{what}"
            );
        }
        assert!(result.objects.iter().all(|o| o.track_id.is_some()));

        // The track id of each true fibre, through the object that is its
        // own and made of it alone. (When touching fibres form one blob that
        // later splits, only one piece can continue the blob's id.)
        let m = match_scene(&scene.truth, &result);
        let ids: Vec<Option<u64>> = m
            .fibres
            .iter()
            .map(|f| match (f.primary, f.owns_primary) {
                (Some(o), true) if m.multi_fibre(o, &scene.truth).len() <= 1 => {
                    result.objects[o].track_id
                }
                _ => None,
            })
            .collect();
        if let Some(prev) = &previous {
            for (a, b) in prev.iter().zip(&ids) {
                if let (Some(a), Some(b)) = (a, b) {
                    associations += 1;
                    correct += usize::from(a == b);
                }
            }
        }
        previous = Some(ids);
    }
    (correct, associations)
}

#[test]
fn fibres_keep_their_ids_through_drift_and_turns_of_the_table() {
    let (mut correct, mut associations) = (0, 0);
    for (seed, fibres) in [(301, 20..=30), (302, 40..=55)] {
        let spec = SceneSpec {
            fibres_min: *fibres.start(),
            fibres_max: *fibres.end(),
            ..SceneSpec::default()
        };
        let (c, a) = track_sequence(&spec, seed);
        assert!(a >= 6 * 12, "seed {seed}: only {a} associations");
        correct += c;
        associations += a;
    }
    assert!(
        correct as f64 >= 0.99 * associations as f64,
        "{correct}/{associations} associations correct"
    );
}
