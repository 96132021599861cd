//! The simulated camera: synthetic frames made on the fly, at a frame rate,
//! so `serve` runs a complete demo with no camera and no files.
//!
//! Two modes (`[source.sim] mode`):
//! - `drift` (the default): one persistent scene that drifts slowly, now and
//!   then turns with the rotary table, and whose fibres come and go
//!   (`drift`), drawn cheaply (`paint`: the ring and light once, per
//!   frame only the fibres and a shifted noise field), so that track ids,
//!   `stable_frames` and `stage_move` can be tried as on the bench;
//! - `scenes`: an unrelated scene per frame from the project's generator
//!   ([`synth::render`], the same the evaluation uses); it costs a full
//!   render per frame, and no track survives two frames.
//!
//! A drifting scene may also sit on a simulated stage ([`SimStage`], moved
//! by the protocol's `sim_jog`): the stage at `s` µm moves the fibres and
//! trash by `A⁻¹·s` px, with `A` the configured true map
//! (`stage_px_to_um`), so that `fibregrasp calibrate` can be tried. The ring
//! and the light, drawn once, stay where they are.

use std::time::{Duration, Instant, SystemTime};

use super::pace::Pacer;
use super::{Frame, FrameSource, Next, SourceState};
use crate::config::{SimConfig, SimMode};
use crate::mat2::{self, Mat2};
use crate::synth;

mod drift;
pub mod grasp;
mod paint;
pub mod place;
mod playing;
pub mod stage;

use drift::DriftScene;
pub use grasp::SimGrasp;
pub use place::SimPlace;
pub use stage::SimStage;

/// The simulated camera's cells that the server may move, shared with a
/// drifting scene: its stage (`sim_jog`) and its grasps (`sim_grasp`).
#[derive(Debug, Clone, Default)]
pub struct SimCells {
    /// The stage the scene sits on.
    pub stage: SimStage,
    /// The grasps the scene plays.
    pub grasp: SimGrasp,
    /// The put-downs the scene plays (`sim_place`).
    pub place: SimPlace,
}

/// Weight of the newest frame in the mean render time.
const RENDER_MEAN_WEIGHT: f64 = 0.1;

/// Makes frames of the configured mode at the configured rate.
pub struct SimSource {
    /// Mode, seed, rates and the scenes' spec.
    cfg: SimConfig,
    /// When each frame is due (a schedule, so rendering time does not slow
    /// the rate while it is shorter than a frame's interval).
    pacer: Pacer,
    /// Sequence number of the next frame.
    next_seq: u64,
    /// The drifting scene, made on the first frame (on the acquisition
    /// thread, so that building the service stays quick).
    scene: Option<DriftScene>,
    /// Mean time to make a frame (ms), for `status`: when it nears the
    /// frame interval, the rate cannot be held.
    render_ms: Option<f64>,
    /// The simulated stage the drifting scene sits on, when there is one.
    stage: Option<SimStage>,
    /// The inverse of the stage's true map (px per stage µm).
    stage_to_px: Mat2,
    /// Simulated grasps asked for by the server (`sim_grasp`), when the
    /// drifting scene has them.
    grasp: Option<SimGrasp>,
    /// Simulated put-downs asked for by the server (`sim_place`).
    place: Option<SimPlace>,
}

impl SimSource {
    /// A simulated camera of `cfg` (validated: `fps` positive).
    pub fn new(cfg: SimConfig) -> Self {
        SimSource {
            pacer: Pacer::new(Duration::from_secs_f64(1.0 / cfg.fps.max(1e-3))),
            // A singular map is refused by the configuration.
            stage_to_px: mat2::inverse(cfg.stage_map()).unwrap_or([[1.0, 0.0], [0.0, 1.0]]),
            cfg,
            next_seq: 0,
            scene: None,
            render_ms: None,
            stage: None,
            grasp: None,
            place: None,
        }
    }

    /// The same, playing the simulated grasps asked for in `grasp` (a
    /// drifting scene only).
    pub fn with_grasp(self, grasp: SimGrasp) -> Self {
        SimSource {
            grasp: Some(grasp),
            ..self
        }
    }

    /// The same, playing the simulated put-downs asked for in `place` (a
    /// drifting scene only).
    pub fn with_place(self, place: SimPlace) -> Self {
        SimSource {
            place: Some(place),
            ..self
        }
    }

    /// The same on the simulated `stage` (a drifting scene follows it; an
    /// unrelated scene per frame does not).
    pub fn on_stage(cfg: SimConfig, stage: SimStage) -> Self {
        SimSource {
            stage: Some(stage),
            ..SimSource::new(cfg)
        }
    }

    /// The configured frame rate.
    fn fps(&self) -> f64 {
        self.cfg.fps
    }

    fn render(&mut self, seq: u64) -> image::GrayImage {
        match self.cfg.mode {
            SimMode::Scenes => synth::render(&self.cfg.spec, self.cfg.seed.wrapping_add(seq)).image,
            SimMode::Drift => {
                let shift = match &self.stage {
                    Some(stage) => mat2::mul_vec(self.stage_to_px, stage.for_frame(seq)),
                    None => [0.0, 0.0],
                };
                let cfg = &self.cfg;
                let scene = self.scene.get_or_insert_with(|| DriftScene::new(cfg));
                if let Some(play) = self.grasp.as_ref().and_then(|g| g.take(seq)) {
                    scene.grasp(play);
                }
                if let Some(play) = self.place.as_ref().and_then(|p| p.take(seq)) {
                    scene.place(play);
                }
                scene.next_image(shift)
            }
        }
    }
}

impl FrameSource for SimSource {
    fn describe(&self) -> String {
        let s = &self.cfg.spec;
        let what = match self.cfg.mode {
            SimMode::Drift => format!(
                "one drifting scene of {}-{} fibres",
                s.fibres_min, s.fibres_max
            ),
            SimMode::Scenes => format!(
                "a new scene of {}-{} fibres per frame",
                s.fibres_min, s.fibres_max
            ),
        };
        format!(
            "simulated camera, {}x{} px, {what}, {:.3} fps, seed {}",
            s.width,
            s.height,
            self.fps(),
            self.cfg.seed
        )
    }

    fn next(&mut self) -> Next {
        if !self.pacer.wait() {
            return Next::Waiting;
        }
        let seq = self.next_seq;
        self.next_seq += 1;
        let started = Instant::now();
        let image = self.render(seq);
        let ms = started.elapsed().as_secs_f64() * 1e3;
        // The first drift frame also builds the scene: not a frame's cost.
        if seq > 0 || self.cfg.mode == SimMode::Scenes {
            self.render_ms = Some(match self.render_ms {
                Some(m) => m + RENDER_MEAN_WEIGHT * (ms - m),
                None => ms,
            });
        }
        Next::Frame(Frame {
            seq,
            captured: SystemTime::now(),
            image,
        })
    }

    fn state(&self) -> SourceState {
        SourceState::Running
    }

    /// The mode, the configured rate (`fps`; the rate achieved is the hub's
    /// `frames.fps_measured`), the mean time to make a frame, and for a
    /// drifting scene what it did.
    fn stats(&self) -> serde_json::Value {
        let mode = match self.cfg.mode {
            SimMode::Drift => "drift",
            SimMode::Scenes => "scenes",
        };
        let mut v = serde_json::json!({
            "mode": mode,
            "fps": self.fps(),
            "render_ms": self.render_ms,
        });
        if let Some(scene) = &self.scene {
            let e = scene.events();
            v["fibres"] = scene.long_fibres().into();
            v["drift_px"] = serde_json::json!(scene.offset());
            v["turns"] = e.turns.into();
            v["last_turn_deg"] = e.last_turn_deg.into();
            v["arrived"] = e.arrived.into();
            v["left"] = e.left.into();
            v["grasps"] = e.grasps.into();
            v["placed"] = e.placed.into();
        }
        if let Some(stage) = &self.stage {
            let (at, jogs) = stage.position();
            v["stage_um"] = serde_json::json!(at);
            v["stage_jogs"] = jogs.into();
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::SceneSpec;

    fn small(mode: SimMode, fps: f64) -> SimConfig {
        SimConfig {
            mode,
            seed: 5,
            fps,
            spec: SceneSpec {
                width: 200,
                height: 160,
                ring: false,
                fibres_min: 2,
                fibres_max: 2,
                ..SceneSpec::default()
            },
            ..SimConfig::default()
        }
    }

    fn frame(s: &mut SimSource) -> Frame {
        match s.next() {
            Next::Frame(f) => f,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn scenes_mode_gives_the_generators_scenes_numbered_from_zero() {
        let cfg = small(SimMode::Scenes, 1000.0);
        let mut s = SimSource::new(cfg.clone());
        for want in 0..3 {
            let f = frame(&mut s);
            assert_eq!(f.seq, want);
            assert_eq!(f.image, synth::render(&cfg.spec, 5 + want).image);
        }
        assert_eq!(s.stats()["mode"], "scenes");
    }

    #[test]
    fn drift_mode_is_the_default_and_its_frames_change_little() {
        assert_eq!(SimConfig::default().mode, SimMode::Drift);
        let mut s = SimSource::new(small(SimMode::Drift, 1000.0));
        let (a, b) = (frame(&mut s), frame(&mut s));
        assert_eq!((a.seq, b.seq), (0, 1));
        // The same scene drawn again with new noise: close, not equal.
        let diff: f64 = a
            .image
            .pixels()
            .zip(b.image.pixels())
            .map(|(p, q)| (p[0] as f64 - q[0] as f64).abs())
            .sum::<f64>()
            / (200.0 * 160.0);
        assert!(diff > 0.0 && diff < 5.0, "{diff}");
        let st = s.stats();
        assert_eq!(st["mode"], "drift");
        assert!(st["fibres"].as_u64().is_some_and(|n| n >= 1), "{st}");
        assert_eq!(st["fps"], 1000.0);
        assert!(s.describe().contains("drifting"), "{}", s.describe());
    }

    #[test]
    fn a_jog_of_the_stage_moves_the_scene_by_the_inverse_of_the_true_map() {
        // A map turned by 30°, 10 µm/px, mirrored: the stage at s shows the
        // scene moved by A⁻¹·s px.
        let (sin, cos) = 30f64.to_radians().sin_cos();
        let a = [[10.0 * cos, 10.0 * sin], [10.0 * sin, -10.0 * cos]];
        let mut cfg = small(SimMode::Drift, 1000.0);
        cfg.drift_um_per_s = 0.0;
        cfg.turn_every_s = 0.0;
        cfg.churn_every_s = 0.0;
        cfg.stage_px_to_um = Some(a);
        let stage = SimStage::new();
        let (mut still, mut moved) = (
            SimSource::new(cfg.clone()),
            SimSource::on_stage(cfg.clone(), stage.clone()),
        );
        let want = [7.0, -4.0];
        let jogged = stage.jog(mat2::mul_vec(a, want)).unwrap();
        assert_eq!(jogged.shown_from_seq, 0);
        let (f0, f1) = (frame(&mut still), frame(&mut moved));
        // The same frame's fibres (its noise stays in place) 7 px right and
        // 4 up: of the shifts within 10 px, that one matches the signal above
        // the background best, by far.
        let fg = |img: &image::GrayImage, x: i64, y: i64| -> f64 {
            if x < 0 || y < 0 || x >= 200 || y >= 160 {
                return 0.0;
            }
            let v = img.get_pixel(x as u32, y as u32)[0] as f64;
            if v > 60.0 {
                v
            } else {
                0.0
            }
        };
        let mismatch = |dx: i64, dy: i64| -> f64 {
            let mut diff = 0.0;
            for y in 0..160i64 {
                for x in 0..200i64 {
                    diff += (fg(&f0.image, x, y) - fg(&f1.image, x + dx, y + dy)).abs();
                }
            }
            diff
        };
        let mut tries: Vec<((i64, i64), f64)> = (-10..=10)
            .flat_map(|dx| (-10..=10).map(move |dy| (dx, dy)))
            .map(|(dx, dy)| ((dx, dy), mismatch(dx, dy)))
            .collect();
        tries.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert_eq!(tries[0].0, (7, -4), "{:?}", &tries[..3]);
        assert!(tries[0].1 < 0.5 * tries[1].1, "{:?}", &tries[..3]);
        assert_eq!(
            moved.stats()["stage_um"],
            serde_json::json!(mat2::mul_vec(a, want))
        );
        assert!(still.stats().get("stage_um").is_none());
    }

    #[test]
    fn cheap_frames_come_at_the_configured_rate() {
        // 64x64 px frames cost microseconds: the schedule alone sets the rate.
        let mut cfg = small(SimMode::Drift, 40.0);
        cfg.spec.width = 64;
        cfg.spec.height = 64;
        cfg.spec.fibres_min = 0;
        cfg.spec.fibres_max = 0;
        let mut s = SimSource::new(cfg);
        // The first frame builds the scene and the second comes at once
        // (a late schedule restarts): the steady rate is measured after them.
        frame(&mut s);
        frame(&mut s);
        let start = Instant::now();
        let n = 12;
        for _ in 0..n {
            frame(&mut s);
        }
        // The clock starts up to one interval after the second frame was
        // due (a busy machine wakes this thread late, and the schedule keeps
        // its slot): n frames span at least n - 1 intervals from the start.
        let rate = (n - 1) as f64 / start.elapsed().as_secs_f64();
        // Never faster than configured; slower only by the sleeps' slack.
        assert!(rate <= 40.0 * 1.02, "{rate} fps");
        assert!(rate > 20.0, "{rate} fps");
    }
}
