//! Synthetic sequences of analysed frames for judging attempts without a
//! camera: fibres of 1–4 mm (11 µm/px) in a 2452×2056 frame, whose true
//! state the caller changes (the scene drifts or turns, the grippers hide a
//! band of it, a fibre is lifted, pushed or turned) and which each frame
//! reports with measurement noise (the skeleton shifted by up to `jitter_px`
//! and turned by up to 0.2°, up to 2 px trimmed off either end). The attempts benchmark
//! (`examples/attempt_confusion.rs`) plays hundreds of attempts on them.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::contract::{AnalysisResult, FibreObject, Status, Timing, SCHEMA};
use crate::track::Rigid;

/// Image size and scale of the sequences.
pub const WIDTH: u32 = 2452;
/// Image height (px).
pub const HEIGHT: u32 = 2056;
/// Micrometres per pixel.
pub const UM_PER_PX: f64 = 11.0;
/// Closest approach of two fibres when placed (px).
const SEPARATION: f64 = 24.0;

/// A fibre's true state.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneFibre {
    /// Its centreline (px).
    pub points: Vec<[f64; 2]>,
    /// What the analysis says of it.
    pub status: Status,
}

impl SceneFibre {
    /// The mean of its centreline's points.
    pub fn middle(&self) -> [f64; 2] {
        let n = self.points.len().max(1) as f64;
        let s = self
            .points
            .iter()
            .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        [s[0] / n, s[1] / n]
    }

    /// The fibre moved by `m`.
    pub fn moved(&mut self, m: &Rigid) {
        for p in &mut self.points {
            *p = m.apply(*p);
        }
    }

    /// Closest approach to `other` (px).
    pub fn gap(&self, other: &SceneFibre) -> f64 {
        let mut best = f64::INFINITY;
        for p in self.points.iter().step_by(3) {
            for q in other.points.iter().step_by(3) {
                best = best.min((p[0] - q[0]).hypot(p[1] - q[1]));
            }
        }
        best
    }
}

/// A scene and its noise.
pub struct AttemptScene {
    /// The fibres as they truly lie.
    pub fibres: Vec<SceneFibre>,
    /// Fibres not seen while set (under the grippers), by index.
    pub hidden: Vec<bool>,
    /// Decides the layout and the noise.
    rng: ChaCha8Rng,
    /// Largest jitter of a reported skeleton (px).
    pub jitter_px: f64,
}

impl AttemptScene {
    /// `n` fibres (fewer when they cannot be placed apart), from `seed`.
    pub fn new(seed: u64, n: usize, jitter_px: f64) -> AttemptScene {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut fibres: Vec<SceneFibre> = Vec::new();
        for _ in 0..n * 200 {
            if fibres.len() == n {
                break;
            }
            let f = random_fibre(&mut rng);
            if fibres.iter().all(|g| g.gap(&f) >= SEPARATION) {
                fibres.push(f);
            }
        }
        AttemptScene {
            hidden: vec![false; fibres.len()],
            fibres,
            rng,
            jitter_px,
        }
    }

    /// The scene's random numbers, for the caller's choices.
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Removes fibre `i` (lifted).
    pub fn remove(&mut self, i: usize) {
        self.fibres.remove(i);
        self.hidden.remove(i);
    }

    /// The frame the analysis would report, and the index of the fibre of
    /// each object.
    pub fn frame(&mut self) -> (AnalysisResult, Vec<usize>) {
        let mut objects = Vec::new();
        let mut truth = Vec::new();
        for i in 0..self.fibres.len() {
            if self.hidden[i] {
                continue;
            }
            let j = self.jitter_px;
            let mut seen = self.fibres[i].clone();
            let turn = self.rng.gen_range(-0.2f64..=0.2).to_radians();
            let shift = [self.rng.gen_range(-j..=j), self.rng.gen_range(-j..=j)];
            seen.moved(&Rigid::about(turn, seen.middle(), shift));
            // One vertex is 2 px of centreline: the skeleton's ends come and
            // go by that much, moving its centre by up to about a pixel.
            let trim = [self.rng.gen_range(0..2usize), self.rng.gen_range(0..2usize)];
            let n = seen.points.len();
            seen.points = seen.points[trim[0]..n - trim[1]].to_vec();
            objects.push(object(&seen));
            truth.push(i);
        }
        for (k, o) in objects.iter_mut().enumerate() {
            o.id = k as u32;
        }
        let result = AnalysisResult {
            schema: SCHEMA.to_string(),
            width: WIDTH,
            height: HEIGHT,
            um_per_px: UM_PER_PX,
            params: serde_json::Value::Null,
            ring: None,
            objects,
            timing_ms: Timing::default(),
            width_reference: None,
        };
        (result, truth)
    }
}

/// A gently curved fibre of 1–4 mm somewhere well inside the frame.
fn random_fibre(rng: &mut ChaCha8Rng) -> SceneFibre {
    let len = rng.gen_range(1000.0..4000.0) / UM_PER_PX;
    let bend = rng.gen_range(-40.0f64..40.0).to_radians();
    let mut dir = rng.gen_range(0.0..std::f64::consts::TAU);
    let n = (len / 2.0).ceil() as usize;
    let mut pts = vec![[0.0, 0.0]];
    for _ in 0..n {
        dir += bend / n as f64;
        let l = pts[pts.len() - 1];
        pts.push([l[0] + 2.0 * dir.cos(), l[1] + 2.0 * dir.sin()]);
    }
    let margin = len / 2.0 + 250.0;
    let at = [
        rng.gen_range(margin..WIDTH as f64 - margin),
        rng.gen_range(margin..HEIGHT as f64 - margin),
    ];
    let mid = pts[pts.len() / 2];
    for p in &mut pts {
        *p = [p[0] - mid[0] + at[0], p[1] - mid[1] + at[1]];
    }
    let status = match rng.gen_range(0..10) {
        0..=5 => Status::Graspable,
        6..=7 => Status::NoGraspPoints,
        _ => Status::TooClose,
    };
    SceneFibre {
        points: pts,
        status,
    }
}

/// The fibre as the analysis reports it: its centreline as an 8-connected
/// one-pixel skeleton, in order.
fn object(f: &SceneFibre) -> FibreObject {
    let mut px: Vec<[u32; 2]> = Vec::new();
    for w in f.points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let steps = ((b[0] - a[0]).hypot(b[1] - a[1]) * 4.0).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let p = [
                (a[0] + t * (b[0] - a[0])).round().max(0.0) as u32,
                (a[1] + t * (b[1] - a[1])).round().max(0.0) as u32,
            ];
            if px.last() != Some(&p) {
                px.push(p);
            }
        }
    }
    let bbox = px.iter().fold([u32::MAX, u32::MAX, 0, 0], |b, p| {
        [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ]
    });
    let length: f64 = f
        .points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let area = px.len() as u32 * 3;
    FibreObject {
        length_um: Some(length * UM_PER_PX),
        curl: Some(0.05),
        clearance_um: Some(600.0),
        width_um: Some(35.0),
        ..FibreObject::new(0, f.status, bbox, area, px)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fibres_are_placed_apart_and_hidden_ones_are_not_reported() {
        let mut s = AttemptScene::new(4, 20, 0.5);
        assert_eq!(s.fibres.len(), 20);
        s.hidden[3] = true;
        let (r, truth) = s.frame();
        assert_eq!(r.objects.len(), 19);
        assert!(!truth.contains(&3));
        assert!(r.objects.iter().all(|o| o.skeleton_px.len() > 80));
    }
}
