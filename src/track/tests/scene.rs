//! Synthetic sequences of analysed frames whose fibres have known identities:
//! realistic fibres (1–4 mm at 11 µm/px, gently curved, kept apart as the
//! analysis would see them) that drift, turn with the table, are grasped,
//! pipetted in, hidden, and flicker in status.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::contract::{AnalysisResult, FibreObject, Ring, Status, Timing, SCHEMA};
use crate::track::Rigid;

pub const CENTER: [f64; 2] = [1226.0, 1028.0];
pub const RING_RADIUS: f64 = 727.0;
pub const UM_PER_PX: f64 = 11.0;
/// Closest approach of two fibres when placed (px).
const SEPARATION: f64 = 24.0;

#[derive(Debug, Clone)]
pub struct TrueFibre {
    /// Identity in the scene, never reused.
    pub truth: usize,
    /// The true centreline, px.
    pub points: Vec<[f64; 2]>,
    pub status: Status,
    /// Not seen in frames while set (e.g. under a gripper).
    pub hidden: bool,
}

pub struct Scene {
    pub fibres: Vec<TrueFibre>,
    next_truth: usize,
    pub rng: ChaCha8Rng,
}

/// A frame as analysed, and the true identity of each object.
pub struct Frame {
    pub result: AnalysisResult,
    pub truth: Vec<usize>,
}

impl Scene {
    /// A scene of `n` fibres (fewer only if they cannot be placed apart).
    pub fn new(seed: u64, n: usize) -> Scene {
        let mut s = Scene {
            fibres: Vec::new(),
            next_truth: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        };
        for _ in 0..n {
            s.add_fibre();
        }
        assert_eq!(s.fibres.len(), n, "seed {seed}: could not place {n} fibres");
        s
    }

    /// Pipettes one fibre in at a free place; its truth id, if it fits.
    pub fn add_fibre(&mut self) -> Option<usize> {
        for _ in 0..3000 {
            let points = random_centreline(&mut self.rng);
            let clear = self
                .fibres
                .iter()
                .all(|f| min_distance(&f.points, &points) >= SEPARATION);
            if clear {
                let status = random_status(&mut self.rng);
                let truth = self.next_truth;
                self.next_truth += 1;
                self.fibres.push(TrueFibre {
                    truth,
                    points,
                    status,
                    hidden: false,
                });
                return Some(truth);
            }
        }
        None
    }

    /// Grasps (removes) a fibre.
    pub fn remove(&mut self, truth: usize) {
        self.fibres.retain(|f| f.truth != truth);
    }

    pub fn set_hidden(&mut self, truth: usize, hidden: bool) {
        for f in &mut self.fibres {
            if f.truth == truth {
                f.hidden = hidden;
            }
        }
    }

    /// Each fibre moves on its own by up to `max_px` and turns by up to
    /// half a degree about its middle.
    pub fn drift(&mut self, max_px: f64) {
        for f in &mut self.fibres {
            let d: f64 = self.rng.gen_range(0.0..=max_px);
            let a: f64 = self.rng.gen_range(0.0..std::f64::consts::TAU);
            let turn: f64 = self.rng.gen_range(-0.5f64..0.5).to_radians();
            let mid = f.points[f.points.len() / 2];
            let m = Rigid::about(turn, mid, [d * a.cos(), d * a.sin()]);
            for p in &mut f.points {
                *p = m.apply(*p);
            }
        }
    }

    /// The whole scene moves (a turn of the table).
    pub fn turn(&mut self, m: &Rigid) {
        for f in &mut self.fibres {
            for p in &mut f.points {
                *p = m.apply(*p);
            }
        }
    }

    /// With probability `p` per fibre, the analysis changes its mind about
    /// the status.
    pub fn flicker(&mut self, p: f64) {
        for f in &mut self.fibres {
            if self.rng.gen_bool(p) {
                f.status = random_status(&mut self.rng);
            }
        }
    }

    /// The frame the analysis would report.
    pub fn frame(&self) -> Frame {
        let mut objects: Vec<(FibreObject, usize)> = self
            .fibres
            .iter()
            .filter(|f| !f.hidden)
            .map(|f| (object(f), f.truth))
            .collect();
        // The paper's step-1 order: top-most, then left-most first pixel.
        objects.sort_by_key(|(o, _)| {
            o.skeleton_px
                .iter()
                .map(|p| (p[1], p[0]))
                .min()
                .unwrap_or((0, 0))
        });
        let truth = objects.iter().map(|(_, t)| *t).collect();
        let objects = objects
            .into_iter()
            .enumerate()
            .map(|(i, (mut o, _))| {
                o.id = i as u32;
                o
            })
            .collect();
        Frame {
            result: AnalysisResult {
                schema: SCHEMA.to_string(),
                width: 2452,
                height: 2056,
                um_per_px: UM_PER_PX,
                params: serde_json::Value::Null,
                ring: Some(Ring {
                    center_px: CENTER,
                    inner_radius_px: RING_RADIUS,
                }),
                objects,
                timing_ms: Timing::default(),
                width_reference: None,
            },
            truth,
        }
    }
}

fn random_status(rng: &mut ChaCha8Rng) -> Status {
    match rng.gen_range(0..100) {
        0..=39 => Status::Graspable,
        40..=59 => Status::NoGraspPoints,
        60..=74 => Status::TooClose,
        75..=84 => Status::TooShort,
        85..=94 => Status::Overlapping,
        _ => Status::TooLong,
    }
}

/// A gently curved centreline 1–4 mm long, wholly inside the ring even after
/// any turn about its centre.
fn random_centreline(rng: &mut ChaCha8Rng) -> Vec<[f64; 2]> {
    let len = rng.gen_range(1000.0..4000.0) / UM_PER_PX;
    let bend = rng.gen_range(-50.0f64..50.0).to_radians();
    let mut dir = rng.gen_range(0.0..std::f64::consts::TAU);
    let step = 2.0;
    let n = (len / step).ceil() as usize;
    let mut pts = vec![[0.0, 0.0]];
    for _ in 0..n {
        dir += bend / n as f64;
        let l = pts[pts.len() - 1];
        pts.push([l[0] + step * dir.cos(), l[1] + step * dir.sin()]);
    }
    let reach = RING_RADIUS - 40.0 - len / 2.0;
    let (r, a) = (
        reach * rng.gen_range(0.0f64..1.0).sqrt(),
        rng.gen_range(0.0..std::f64::consts::TAU),
    );
    let mid = pts[pts.len() / 2];
    let at = [CENTER[0] + r * a.cos(), CENTER[1] + r * a.sin()];
    for p in &mut pts {
        *p = [p[0] - mid[0] + at[0], p[1] - mid[1] + at[1]];
    }
    pts
}

fn min_distance(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for p in a.iter().step_by(3) {
        for q in b.iter().step_by(3) {
            best = best.min((p[0] - q[0]).hypot(p[1] - q[1]));
        }
    }
    best
}

/// The fibre as the analysis reports it: its centreline rasterised into an
/// 8-connected one-pixel skeleton (ordered for single fibres, in raster
/// order for clusters).
pub fn object(f: &TrueFibre) -> FibreObject {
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
    // Drop corner pixels: a pixel whose neighbours touch each other.
    let mut thin: Vec<[u32; 2]> = Vec::with_capacity(px.len());
    for i in 0..px.len() {
        if i > 0 && i + 1 < px.len() {
            let (p, n) = (thin[thin.len() - 1], px[i + 1]);
            if p[0].abs_diff(n[0]) <= 1 && p[1].abs_diff(n[1]) <= 1 {
                continue;
            }
        }
        thin.push(px[i]);
    }
    if !f.status.is_single_fibre() {
        thin.sort_by_key(|p| (p[1], p[0]));
    }
    let bbox = thin.iter().fold([u32::MAX, u32::MAX, 0, 0], |b, p| {
        [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ]
    });
    let single = f.status.is_single_fibre();
    let length: f64 = f
        .points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    let area = thin.len() as u32 * 3;
    FibreObject {
        length_um: single.then_some(length * UM_PER_PX),
        curl: single.then_some(0.05),
        clearance_um: single.then_some(600.0),
        width_um: single.then_some(35.0),
        ..FibreObject::new(0, f.status, bbox, area, thin)
    }
}
