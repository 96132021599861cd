//! The drifting scene: one layout from the generator that lives on from
//! frame to frame as the bench's well does. It drifts slowly about where it
//! started, now and then the rotary table turns it about the well's centre,
//! and fibres leave or arrive at the rim. Everything is drawn from the seed
//! and the frame number, so a run is reproducible.

use image::GrayImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::grasp::GraspPlay;
use super::paint::Painter;
use super::place::PlacePlay;
use super::playing::Playing;
use crate::config::SimConfig;
use crate::synth::{self, FibreKind, FibreShape, Layout, SceneSpec};

/// Half the reach of the drift along each axis (µm): the scene stays within
/// twice this of where it started.
const DRIFT_RANGE_UM: f64 = 250.0;

/// Ratio of the drift's two frequencies: irrational, so the path never
/// repeats exactly.
const DRIFT_RATIO: f64 = 0.618_034;

/// What changed in the scene since it started, for `status`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Events {
    /// Turns of the table.
    pub turns: u64,
    /// The last turn (degrees, counter-clockwise in the image), 0 before the first.
    pub last_turn_deg: f64,
    /// Fibres that arrived.
    pub arrived: u64,
    /// Fibres that left.
    pub left: u64,
    /// Simulated grasps played.
    pub grasps: u64,
    /// Simulated put-downs played.
    pub placed: u64,
}

/// The scene's slow wandering: a Lissajous path about the start, whose
/// fastest speed is the configured one.
#[derive(Debug, Clone, Copy)]
struct Wander {
    /// Reach of the path (px).
    range: f64,
    /// Angular frequencies of x and y (rad per frame).
    omega: [f64; 2],
    /// Phases of x and y (rad).
    phase: [f64; 2],
}

impl Wander {
    /// Where the scene is at frame `n`, relative to frame 0 (px).
    fn at(&self, n: u64) -> [f64; 2] {
        let t = n as f64;
        [0, 1]
            .map(|k| self.range * ((self.omega[k] * t + self.phase[k]).sin() - self.phase[k].sin()))
    }
}

/// A persistent scene and its renderer.
pub(crate) struct DriftScene {
    /// The generator's spec (sizes, scale, fibre count range).
    spec: SceneSpec,
    /// The fibres and trash where they are before this frame's drift.
    layout: Layout,
    /// Draws a frame of the layout.
    painter: Painter,
    /// Decides the turns, the comings and goings, and the noise offsets.
    rng: ChaCha8Rng,
    /// The next frame's number.
    frame: u64,
    /// The drift.
    wander: Wander,
    /// Chance of a turn in a frame.
    turn_chance: f64,
    /// Largest turn (degrees).
    turn_deg: f64,
    /// Chance of a fibre leaving or arriving in a frame.
    churn_chance: f64,
    /// Centre of the well (image px), about which the table turns.
    centre: [f64; 2],
    /// Radius of the well (px): new fibres arrive inside it, near its rim.
    radius: f64,
    /// What happened so far.
    events: Events,
    /// A simulated grasp being played, if any.
    playing: Option<Playing>,
    /// A grasp asked for, started with the next frame.
    grasp_next: Option<GraspPlay>,
    /// A put-down asked for, shown from the next frame.
    place_next: Option<PlacePlay>,
}

/// Chance per frame of an event that comes on average every `every_s` s.
fn chance(every_s: f64, fps: f64) -> f64 {
    if every_s > 0.0 {
        (1.0 / (every_s * fps)).min(1.0)
    } else {
        0.0
    }
}

impl DriftScene {
    /// The scene of `cfg`: its layout, its backdrop and noise field (about
    /// the cost of one full render).
    pub(crate) fn new(cfg: &SimConfig) -> Self {
        let spec = cfg.spec.clone();
        let layout = synth::generate(&spec, cfg.seed);
        let painter = Painter::new(&spec, &layout, cfg.seed);
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0xD81F_7000);
        let range = DRIFT_RANGE_UM / spec.um_per_px;
        let fastest_px_per_frame = cfg.drift_um_per_s / spec.um_per_px / cfg.fps;
        // The path's speed peaks at range · |ω|.
        let omega0 = fastest_px_per_frame / (range * (1.0 + DRIFT_RATIO * DRIFT_RATIO).sqrt());
        let tau = std::f64::consts::TAU;
        let wander = Wander {
            range,
            omega: [omega0, omega0 * DRIFT_RATIO],
            phase: [rng.gen_range(0.0..tau), rng.gen_range(0.0..tau)],
        };
        let (w, h) = (layout.width as f64, layout.height as f64);
        let (centre, radius) = match &layout.ring {
            Some(r) => (r.center, r.inner_radius),
            None => ([(w - 1.0) / 2.0, (h - 1.0) / 2.0], w.min(h) / 2.0),
        };
        DriftScene {
            turn_chance: chance(cfg.turn_every_s, cfg.fps),
            turn_deg: cfg.turn_deg,
            churn_chance: chance(cfg.churn_every_s, cfg.fps),
            spec,
            layout,
            painter,
            rng,
            frame: 0,
            wander,
            centre,
            radius,
            events: Events::default(),
            playing: None,
            grasp_next: None,
            place_next: None,
        }
    }

    /// The next frame: the scene's changes for it, then its image, with
    /// the scene moved by `stage_px` besides its drift (where the simulated
    /// stage put it).
    pub(crate) fn next_image(&mut self, stage_px: [f64; 2]) -> GrayImage {
        let n = self.frame;
        self.frame += 1;
        let drift = self.wander.at(n);
        let offset = [drift[0] + stage_px[0], drift[1] + stage_px[1]];
        if let Some(play) = self.place_next.take() {
            if play.play(&mut self.layout.fibres, offset).is_some() {
                self.events.placed += 1;
            }
        }
        if let Some(play) = self.grasp_next.take() {
            self.playing = Playing::start(
                play,
                &self.layout.fibres,
                offset,
                self.layout.width as f64,
                self.spec.um_per_px,
            );
            self.events.grasps += self.playing.is_some() as u64;
        }
        if n > 0 {
            if self.rng.gen_bool(self.turn_chance) {
                self.turn(offset);
            }
            // No fibre comes or goes during a grasp: the play knows its
            // target by its place in the layout.
            if self.rng.gen_bool(self.churn_chance) && self.playing.is_none() {
                self.churn(offset);
            }
        }
        let jaws = match &mut self.playing {
            Some(p) => p
                .step(&mut self.layout.fibres, self.spec.um_per_px)
                .then_some(p.jaws),
            None => None,
        };
        if jaws.is_none() {
            self.playing = None;
        }
        let noise_at = [
            self.rng.gen_range(0..self.layout.width as usize),
            self.rng.gen_range(0..self.layout.height as usize),
        ];
        let mut image =
            self.painter
                .paint(&self.layout.fibres, &self.layout.specks, offset, noise_at);
        if let Some(jaws) = jaws {
            self.painter.occlude(&mut image, &jaws);
        }
        image
    }

    /// Plays `play` from the next frame on (see [`super::grasp`]).
    pub(crate) fn grasp(&mut self, play: GraspPlay) {
        self.grasp_next = Some(play);
    }

    /// Plays the put-down `play` in the next frame (see [`super::place`]).
    pub(crate) fn place(&mut self, play: PlacePlay) {
        self.place_next = Some(play);
    }

    /// What happened so far.
    pub(crate) fn events(&self) -> Events {
        self.events
    }

    /// Fibres of 1 mm or more in the scene now.
    pub(crate) fn long_fibres(&self) -> usize {
        self.layout
            .fibres
            .iter()
            .filter(|f| f.kind != FibreKind::Fine)
            .count()
    }

    /// The drift so far (px).
    pub(crate) fn offset(&self) -> [f64; 2] {
        self.wander.at(self.frame.saturating_sub(1))
    }

    /// Turns everything about the well's centre, where it is seen now
    /// (`offset` is the drift of the frame).
    fn turn(&mut self, offset: [f64; 2]) {
        let size = self
            .rng
            .gen_range(self.turn_deg / 3.0..=self.turn_deg.max(1e-9));
        let deg = if self.rng.gen_bool(0.5) { size } else { -size };
        self.rotate(deg, offset);
        self.events.turns += 1;
        self.events.last_turn_deg = deg;
        tracing::info!(
            degrees = deg,
            centre_px = ?self.centre,
            "simulated camera: the table turned"
        );
    }

    /// Rotates the layout by `deg` about the well's centre as seen with `offset`.
    fn rotate(&mut self, deg: f64, offset: [f64; 2]) {
        // In the layout's own coordinates the well's centre is where the
        // drift has not yet moved it.
        let about = [self.centre[0] - offset[0], self.centre[1] - offset[1]];
        for f in &mut self.layout.fibres {
            *f = f.transformed(0.0, 0.0, deg, about);
        }
        let (s, c) = deg.to_radians().sin_cos();
        for sp in &mut self.layout.specks {
            let (x, y) = (sp.center[0] - about[0], sp.center[1] - about[1]);
            sp.center = [about[0] + c * x - s * y, about[1] + s * x + c * y];
        }
    }

    /// A fibre leaves, or a new one arrives at the rim, keeping the count of
    /// long fibres within the spec's range.
    fn churn(&mut self, offset: [f64; 2]) {
        let n = self.long_fibres();
        let (lo, hi) = (
            self.spec.fibres_min.min(self.spec.fibres_max) as usize,
            self.spec.fibres_max.max(self.spec.fibres_min) as usize,
        );
        let arrive = if n <= lo {
            true
        } else if n >= hi {
            false
        } else {
            self.rng.gen_bool(0.5)
        };
        if arrive {
            if let Some(f) = self.newcomer(offset) {
                self.layout.fibres.push(f);
                self.events.arrived += 1;
            }
        } else {
            let long: Vec<usize> = (0..self.layout.fibres.len())
                .filter(|&i| self.layout.fibres[i].kind != FibreKind::Fine)
                .collect();
            if !long.is_empty() {
                let i = long[self.rng.gen_range(0..long.len())];
                self.layout.fibres.remove(i);
                self.events.left += 1;
            }
        }
    }

    /// A new fibre from the generator, laid inside the well near its rim
    /// where it overlaps no other fibre's box (the best of a few tries).
    fn newcomer(&mut self, offset: [f64; 2]) -> Option<FibreShape> {
        let one = SceneSpec {
            fibres_min: 1,
            fibres_max: 1,
            ring: false,
            fines: false,
            trash: false,
            hard_cases: false,
            ..self.spec.clone()
        };
        let seed = self.rng.gen();
        let fibre = synth::generate(&one, seed).fibres.into_iter().next()?;
        let boxes: Vec<[f64; 4]> = self.layout.fibres.iter().map(bounds).collect();
        let mid = centroid(&fibre);
        let mut best: Option<(usize, FibreShape)> = None;
        for _ in 0..8 {
            let angle = self.rng.gen_range(0.0..std::f64::consts::TAU);
            let rho = self.radius * self.rng.gen_range(0.65..0.85);
            // Where it should appear in the image, then in layout coordinates.
            let at = [
                self.centre[0] + rho * angle.cos() - offset[0],
                self.centre[1] + rho * angle.sin() - offset[1],
            ];
            let spin = self.rng.gen_range(0.0..360.0);
            let f = fibre.transformed(at[0] - mid[0], at[1] - mid[1], spin, mid);
            let b = bounds(&f);
            let hits = boxes.iter().filter(|o| overlap(o, &b, 10.0)).count();
            if best.as_ref().is_none_or(|(h, _)| hits < *h) {
                best = Some((hits, f));
            }
            if hits == 0 {
                break;
            }
        }
        best.map(|(_, f)| f)
    }
}

/// The mean of a fibre's vertices.
fn centroid(f: &FibreShape) -> [f64; 2] {
    let n = f.points.len().max(1) as f64;
    let (sx, sy) = f
        .points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    [sx / n, sy / n]
}

/// A fibre's bounding box `[x0, y0, x1, y1]`.
fn bounds(f: &FibreShape) -> [f64; 4] {
    f.points.iter().fold(
        [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        },
    )
}

/// Whether two boxes come closer than `gap`.
fn overlap(a: &[f64; 4], b: &[f64; 4], gap: f64) -> bool {
    a[0] - gap < b[2] && b[0] - gap < a[2] && a[1] - gap < b[3] && b[1] - gap < a[3]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> SimConfig {
        SimConfig {
            spec: SceneSpec {
                width: 400,
                height: 320,
                ring: false,
                fibres_min: 4,
                fibres_max: 6,
                ..SceneSpec::default()
            },
            ..SimConfig::default()
        }
    }

    #[test]
    fn the_drift_is_slow_bounded_and_starts_still() {
        let c = cfg();
        let s = DriftScene::new(&c);
        assert_eq!(s.wander.at(0), [0.0, 0.0]);
        let fastest = c.drift_um_per_s / c.spec.um_per_px / c.fps;
        let mut far: f64 = 0.0;
        for n in 0..20_000 {
            let (a, b) = (s.wander.at(n), s.wander.at(n + 1));
            let step = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            assert!(step <= fastest * 1.001, "frame {n}: {step} px");
            far = far.max(a[0].abs().max(a[1].abs()));
        }
        let range = DRIFT_RANGE_UM / c.spec.um_per_px;
        assert!(far <= 2.0 * range + 1e-9 && far > 0.5 * range, "{far}");
    }

    #[test]
    fn a_turn_rotates_the_scene_about_the_wells_centre_as_seen() {
        let mut s = DriftScene::new(&cfg());
        let offset = [3.0, -2.0];
        let seen = |s: &DriftScene| {
            let c = centroid(&s.layout.fibres[0]);
            [c[0] + offset[0], c[1] + offset[1]]
        };
        let before = seen(&s);
        s.rotate(90.0, offset);
        let after = seen(&s);
        let (c, d) = (s.centre, |p: [f64; 2]| {
            [p[0] - s.centre[0], p[1] - s.centre[1]]
        });
        let (b, a) = (d(before), d(after));
        // 90° counter-clockwise in image coordinates: (x, y) → (−y, x).
        assert!(
            (a[0] + b[1]).abs() < 0.01 && (a[1] - b[0]).abs() < 0.01,
            "{c:?} {b:?} {a:?}"
        );
    }

    #[test]
    fn fibres_come_and_go_within_the_count_range() {
        let mut c = cfg();
        c.churn_every_s = 1.0 / c.fps; // every frame
        c.turn_every_s = 0.0;
        let mut s = DriftScene::new(&c);
        for _ in 0..30 {
            s.next_image([0.0, 0.0]);
            let n = s.long_fibres();
            assert!((4..=7).contains(&n), "{n}");
        }
        let e = s.events();
        assert!(e.arrived > 0 && e.left > 0, "{e:?}");
        assert_eq!(e.turns, 0);
    }

    #[test]
    fn the_same_seed_gives_the_same_frames() {
        let mut c = cfg();
        c.turn_every_s = 0.5;
        c.churn_every_s = 0.5;
        let (mut a, mut b) = (DriftScene::new(&c), DriftScene::new(&c));
        for _ in 0..12 {
            assert_eq!(a.next_image([0.0, 0.0]), b.next_image([0.0, 0.0]));
        }
        assert_eq!(a.events(), b.events());
    }
}
