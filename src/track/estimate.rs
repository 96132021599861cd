//! Estimating the scene's frame-to-frame motion from the fibres themselves,
//! so that ids survive a turn of the table that nobody announced.
//!
//! Most fibres move together with the table; a few drift on their own,
//! vanish (grasped) or appear (pipetted). The estimate is therefore robust in
//! the RANSAC way — hypothesise from a minimal sample, count the fibres that
//! agree, refine by least squares on those — with one difference: a single
//! fibre already fixes a rigid motion (its centre gives the shift, its
//! principal axis the turn, up to a half turn), so the hypotheses are
//! enumerated rather than drawn at random. Each pairing also suggests the
//! assumed turn with the pairing's shift, which finds an announced turn about
//! a slightly wrong centre, or a shift of the stage, even for round fibres.
//! With at most a dozen seed fibres against ≤ 55 fibres of similar size, that
//! is a few hundred hypotheses, cheaper than the random draws needed for the
//! same confidence, and the result is deterministic.

use std::cmp::Ordering;

use super::motion::{fit_rigid, wrap_angle, Rigid};
use super::params::PixelTracking;
use super::shape::Shape;

/// Fibres of the previous frame used to suggest motions (the longest
/// elongated ones, whose axes are the most precise).
const MAX_SEEDS: usize = 12;

/// How the motion of a frame was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionSource {
    /// The assumed motion (none, or the announced stage move), unchanged:
    /// there was nothing to compare, or no better motion was found.
    Assumed,
    /// The assumed motion agreed with enough fibres and was refined on them.
    Refined,
    /// The assumed motion disagreed with the fibres; this one was found by
    /// searching (e.g. an unannounced turn of the table).
    Searched,
}

/// The motion of the scene from the previous frame to this one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionEstimate {
    /// Maps positions in the previous frame to this frame.
    pub motion: Rigid,
    /// Fibres of the previous frame whose centre lands near a fibre of
    /// similar size under `motion`.
    pub inliers: usize,
    /// Fibres that could have agreed: the fewer of the two frames' counts.
    pub comparable: usize,
    /// How `motion` was found.
    pub source: MotionSource,
}

/// Estimates the motion taking `prev` (the fibres seen in the previous frame)
/// to `cur`, starting from the assumption `prior`.
pub fn estimate(
    prev: &[&Shape],
    cur: &[Shape],
    prior: Rigid,
    px: &PixelTracking,
) -> MotionEstimate {
    let comparable = prev.len().min(cur.len());
    let assumed = |inliers| MotionEstimate {
        motion: prior,
        inliers,
        comparable,
        source: MotionSource::Assumed,
    };
    if comparable == 0 {
        return assumed(0);
    }
    let index = Index::new(cur);
    let r = px.motion_inlier;
    let prior_score = score(prev, &index, &prior, r);
    let needed = ((px.motion_keep_fraction * comparable as f64).ceil() as usize).max(1);
    if prior_score.inliers >= needed {
        let (m, s) = refine(prev, &index, prior, prior_score, r);
        return MotionEstimate {
            motion: m,
            inliers: s.inliers,
            comparable,
            source: if m == prior {
                MotionSource::Assumed
            } else {
                MotionSource::Refined
            },
        };
    }

    // Seeds: elongated fibres first (their axes suggest turns), longest first.
    let mut seeds: Vec<usize> = (0..prev.len()).collect();
    seeds.sort_by(|&a, &b| {
        (prev[b].is_elongated(), prev[b].major_px)
            .partial_cmp(&(prev[a].is_elongated(), prev[a].major_px))
            .unwrap_or(Ordering::Equal)
            .then(a.cmp(&b))
    });
    seeds.truncate(MAX_SEEDS);
    let mut best = (prior, prior_score);
    let mut angles = Vec::with_capacity(3);
    'search: for &i in &seeds {
        let a = prev[i];
        for b in cur.iter().filter(|b| a.similar_size(b)) {
            // The assumed turn with another shift (an announced turn about a
            // slightly wrong centre, or an unannounced shift of the stage),
            // then the turns the two axes suggest.
            angles.clear();
            angles.push(prior.angle_rad);
            if a.is_elongated() && b.is_elongated() {
                for flip in [0.0, std::f64::consts::PI] {
                    angles.push(wrap_angle(b.axis_rad - a.axis_rad + flip));
                }
            }
            for &angle in &angles {
                let turn = Rigid {
                    angle_rad: angle,
                    translation: [0.0, 0.0],
                };
                let ra = turn.apply(a.centroid);
                let m = Rigid {
                    angle_rad: angle,
                    translation: [b.centroid[0] - ra[0], b.centroid[1] - ra[1]],
                };
                let s = score(prev, &index, &m, r);
                if s.better_than(&best.1) {
                    best = (m, s);
                    if s.inliers == comparable {
                        break 'search;
                    }
                }
            }
        }
    }
    let (m, s) = refine(prev, &index, best.0, best.1, r);
    if s.inliers >= px.motion_min_inliers && s.inliers > prior_score.inliers {
        MotionEstimate {
            motion: m,
            inliers: s.inliers,
            comparable,
            source: MotionSource::Searched,
        }
    } else {
        assumed(prior_score.inliers)
    }
}

/// How well a motion explains the fibres.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Score {
    inliers: usize,
    /// Sum of the agreeing fibres' centre distances, px (breaks ties).
    residual: f64,
}

impl Score {
    fn better_than(&self, other: &Score) -> bool {
        self.inliers > other.inliers
            || (self.inliers == other.inliers && self.residual < other.residual - 1e-9)
    }
}

/// The current fibres' centres sorted by x, for range queries.
struct Index<'a> {
    shapes: &'a [Shape],
    by_x: Vec<(f64, usize)>,
}

impl<'a> Index<'a> {
    fn new(shapes: &'a [Shape]) -> Self {
        let mut by_x: Vec<(f64, usize)> = shapes
            .iter()
            .enumerate()
            .map(|(j, s)| (s.centroid[0], j))
            .collect();
        by_x.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(Ordering::Equal));
        Index { shapes, by_x }
    }

    /// The nearest fibre of similar size to `like` whose centre lies within
    /// `r` of `q`, with its distance.
    fn nearest(&self, q: [f64; 2], like: &Shape, r: f64) -> Option<(usize, f64)> {
        let start = self.by_x.partition_point(|&(x, _)| x < q[0] - r);
        let mut best: Option<(usize, f64)> = None;
        for &(x, j) in &self.by_x[start..] {
            if x > q[0] + r {
                break;
            }
            let c = self.shapes[j].centroid;
            let d2 = (c[0] - q[0]).powi(2) + (c[1] - q[1]).powi(2);
            if d2 <= r * r
                && best.is_none_or(|(_, bd)| d2 < bd)
                && like.similar_size(&self.shapes[j])
            {
                best = Some((j, d2));
            }
        }
        best.map(|(j, d2)| (j, d2.sqrt()))
    }
}

fn score(prev: &[&Shape], index: &Index, m: &Rigid, r: f64) -> Score {
    let mut s = Score {
        inliers: 0,
        residual: 0.0,
    };
    for &a in prev {
        if let Some((_, d)) = index.nearest(m.apply(a.centroid), a, r) {
            s.inliers += 1;
            s.residual += d;
        }
    }
    s
}

/// Least squares on the agreeing fibres' centres, repeated while it helps.
fn refine(prev: &[&Shape], index: &Index, mut m: Rigid, mut s: Score, r: f64) -> (Rigid, Score) {
    for _ in 0..3 {
        let (mut from, mut to) = (Vec::new(), Vec::new());
        for &a in prev {
            if let Some((j, _)) = index.nearest(m.apply(a.centroid), a, r) {
                from.push(a.centroid);
                to.push(index.shapes[j].centroid);
            }
        }
        let Some(fit) = fit_rigid(&from, &to) else {
            break;
        };
        let fs = score(prev, index, &fit, r);
        if fs.inliers > s.inliers || (fs.inliers == s.inliers && fs.residual <= s.residual) {
            let converged = fs.inliers == s.inliers && (s.residual - fs.residual) < 1e-6;
            m = fit;
            s = fs;
            if converged {
                break;
            }
        } else {
            break;
        }
    }
    (m, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::params::TrackingParams;

    /// Straight shapes of various lengths and directions, scattered.
    fn scene(n: usize) -> Vec<Shape> {
        (0..n)
            .map(|i| {
                let c = [
                    700.0 + 97.0 * (i % 9) as f64,
                    500.0 + 113.0 * (i / 9) as f64,
                ];
                let len = 90.0 + 23.0 * ((i * 7) % 12) as f64;
                let dir = (i as f64 * 0.77) % std::f64::consts::PI;
                let samples: Vec<[f64; 2]> = (0..SAMPLES_FOR_TEST)
                    .map(|k| {
                        let t = len * (k as f64 / (SAMPLES_FOR_TEST - 1) as f64 - 0.5);
                        [c[0] + t * dir.cos(), c[1] + t * dir.sin()]
                    })
                    .collect();
                Shape {
                    samples,
                    ordered: true,
                    centroid: c,
                    axis_rad: dir,
                    major_px: len,
                    minor_px: 1.0,
                    footprint: None,
                }
            })
            .collect()
    }
    const SAMPLES_FOR_TEST: usize = 8;

    fn refs(s: &[Shape]) -> Vec<&Shape> {
        s.iter().collect()
    }

    fn px() -> PixelTracking {
        TrackingParams::default().to_pixels(11.0)
    }

    fn err(a: &Rigid, b: &Rigid, probe: [f64; 2]) -> f64 {
        let (p, q) = (a.apply(probe), b.apply(probe));
        (p[0] - q[0]).hypot(p[1] - q[1])
    }

    #[test]
    fn no_motion_is_kept() {
        let s = scene(20);
        let e = estimate(&refs(&s), &s, Rigid::IDENTITY, &px());
        assert_eq!(e.inliers, 20);
        assert!(err(&e.motion, &Rigid::IDENTITY, [1226.0, 1028.0]) < 1e-9);
    }

    #[test]
    fn an_unannounced_turn_is_found_despite_outliers() {
        let prev = scene(30);
        for deg in [30.0f64, -45.0, 90.0, 170.0] {
            let truth = Rigid::about(deg.to_radians(), [1226.0, 1028.0], [4.0, -3.0]);
            // A third of the fibres vanish, five new ones appear elsewhere.
            let mut cur: Vec<Shape> = prev[..20].iter().map(|s| s.moved(&truth)).collect();
            cur.extend(scene(35)[30..].iter().map(|s| {
                s.moved(&Rigid {
                    angle_rad: 1.0,
                    translation: [300.0, -200.0],
                })
            }));
            let e = estimate(&refs(&prev), &cur, Rigid::IDENTITY, &px());
            assert_eq!(e.source, MotionSource::Searched, "{deg}°");
            assert_eq!(e.inliers, 20, "{deg}°");
            for probe in [[500.0, 300.0], [1900.0, 1700.0]] {
                assert!(err(&e.motion, &truth, probe) < 1e-6, "{deg}°: {e:?}");
            }
        }
    }

    #[test]
    fn a_wrong_announcement_is_overruled() {
        let prev = scene(12);
        let truth = Rigid::about(0.3, [1226.0, 1028.0], [0.0, 0.0]);
        let cur: Vec<Shape> = prev.iter().map(|s| s.moved(&truth)).collect();
        let announced = Rigid::about(-0.3, [1226.0, 1028.0], [0.0, 0.0]);
        let e = estimate(&refs(&prev), &cur, announced, &px());
        assert_eq!(e.source, MotionSource::Searched);
        assert!(err(&e.motion, &truth, [0.0, 0.0]) < 1e-6);
    }

    #[test]
    fn an_unannounced_shift_of_the_stage_is_found() {
        let prev = scene(15);
        let truth = Rigid {
            angle_rad: 0.0,
            translation: [180.0, -140.0],
        };
        let cur: Vec<Shape> = prev.iter().map(|s| s.moved(&truth)).collect();
        let e = estimate(&refs(&prev), &cur, Rigid::IDENTITY, &px());
        assert_eq!((e.source, e.inliers), (MotionSource::Searched, 15));
        assert!(err(&e.motion, &truth, [1226.0, 1028.0]) < 1e-6);
    }

    #[test]
    fn an_announced_turn_about_a_wrong_centre_is_corrected() {
        let prev = scene(20);
        let truth = Rigid::about(-90f64.to_radians(), [1226.0, 1028.0], [0.0, 0.0]);
        let cur: Vec<Shape> = prev.iter().map(|s| s.moved(&truth)).collect();
        // The bench took the centre 40 px off: 57 px off at the fibres.
        let announced = Rigid::about(-90f64.to_radians(), [1266.0, 1028.0], [0.0, 0.0]);
        let e = estimate(&refs(&prev), &cur, announced, &px());
        assert_eq!(e.inliers, 20);
        assert!(err(&e.motion, &truth, [700.0, 700.0]) < 1e-6, "{e:?}");
    }

    #[test]
    fn too_few_fibres_keep_the_assumption() {
        let prev = scene(2);
        let truth = Rigid::about(1.0, [1226.0, 1028.0], [0.0, 0.0]);
        let cur: Vec<Shape> = prev.iter().map(|s| s.moved(&truth)).collect();
        let e = estimate(&refs(&prev), &cur, Rigid::IDENTITY, &px());
        assert_eq!(e.source, MotionSource::Assumed);
        assert_eq!(e.motion, Rigid::IDENTITY);
    }
}
