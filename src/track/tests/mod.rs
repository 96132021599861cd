//! The tracker on synthetic sequences with known identities.

mod flips;
mod scene;

use std::collections::HashMap;

use super::*;
use crate::contract::Status;
use scene::{Scene, CENTER};

/// Runs a tracker over frames of a scene and scores it against the truth.
struct Run {
    tracker: Tracker,
    /// The fibre each track id was first given to.
    truth_of_id: HashMap<u64, usize>,
    /// The track id each fibre had when last seen.
    id_of_truth: HashMap<usize, u64>,
    /// Fibres seen in the previous frame.
    seen_before: Vec<usize>,
    /// Frame-to-frame associations of fibres seen in consecutive frames.
    associations: usize,
    correct: usize,
    /// Fibres that came back (after being hidden) with another id.
    returns_wrong: usize,
    returns: usize,
    /// Ids that were attached to a second fibre.
    conflicts: Vec<String>,
}

impl Run {
    fn new(params: TrackingParams) -> Run {
        Run {
            tracker: Tracker::new(params).unwrap(),
            truth_of_id: HashMap::new(),
            id_of_truth: HashMap::new(),
            seen_before: Vec::new(),
            associations: 0,
            correct: 0,
            returns_wrong: 0,
            returns: 0,
            conflicts: Vec::new(),
        }
    }

    fn step(
        &mut self,
        scene: &Scene,
        announced: Option<StageMove>,
    ) -> (FrameTracking, Vec<(usize, FibreObject)>) {
        let scene::Frame { mut result, truth } = scene.frame();
        let summary = self
            .tracker
            .update(&mut result, announced.as_ref())
            .unwrap();
        let mut seen = Vec::new();
        for (o, &t) in result.objects.iter().zip(&truth) {
            let id = o.track_id.expect("every object gets a track id");
            assert!(o.stable_frames.unwrap() >= 1);
            let first = *self.truth_of_id.entry(id).or_insert(t);
            if first != t {
                self.conflicts.push(format!(
                    "frame {}: id {id} of fibre {first} given to fibre {t}",
                    summary.frame
                ));
            }
            if let Some(&before) = self.id_of_truth.get(&t) {
                if self.seen_before.contains(&t) {
                    self.associations += 1;
                    self.correct += usize::from(before == id);
                } else {
                    self.returns += 1;
                    self.returns_wrong += usize::from(before != id);
                }
            }
            self.id_of_truth.insert(t, id);
            seen.push(t);
        }
        self.seen_before = seen;
        (
            summary,
            result
                .objects
                .into_iter()
                .zip(truth)
                .map(|(o, t)| (t, o))
                .collect(),
        )
    }

    fn accuracy(&self) -> f64 {
        self.correct as f64 / self.associations.max(1) as f64
    }

    fn assert_good(&self, what: &str) {
        assert!(self.associations > 0, "{what}: nothing to associate");
        assert!(
            self.accuracy() >= 0.99,
            "{what}: {}/{} associations correct",
            self.correct,
            self.associations
        );
        assert!(self.conflicts.is_empty(), "{what}: {:?}", self.conflicts);
    }
}

fn turn_about_ring(deg: f64) -> Rigid {
    Rigid::about(deg.to_radians(), CENTER, [0.0, 0.0])
}

fn announce(deg: f64) -> StageMove {
    StageMove {
        rotation_deg: deg,
        center_px: Some(CENTER),
        translation_px: [0.0, 0.0],
    }
}

#[test]
fn drifting_fibres_keep_their_ids() {
    for (seed, n) in [(1, 4), (2, 10), (3, 25), (4, 40), (5, 55), (6, 55)] {
        let mut scene = Scene::new(seed, n);
        let mut run = Run::new(TrackingParams::default());
        for _ in 0..30 {
            run.step(&scene, None);
            scene.drift(3.0);
        }
        run.assert_good(&format!("seed {seed}, {n} fibres"));
        assert_eq!(run.tracker.live_ids().len(), n);
    }
}

#[test]
fn announced_turns_keep_ids() {
    for (seed, n) in [(11, 4), (12, 20), (13, 55)] {
        let mut scene = Scene::new(seed, n);
        let mut run = Run::new(TrackingParams::default());
        let steps = [15.0, 30.0, -45.0, 60.0, 90.0, -90.0, 30.0];
        let mut announced = None;
        for f in 0..36 {
            let (summary, _) = run.step(&scene, announced.take());
            if f > 0 && f % 5 == 1 {
                assert_ne!(summary.motion.source, MotionSource::Searched, "frame {f}");
            }
            scene.drift(2.0);
            if f % 5 == 0 {
                let deg = steps[(f / 5) % steps.len()];
                scene.turn(&turn_about_ring(deg));
                announced = Some(announce(deg));
            }
        }
        run.assert_good(&format!("seed {seed}, {n} fibres, announced"));
    }
}

#[test]
fn unannounced_turns_up_to_a_right_angle_keep_ids() {
    for (seed, n) in [(21, 4), (22, 8), (23, 30), (24, 55)] {
        let mut scene = Scene::new(seed, n);
        let mut run = Run::new(TrackingParams::default());
        let steps = [15.0, -30.0, 45.0, 60.0, -90.0, 90.0, 30.0];
        let mut turned = false;
        for f in 0..36 {
            let (summary, _) = run.step(&scene, None);
            if turned {
                assert_eq!(
                    summary.motion.source,
                    MotionSource::Searched,
                    "seed {seed} frame {f}"
                );
            }
            scene.drift(2.0);
            turned = f % 5 == 0;
            if turned {
                scene.turn(&turn_about_ring(steps[(f / 5) % steps.len()]));
            }
        }
        run.assert_good(&format!("seed {seed}, {n} fibres, unannounced"));
    }
}

#[test]
fn every_id_survives_an_unannounced_30_degree_turn() {
    for seed in 0..12 {
        let n = [4, 6, 12, 25, 40, 55][seed as usize % 6];
        let mut scene = Scene::new(100 + seed, n);
        let mut run = Run::new(TrackingParams::default());
        run.step(&scene, None);
        scene.drift(3.0);
        run.step(&scene, None);
        let sign = if seed % 2 == 0 { 1.0 } else { -1.0 };
        scene.turn(&turn_about_ring(30.0 * sign));
        scene.drift(3.0);
        let (summary, objects) = run.step(&scene, None);
        assert_eq!(summary.started, 0, "seed {seed}: {summary:?}");
        assert_eq!(run.correct, run.associations, "seed {seed}, {n} fibres");
        assert_eq!(objects.len(), n);
        assert!(
            (summary.motion.motion.angle_deg() - 30.0 * sign).abs() < 1.0,
            "{summary:?}"
        );
    }
}

#[test]
fn grasped_fibres_are_reported_lost_then_retired() {
    let params = TrackingParams {
        max_lost_frames: 4,
        ..TrackingParams::default()
    };
    let mut scene = Scene::new(31, 20);
    let mut run = Run::new(params);
    run.step(&scene, None);
    scene.drift(2.0);
    let (_, objects) = run.step(&scene, None);
    let (truth, grasped) = objects[7].clone();
    let id = grasped.track_id.unwrap();
    assert!(matches!(run.tracker.track(id), TrackState::Active(ref r) if r.frames_seen == 2));
    scene.remove(truth);
    for k in 1..=4 {
        scene.drift(2.0);
        run.step(&scene, None);
        match run.tracker.track(id) {
            TrackState::Lost { frames, last } => {
                assert_eq!(frames, k);
                assert_eq!(last.object.skeleton_px, grasped.skeleton_px);
                assert_eq!(last.last_seen_frame, 2);
            }
            other => panic!("after {k} frames without it: {other:?}"),
        }
    }
    scene.drift(2.0);
    let (summary, _) = run.step(&scene, None);
    assert_eq!(summary.retired, 1);
    assert_eq!(run.tracker.track(id), TrackState::Retired);
    assert!(!run.tracker.live_ids().contains(&id));
    run.assert_good("grasping");
}

#[test]
fn pipetted_fibres_get_new_ids_never_used_before() {
    let mut scene = Scene::new(41, 15);
    let mut run = Run::new(TrackingParams {
        max_lost_frames: 2,
        ..TrackingParams::default()
    });
    let mut issued: Vec<u64> = Vec::new();
    for f in 0..40 {
        let (_, objects) = run.step(&scene, None);
        for (_, o) in &objects {
            let id = o.track_id.unwrap();
            if !issued.contains(&id) {
                assert!(
                    issued.iter().all(|&old| old < id),
                    "id {id} issued out of order"
                );
                issued.push(id);
            }
        }
        scene.drift(2.0);
        if f % 3 == 0 {
            let victim = scene.fibres[f % scene.fibres.len()].truth;
            scene.remove(victim);
            scene.add_fibre().expect("room for a new fibre");
        }
    }
    run.assert_good("grasp and pipette");
    // 15 fibres, then one new fibre every third frame.
    assert_eq!(issued.len(), 15 + 13);
    assert_eq!(run.tracker.track(0), TrackState::Unknown);
    assert_eq!(run.tracker.track(1000), TrackState::Unknown);
}

#[test]
fn a_hidden_fibre_comes_back_with_its_id() {
    for seed in 0..6 {
        let mut scene = Scene::new(50 + seed, 30);
        let mut run = Run::new(TrackingParams::default());
        let hidden = scene.fibres[(seed as usize * 5) % 30].truth;
        for f in 0..20 {
            scene.set_hidden(hidden, (5..9).contains(&f));
            run.step(&scene, None);
            scene.drift(3.0);
        }
        run.assert_good(&format!("seed {seed}"));
        assert_eq!(run.returns, 1);
        assert_eq!(run.returns_wrong, 0, "seed {seed}");
    }
}

#[test]
fn a_fibre_hidden_across_an_unannounced_turn_comes_back() {
    let mut scene = Scene::new(61, 25);
    let mut run = Run::new(TrackingParams::default());
    let hidden = scene.fibres[3].truth;
    for f in 0..12 {
        scene.set_hidden(hidden, (3..6).contains(&f));
        run.step(&scene, None);
        scene.drift(2.0);
        if f == 4 {
            scene.turn(&turn_about_ring(-40.0));
        }
    }
    run.assert_good("hidden across a turn");
    assert_eq!((run.returns, run.returns_wrong), (1, 0));
}

#[test]
fn stable_frames_count_the_run_of_the_current_status() {
    let mut scene = Scene::new(71, 30);
    let mut run = Run::new(TrackingParams::default());
    let mut history: HashMap<usize, (Status, u64)> = HashMap::new();
    for _ in 0..30 {
        let (_, objects) = run.step(&scene, None);
        for (t, o) in objects {
            let run_len = match history.get(&t) {
                Some(&(s, n)) if s == o.status => n + 1,
                _ => 1,
            };
            history.insert(t, (o.status, run_len));
            assert_eq!(o.stable_frames, Some(run_len), "fibre {t}");
            let TrackState::Active(r) = run.tracker.track(o.track_id.unwrap()) else {
                panic!("a fibre seen now is active");
            };
            assert_eq!(r.stable_frames, run_len);
            assert_eq!(r.object.status, o.status);
        }
        scene.drift(2.0);
        scene.flicker(0.2);
    }
    assert!(history.values().any(|&(_, n)| n >= 5));
    assert!(history.values().any(|&(_, n)| n == 1));
    run.assert_good("flicker");
}

#[test]
fn mixed_sequences_meet_the_association_target() {
    let mut total = (0, 0);
    for seed in 0..16u64 {
        let n = 4 + (seed as usize * 17) % 52;
        let mut scene = Scene::new(1000 + seed, n);
        let mut run = Run::new(TrackingParams::default());
        let mut announced = None;
        for f in 0..40u64 {
            run.step(&scene, announced.take());
            scene.drift(3.0);
            scene.flicker(0.05);
            let dice = (seed * 31 + f * 7) % 11;
            if dice == 0 {
                let deg = [20.0, -35.0, 90.0, -60.0, 45.0][(f as usize) % 5];
                scene.turn(&turn_about_ring(deg));
                if f % 2 == 0 {
                    announced = Some(announce(deg));
                }
            } else if dice == 3 && scene.fibres.len() > 3 {
                let victim = scene.fibres[0].truth;
                scene.remove(victim);
            } else if dice == 5 {
                scene.add_fibre();
            } else if dice == 7 {
                let t = scene.fibres[scene.fibres.len() / 2].truth;
                scene.set_hidden(t, true);
            } else if dice == 9 {
                for i in 0..scene.fibres.len() {
                    let t = scene.fibres[i].truth;
                    scene.set_hidden(t, false);
                }
            }
        }
        run.assert_good(&format!("seed {seed}, {n} fibres"));
        total.0 += run.correct;
        total.1 += run.associations;
    }
    assert!(total.1 > 5000, "{total:?}");
}

#[test]
fn moves_announced_together_are_made_in_turn() {
    let mut scene = Scene::new(85, 20);
    let mut run = Run::new(TrackingParams::default());
    run.step(&scene, None);
    // 60° about the ring's centre, then a shift of the stage.
    scene.turn(&turn_about_ring(60.0));
    scene.turn(&Rigid {
        angle_rad: 0.0,
        translation: [40.0, -25.0],
    });
    let moves = [
        announce(60.0),
        StageMove {
            rotation_deg: 0.0,
            center_px: None,
            translation_px: [40.0, -25.0],
        },
    ];
    let scene::Frame { mut result, .. } = scene.frame();
    let s = run.tracker.update_after(&mut result, &moves).unwrap();
    assert_ne!(s.motion.source, MotionSource::Searched, "{s:?}");
    assert_eq!((s.matched, s.started), (20, 0));
}

#[test]
fn bad_input_is_an_error_and_changes_nothing() {
    let scene = Scene::new(81, 5);
    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();
    let mut frame = scene.frame().result;
    frame.um_per_px = 0.0;
    assert_eq!(
        tracker.update(&mut frame, None).unwrap_err(),
        TrackError::Calibration(0.0)
    );
    assert!(frame.objects.iter().all(|o| o.track_id.is_none()));
    frame.um_per_px = 11.0;
    let bad = StageMove {
        rotation_deg: f64::INFINITY,
        center_px: None,
        translation_px: [0.0, 0.0],
    };
    let e = tracker.update(&mut frame, Some(&bad)).unwrap_err();
    assert!(e.to_string().contains("rotation_deg"), "{e}");
    assert!(tracker.live_ids().is_empty());
    assert!(tracker.last_frame().is_none());
    assert!(Tracker::new(TrackingParams {
        motion_keep_fraction: 2.0,
        ..TrackingParams::default()
    })
    .is_err());
}

#[test]
fn an_empty_frame_loses_everything_and_a_full_one_finds_it_again() {
    let mut scene = Scene::new(91, 12);
    let mut run = Run::new(TrackingParams::default());
    run.step(&scene, None);
    let ids = run.tracker.live_ids();
    for t in scene.fibres.iter().map(|f| f.truth).collect::<Vec<_>>() {
        scene.set_hidden(t, true);
    }
    let (summary, objects) = run.step(&scene, None);
    assert!(objects.is_empty());
    assert_eq!(summary.lost, 12);
    for t in scene.fibres.iter().map(|f| f.truth).collect::<Vec<_>>() {
        scene.set_hidden(t, false);
    }
    scene.drift(2.0);
    run.step(&scene, None);
    assert_eq!(run.tracker.live_ids(), ids);
    assert_eq!((run.returns, run.returns_wrong), (12, 0));
}

#[test]
fn track_states_serialise_for_the_bench() {
    let scene = Scene::new(95, 4);
    let mut run = Run::new(TrackingParams::default());
    run.step(&scene, None);
    let v = serde_json::to_value(run.tracker.track(1)).unwrap();
    assert_eq!(v["state"], "active");
    assert_eq!(v["track_id"], 1);
    assert_eq!(v["object"]["track_id"], 1);
    assert_eq!(
        serde_json::to_value(TrackState::Retired).unwrap()["state"],
        "retired"
    );
    let lost = TrackState::Lost {
        frames: 2,
        last: match run.tracker.track(1) {
            TrackState::Active(r) => r,
            _ => unreachable!(),
        },
    };
    let v = serde_json::to_value(lost).unwrap();
    assert_eq!(
        (v["state"].as_str(), v["frames"].as_u64()),
        (Some("lost"), Some(2))
    );
}

#[test]
fn held_tracks_hidden_longer_than_max_lost_frames_keep_their_ids() {
    let mut scene = Scene::new(71, 20);
    let mut run = Run::new(TrackingParams::default());
    let (_, objects) = run.step(&scene, None);
    let (target, neighbour, other) = (objects[4].clone(), objects[9].clone(), objects[14].clone());
    let held = [target.1.track_id.unwrap(), neighbour.1.track_id.unwrap()];
    run.tracker.hold(&held);
    assert_eq!(run.tracker.held(), &{
        let mut h = held;
        h.sort_unstable();
        h
    });
    // The grippers hide all three for 30 frames, three times max_lost_frames.
    for truth in [target.0, neighbour.0, other.0] {
        scene.set_hidden(truth, true);
    }
    for _ in 0..30 {
        scene.drift(0.5);
        run.step(&scene, None);
    }
    for id in held {
        assert!(
            matches!(run.tracker.track(id), TrackState::Lost { frames: 30, .. }),
            "{id}: {:?}",
            run.tracker.track(id)
        );
    }
    let unheld = other.1.track_id.unwrap();
    assert_eq!(run.tracker.track(unheld), TrackState::Retired);
    for truth in [target.0, neighbour.0, other.0] {
        scene.set_hidden(truth, false);
    }
    let next = run.tracker.next_id();
    let (_, objects) = run.step(&scene, None);
    let id_of = |truth: usize| {
        objects
            .iter()
            .find(|(t, _)| *t == truth)
            .and_then(|(_, o)| o.track_id)
    };
    assert_eq!(id_of(target.0), Some(held[0]));
    assert_eq!(id_of(neighbour.0), Some(held[1]));
    // The unheld one comes back as a new fibre: its old id is never reused.
    assert_eq!(id_of(other.0), Some(next));
    // Released, a held track goes as any other.
    run.tracker.hold(&[]);
    scene.remove(target.0);
    for _ in 0..=TrackingParams::default().max_lost_frames {
        run.step(&scene, None);
    }
    assert_eq!(run.tracker.track(held[0]), TrackState::Retired);
}
