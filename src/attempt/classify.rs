//! Judging an attempt: the settle frames against the pose before, the
//! scene's own motion since taken out.
//!
//! Each settle frame is looked at on its own ([`sight`]): the target is
//! looked for first by its track; when the tracker lost it (pushed or
//! turned further than a fibre drifts), among the tracks started since the
//! begin, the nearest of its size within `search_um`. Tracks that existed
//! at the begin are other fibres and never taken for it: a neighbour pushed
//! onto the target's place does not make a miss of a lift. The verdict
//! ([`judge`]) is then taken on the median of the settle frames' offsets,
//! not on one frame: one frame's measurement noise (a skeleton's ends
//! coming and going, its jitter) is as large as half the tolerance, and
//! the median of three frames is robust to one bad one.

use super::open::Attempt;
use super::outcome::{Disturbed, Found, Outcome};
use super::params::AttemptParams;
use super::pose::{middle_px, shape_of, Pose};
use crate::contract::{AnalysisResult, Status};
use crate::track::{fit_rigid, Rigid, Shape};

/// What the settle frames say about an attempt.
#[derive(Debug, Clone, PartialEq)]
pub struct Classified {
    /// `lifted`, `not_lifted` or `moved`.
    pub outcome: Outcome,
    /// The target as found (not for `lifted`).
    pub found: Option<Found>,
    /// Neighbours moved beyond the tolerance or not found again.
    pub disturbed: Vec<Disturbed>,
}

/// How a fibre lies in one frame against how it lay at the begin (moved
/// into that frame by the scene's motion), in the begin frame's orientation
/// so that the offsets of several frames can be combined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Offset {
    /// Its centre's shift (px).
    pub shift_px: [f64; 2],
    /// Its turn (radians, in [−π/2, π/2)); 0 when either shape is not
    /// elongated, whose axis means nothing.
    pub turn_rad: f64,
}

impl Offset {
    /// The shift's length (px) and the turn's size (degrees, 0..=90).
    fn size(&self) -> (f64, f64) {
        (
            self.shift_px[0].hypot(self.shift_px[1]),
            self.turn_rad.abs().to_degrees(),
        )
    }

    /// The component-wise median of `offsets` (not empty): the middle one
    /// of an odd number, the mean of the middle two of an even one. Turns
    /// are taken relative to the first, so that −89° and 89° are 2° apart.
    fn median(offsets: &[Offset]) -> Offset {
        let first = offsets.first().map_or(0.0, |o| o.turn_rad);
        let mid = |f: &dyn Fn(&Offset) -> f64| {
            let mut v: Vec<f64> = offsets.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            let n = v.len();
            if n % 2 == 1 {
                v[n / 2]
            } else {
                0.5 * (v[n / 2 - 1] + v[n / 2])
            }
        };
        Offset {
            shift_px: [mid(&|o| o.shift_px[0]), mid(&|o| o.shift_px[1])],
            turn_rad: half_turn(first + mid(&|o| half_turn(o.turn_rad - first))),
        }
    }
}

/// The target as one frame shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSeen {
    /// Its track in that frame: the target's, or a new one.
    pub track_id: Option<u64>,
    /// Its pose in that frame.
    pub pose: Pose,
    /// Against its pose at the begin.
    pub offset: Offset,
}

/// What one settle frame shows of an attempt's target and neighbours.
#[derive(Debug, Clone, PartialEq)]
pub struct SettleView {
    /// The frame.
    pub seq: u64,
    /// Its scale (µm per px).
    pub um_per_px: f64,
    /// The target, when found.
    pub target: Option<TargetSeen>,
    /// Each neighbour of the attempt (in its order): its offset, `None`
    /// when its track is not seen.
    pub neighbours: Vec<(u64, Option<Offset>)>,
}

/// An angle (radians) folded into [−π/2, π/2): an axis has no head.
fn half_turn(a: f64) -> f64 {
    let half = std::f64::consts::FRAC_PI_2;
    (a + half).rem_euclid(std::f64::consts::PI) - half
}

/// How `now` lies against `before` (already moved into `now`'s frame by
/// `motion`), turned back into the begin frame's orientation.
fn offset(before: &Shape, now: &Shape, motion: &Rigid) -> Offset {
    let d = [
        now.centroid[0] - before.centroid[0],
        now.centroid[1] - before.centroid[1],
    ];
    let (s, c) = (-motion.angle_rad).sin_cos();
    let turn_rad = if before.is_elongated() && now.is_elongated() {
        half_turn(now.axis_rad - before.axis_rad)
    } else {
        0.0
    };
    Offset {
        shift_px: [c * d[0] - s * d[1], s * d[0] + c * d[1]],
        turn_rad,
    }
}

/// The scene's motion from the begin frame to `result`: the rigid motion
/// fitted to the reference tracks seen in both (not the target nor its
/// neighbours, which the grippers may have moved), refitted without the
/// worst one while it lies beyond `tol_px`; `composed` (the tracker's
/// frame-to-frame estimates composed, whose errors add up) when fewer than
/// three are left.
pub fn scene_motion(
    attempt: &Attempt,
    result: &AnalysisResult,
    composed: &Rigid,
    tol_px: f64,
) -> Rigid {
    let mut pairs: Vec<([f64; 2], [f64; 2])> = attempt
        .references
        .iter()
        .filter_map(|&(id, c)| {
            let o = result.objects.iter().find(|o| o.track_id == Some(id))?;
            Some((c, middle_px(o)))
        })
        .collect();
    loop {
        if pairs.len() < 3 {
            return *composed;
        }
        let (from, to): (Vec<_>, Vec<_>) = pairs.iter().copied().unzip();
        let Some(m) = fit_rigid(&from, &to) else {
            return *composed;
        };
        // The worst fibre goes, one at a time: one that moved on its own
        // pulls the fit towards it and makes the others look off too.
        let off = |&(a, b): &([f64; 2], [f64; 2])| {
            let p = m.apply(a);
            (p[0] - b[0]).hypot(p[1] - b[1])
        };
        let worst = (0..pairs.len())
            .max_by(|&i, &j| off(&pairs[i]).total_cmp(&off(&pairs[j])))
            .expect("three or more");
        if off(&pairs[worst]) <= tol_px {
            return m;
        }
        pairs.swap_remove(worst);
    }
}

/// What frame `seq` (`result`, tracked) shows of `attempt`, with
/// `composed` the tracker's estimate of the scene's motion from the begin
/// frame to this one (used when too few other fibres are seen to fit it
/// anew).
pub fn sight(
    attempt: &Attempt,
    composed: &Rigid,
    result: &AnalysisResult,
    seq: u64,
    params: &AttemptParams,
) -> SettleView {
    let um = result.um_per_px;
    let motion = &scene_motion(attempt, result, composed, params.tolerance_um / um);
    let before = attempt.shape.moved(motion);
    let shapes: Vec<Shape> = result.objects.iter().map(shape_of).collect();
    let by_track = |id: u64| result.objects.iter().position(|o| o.track_id == Some(id));

    let target = by_track(attempt.track_id).or_else(|| {
        let search = params.search_um / um;
        let distance = |s: &Shape| {
            (s.centroid[0] - before.centroid[0]).hypot(s.centroid[1] - before.centroid[1])
        };
        result
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.track_id.is_none_or(|id| id >= attempt.first_new_track))
            .filter(|(i, _)| before.similar_size(&shapes[*i]))
            .map(|(i, _)| (i, distance(&shapes[i])))
            .filter(|&(_, d)| d <= search)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    });
    let target = target.map(|i| TargetSeen {
        track_id: result.objects[i].track_id,
        pose: Pose::of(&result.objects[i], seq),
        offset: offset(&before, &shapes[i], motion),
    });
    let neighbours = attempt
        .neighbours
        .iter()
        .map(|n| {
            let was = n.shape.moved(motion);
            let now = by_track(n.track_id).map(|i| offset(&was, &shapes[i], motion));
            (n.track_id, now)
        })
        .collect();
    SettleView {
        seq,
        um_per_px: um,
        target,
        neighbours,
    }
}

/// Judges `attempt` on the `sightings` of its settle frames (at least
/// one): a fibre seen in at least half of them is there, at the median of
/// its offsets in those frames; the target's pose after is the last one
/// seen.
pub fn judge(attempt: &Attempt, sightings: &[SettleView], params: &AttemptParams) -> Classified {
    let um = sightings.last().map_or(1.0, |s| s.um_per_px);
    let present = |seen: usize| seen > 0 && 2 * seen >= sightings.len();
    let beyond = |o: &Offset| {
        let (d, turn) = o.size();
        d * um > params.tolerance_um || turn > params.tolerance_deg
    };

    let seen: Vec<&TargetSeen> = sightings.iter().filter_map(|s| s.target.as_ref()).collect();
    let (outcome, found) = match seen.last() {
        Some(last) if present(seen.len()) => {
            let offsets: Vec<Offset> = seen.iter().map(|t| t.offset).collect();
            let median = Offset::median(&offsets);
            let (d, turn) = median.size();
            (
                if beyond(&median) {
                    Outcome::Moved
                } else {
                    Outcome::NotLifted
                },
                Some(Found {
                    track_id: last.track_id,
                    pose: last.pose.clone(),
                    displacement_um: d * um,
                    turn_deg: turn,
                    graspable: last.pose.status == Status::Graspable,
                }),
            )
        }
        _ => (Outcome::Lifted, None),
    };

    let disturbed = attempt
        .neighbours
        .iter()
        .enumerate()
        .filter_map(|(k, n)| {
            let offsets: Vec<Offset> = sightings
                .iter()
                .filter_map(|s| s.neighbours.get(k).and_then(|&(_, o)| o))
                .collect();
            if !present(offsets.len()) {
                return Some(Disturbed {
                    track_id: n.track_id,
                    displacement_um: None,
                    turn_deg: None,
                    found: false,
                });
            }
            let median = Offset::median(&offsets);
            let (d, turn) = median.size();
            beyond(&median).then_some(Disturbed {
                track_id: n.track_id,
                displacement_um: Some(d * um),
                turn_deg: Some(turn),
                found: true,
            })
        })
        .collect();
    Classified {
        outcome,
        found,
        disturbed,
    }
}

/// Judges `attempt` on the one frame `seq` (`result`, tracked): [`judge`]
/// on its [`sight`] alone.
pub fn classify(
    attempt: &Attempt,
    composed: &Rigid,
    result: &AnalysisResult,
    seq: u64,
    params: &AttemptParams,
) -> Classified {
    judge(
        attempt,
        &[sight(attempt, composed, result, seq, params)],
        params,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::FibreObject;

    /// A straight fibre of `len` px through `centre` at `deg` (px, degrees).
    fn fibre(track: u64, centre: [f64; 2], len: f64, deg: f64, status: Status) -> FibreObject {
        let (s, c) = deg.to_radians().sin_cos();
        let n = len.round() as i64;
        let mut px: Vec<[u32; 2]> = Vec::new();
        for k in -n / 2..=n / 2 {
            let p = [
                (centre[0] + k as f64 * c).round() as u32,
                (centre[1] + k as f64 * s).round() as u32,
            ];
            if px.last() != Some(&p) {
                px.push(p);
            }
        }
        let b = px.iter().fold([u32::MAX, u32::MAX, 0, 0], |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        });
        let mut o = FibreObject::new(0, status, b, 3 * px.len() as u32, px);
        o.track_id = Some(track);
        o.length_um = Some(len * 11.0);
        o
    }

    fn frame(objects: Vec<FibreObject>) -> AnalysisResult {
        crate::contract::bench_frame(objects)
    }

    /// The scene before: target 1 at (1200, 1000), 3 mm long, at 30°;
    /// neighbour 2 close by, 3 far off. Tracks from 4 on are new.
    fn before() -> (Attempt, Vec<FibreObject>) {
        let objs = vec![
            fibre(1, [1200.0, 1000.0], 270.0, 30.0, Status::Graspable),
            fibre(2, [1200.0, 1080.0], 200.0, 0.0, Status::TooClose),
            fibre(3, [900.0, 700.0], 150.0, 80.0, Status::Graspable),
        ];
        let a = Attempt::begin(7, &objs[0], 40, &objs, 4, &AttemptParams::default(), 11.0);
        (a, objs)
    }

    fn judge_one(a: &Attempt, objs: Vec<FibreObject>, motion: Rigid) -> Classified {
        classify(a, &motion, &frame(objs), 60, &AttemptParams::default())
    }

    #[test]
    fn the_begin_keeps_the_pose_and_the_near_tracks_only() {
        let (a, _) = before();
        assert_eq!(a.held_ids(), vec![1, 2]);
        assert_eq!(a.pose.seq, 40);
        assert!((a.pose.axis_deg - 30.0).abs() < 1.0, "{}", a.pose.axis_deg);
        assert_eq!(a.warning, None);
        let objs = [fibre(5, [1000.0, 1000.0], 200.0, 0.0, Status::TooShort)];
        let b = Attempt::begin(1, &objs[0], 3, &objs, 6, &AttemptParams::default(), 11.0);
        assert!(b.warning.unwrap().contains("too_short"));
    }

    #[test]
    fn gone_is_lifted_and_unchanged_is_not_lifted() {
        let (a, objs) = before();
        let c = judge_one(&a, objs[1..].to_vec(), Rigid::IDENTITY);
        assert_eq!(
            (c.outcome, c.found, c.disturbed),
            (Outcome::Lifted, None, vec![])
        );
        // Seen again 2 px (22 µm) off, 1° turned: within the tolerance.
        let mut again = objs.clone();
        again[0] = fibre(1, [1202.0, 1000.0], 270.0, 31.0, Status::Graspable);
        let c = judge_one(&a, again, Rigid::IDENTITY);
        assert_eq!(c.outcome, Outcome::NotLifted);
        let f = c.found.unwrap();
        assert!(f.displacement_um < 30.0 && f.graspable, "{f:?}");
    }

    #[test]
    fn a_push_or_a_turn_beyond_the_tolerance_is_moved_even_under_a_new_track() {
        let (a, objs) = before();
        // Pushed 200 µm (18.2 px) along y; the tracker kept its id.
        let mut pushed = objs.clone();
        pushed[0] = fibre(1, [1200.0, 1018.2], 270.0, 30.0, Status::NoGraspPoints);
        let c = judge_one(&a, pushed, Rigid::IDENTITY);
        assert_eq!(c.outcome, Outcome::Moved);
        let f = c.found.unwrap();
        assert!((f.displacement_um - 200.0).abs() < 15.0, "{f:?}");
        assert!(!f.graspable);
        // Turned 20° about its centre, and the tracker gave it a new id (9).
        let mut turned = objs.clone();
        turned[0] = fibre(9, [1200.0, 1000.0], 270.0, 50.0, Status::Graspable);
        let c = judge_one(&a, turned, Rigid::IDENTITY);
        assert_eq!(c.outcome, Outcome::Moved);
        let f = c.found.unwrap();
        assert_eq!(f.track_id, Some(9));
        assert!((f.turn_deg - 20.0).abs() < 1.5, "{f:?}");
    }

    #[test]
    fn the_scenes_motion_is_fitted_to_the_other_fibres_when_enough_are_seen() {
        // Target 1 and five others far from it; the scene moved 40 px and
        // turned 3°, but the composed estimate says it stood still. One
        // other fibre (6) drifted 30 px on its own: left out of the fit.
        let mut objs = vec![fibre(1, [1200.0, 1000.0], 270.0, 30.0, Status::Graspable)];
        for (k, c) in [
            [700.0, 500.0],
            [1700.0, 500.0],
            [700.0, 1500.0],
            [1700.0, 1500.0],
            [1200.0, 1600.0],
        ]
        .into_iter()
        .enumerate()
        {
            objs.push(fibre(
                2 + k as u64,
                c,
                200.0,
                10.0 * k as f64,
                Status::TooClose,
            ));
        }
        let a = Attempt::begin(1, &objs[0], 5, &objs, 7, &AttemptParams::default(), 11.0);
        assert_eq!(a.references.len(), 5);
        let m = Rigid::about(3f64.to_radians(), [1226.0, 1028.0], [40.0, -10.0]);
        let mut now: Vec<FibreObject> = objs
            .iter()
            .map(|o| {
                let s = Shape::of(o).moved(&m);
                let deg = Pose::of(o, 0).axis_deg + 3.0;
                let len = o.length_um.unwrap() / 11.0;
                fibre(o.track_id.unwrap(), s.centroid, len, deg, o.status)
            })
            .collect();
        let c5 = Shape::of(&now[5]).centroid;
        now[5] = fibre(6, [c5[0] + 30.0, c5[1]], 200.0, 43.0, Status::TooClose);
        let fitted = scene_motion(&a, &frame(now.clone()), &Rigid::IDENTITY, 50.0 / 11.0);
        assert!((fitted.angle_deg() - 3.0).abs() < 0.2, "{fitted:?}");
        let c = judge_one(&a, now, Rigid::IDENTITY);
        assert_eq!(c.outcome, Outcome::NotLifted, "{c:?}");
    }

    #[test]
    fn an_old_track_in_the_targets_place_is_not_the_target() {
        let (a, objs) = before();
        // Target gone; track 3 (older than the attempt) now lies there.
        let c = judge_one(
            &a,
            vec![
                objs[1].clone(),
                fibre(3, [1200.0, 1000.0], 270.0, 30.0, Status::Graspable),
            ],
            Rigid::IDENTITY,
        );
        assert_eq!(c.outcome, Outcome::Lifted);
    }

    #[test]
    fn the_scenes_motion_is_not_a_move_and_a_pushed_neighbour_is_disturbed() {
        let (a, objs) = before();
        // The table turned 10° about the ring's centre: everything moved with it.
        let m = Rigid::about(10f64.to_radians(), [1226.0, 1028.0], [0.0, 0.0]);
        let moved: Vec<FibreObject> = objs
            .iter()
            .map(|o| {
                let s = Shape::of(o).moved(&m);
                let deg = Pose::of(o, 0).axis_deg + 10.0;
                let len = o.length_um.unwrap() / 11.0;
                fibre(o.track_id.unwrap(), s.centroid, len, deg, o.status)
            })
            .collect();
        let c = judge_one(&a, moved.clone(), m);
        assert_eq!(c.outcome, Outcome::NotLifted, "{c:?}");
        assert!(c.disturbed.is_empty(), "{:?}", c.disturbed);
        // The same, target lifted and neighbour 2 pushed 300 µm.
        let mut pushed = moved[1..].to_vec();
        let s = Shape::of(&pushed[0]);
        pushed[0] = fibre(
            2,
            [s.centroid[0] + 27.3, s.centroid[1]],
            200.0,
            10.0,
            Status::TooClose,
        );
        let c = judge_one(&a, pushed.clone(), m);
        assert_eq!(c.outcome, Outcome::Lifted);
        assert_eq!(c.disturbed.len(), 1);
        let d = &c.disturbed[0];
        assert_eq!((d.track_id, d.found), (2, true));
        assert!((d.displacement_um.unwrap() - 300.0).abs() < 15.0, "{d:?}");
        // Neighbour gone as well: disturbed, not found.
        let c = judge_one(&a, pushed[1..].to_vec(), m);
        assert!(!c.disturbed[0].found);
    }

    #[test]
    fn the_verdict_is_the_median_of_the_settle_frames_not_one_bad_frame() {
        let (a, objs) = before();
        let p = AttemptParams::default();
        // The target 11 µm off in two settle frames, 66 µm (6 px) in one.
        let at = |dx: f64, deg: f64| {
            let mut o = objs.clone();
            o[0] = fibre(1, [1200.0 + dx, 1000.0], 270.0, deg, Status::Graspable);
            frame(o)
        };
        let look = |frames: &[AnalysisResult]| -> Vec<SettleView> {
            frames
                .iter()
                .enumerate()
                .map(|(k, r)| sight(&a, &Rigid::IDENTITY, r, 60 + k as u64, &p))
                .collect()
        };
        let frames = [at(1.0, 30.0), at(6.0, 30.0), at(-1.0, 30.0)];
        assert_eq!(
            classify(&a, &Rigid::IDENTITY, &frames[1], 61, &p).outcome,
            Outcome::Moved,
            "the bad frame alone"
        );
        let c = super::judge(&a, &look(&frames), &p);
        assert_eq!(c.outcome, Outcome::NotLifted, "{c:?}");
        let f = c.found.unwrap();
        assert!(f.displacement_um < 15.0, "{f:?}");
        assert_eq!(f.pose.seq, 62, "the pose after is the last frame's");
        // Turned 20° in all three, one frame reading 28°: moved by the median.
        let frames = [at(0.0, 50.0), at(0.0, 58.0), at(0.0, 50.0)];
        let c = super::judge(&a, &look(&frames), &p);
        assert_eq!(c.outcome, Outcome::Moved);
        assert!((c.found.unwrap().turn_deg - 20.0).abs() < 1.5);
        // An axis turned across ±90° between frames is one turn, not two
        // opposite ones that cancel: the target at 30° read at 118°, 122°.
        let frames = [at(0.0, 118.0), at(0.0, 122.0)];
        let c = super::judge(&a, &look(&frames), &p);
        assert!(
            (c.found.as_ref().unwrap().turn_deg - 90.0).abs() < 1.5,
            "{c:?}"
        );
    }

    #[test]
    fn a_fibre_seen_in_fewer_than_half_of_the_settle_frames_is_not_there() {
        let (a, objs) = before();
        let p = AttemptParams::default();
        let with = frame(objs.clone());
        let without = frame(objs[1..].to_vec());
        let look = |frames: &[&AnalysisResult]| -> Vec<SettleView> {
            frames
                .iter()
                .map(|r| sight(&a, &Rigid::IDENTITY, r, 60, &p))
                .collect()
        };
        let c = super::judge(&a, &look(&[&without, &with, &without]), &p);
        assert_eq!(c.outcome, Outcome::Lifted);
        let c = super::judge(&a, &look(&[&with, &without, &with]), &p);
        assert_eq!(c.outcome, Outcome::NotLifted);
        // Neighbour 2 missing from two of three frames: not found again.
        let no_neighbour = frame(vec![objs[0].clone(), objs[2].clone()]);
        let c = super::judge(&a, &look(&[&no_neighbour, &with, &no_neighbour]), &p);
        assert_eq!(c.disturbed.len(), 1);
        assert_eq!((c.disturbed[0].track_id, c.disturbed[0].found), (2, false));
    }
}
