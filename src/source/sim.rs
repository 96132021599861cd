//! The simulated camera: synthetic scenes made on the fly, at a frame rate.
//! It is the built-in default source, so `serve` with no configuration runs a
//! complete demo with no camera and no files.

use std::time::{Duration, Instant, SystemTime};

use image::{GrayImage, Luma};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Frame, FrameSource, Next, SourceState};
use crate::config::SimSpec;

/// Makes one scene per frame; scene `n` is rendered from seed `seed + n`.
pub struct SimSource {
    /// What the scenes look like.
    spec: SimSpec,
    /// Seed of the first scene.
    seed: u64,
    /// Time between two frames.
    interval: Duration,
    /// Sequence number of the next frame.
    next_seq: u64,
    /// When the next frame is due (a schedule, so rendering time does not slow the rate).
    due: Instant,
}

impl SimSource {
    /// A simulated camera; `fps` must be positive (the config validates it).
    pub fn new(spec: SimSpec, seed: u64, fps: f64) -> Self {
        SimSource {
            spec,
            seed,
            interval: Duration::from_secs_f64(1.0 / fps.max(1e-3)),
            next_seq: 0,
            due: Instant::now(),
        }
    }
}

/// Renders one scene: a dark well inside a bright ring, with straight bright fibres.
///
/// A stand-in for the project's scene generator, which also knows the ground
/// truth; this one only has to be cheap and deterministic.
pub fn render_scene(spec: &SimSpec, seed: u64) -> GrayImage {
    let (w, h) = (spec.width, spec.height);
    let mut img = GrayImage::from_pixel(w, h, Luma([18]));
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let r_in = 0.45 * w.min(h) as f64;
    let r_out = r_in + 0.03 * w.min(h) as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // The ring: only the band's bounding box is visited.
    let (x0, x1) = (
        (cx - r_out).max(0.0) as u32,
        ((cx + r_out) as u32).min(w - 1),
    );
    let (y0, y1) = (
        (cy - r_out).max(0.0) as u32,
        ((cy + r_out) as u32).min(h - 1),
    );
    for y in y0..=y1 {
        for x in x0..=x1 {
            let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
            if d >= r_in && d <= r_out {
                img.put_pixel(x, y, Luma([210]));
            }
        }
    }
    for _ in 0..spec.fibres {
        let len = rng.gen_range(0.10..0.30) * w.min(h) as f64;
        let angle = rng.gen_range(0.0..std::f64::consts::PI);
        let rho = rng.gen_range(0.0..(r_in - len / 2.0 - 8.0).max(1.0));
        let phi = rng.gen_range(0.0..std::f64::consts::TAU);
        let (mx, my) = (cx + rho * phi.cos(), cy + rho * phi.sin());
        let (dx, dy) = (angle.cos(), angle.sin());
        let half_width: f64 = rng.gen_range(1.5..2.5);
        let steps = (len * 2.0) as i64;
        for i in 0..=steps {
            let t = i as f64 / 2.0 - len / 2.0;
            let (px, py) = (mx + t * dx, my + t * dy);
            let r = half_width.ceil() as i64;
            for oy in -r..=r {
                for ox in -r..=r {
                    if ((ox * ox + oy * oy) as f64) <= half_width * half_width {
                        let (x, y) = (px.round() as i64 + ox, py.round() as i64 + oy);
                        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                            img.put_pixel(x as u32, y as u32, Luma([170]));
                        }
                    }
                }
            }
        }
    }
    img
}

impl FrameSource for SimSource {
    fn describe(&self) -> String {
        format!(
            "simulated camera, {}x{} px, {} fibres per scene, {:.3} fps, seed {}",
            self.spec.width,
            self.spec.height,
            self.spec.fibres,
            1.0 / self.interval.as_secs_f64(),
            self.seed
        )
    }

    fn next(&mut self) -> Next {
        let now = Instant::now();
        if self.due > now {
            let wait = self.due - now;
            if wait > Duration::from_secs(1) {
                std::thread::sleep(Duration::from_secs(1));
                return Next::Waiting;
            }
            std::thread::sleep(wait);
        }
        let now = Instant::now();
        self.due = if now > self.due + self.interval {
            now + self.interval
        } else {
            self.due + self.interval
        };
        let seq = self.next_seq;
        self.next_seq += 1;
        let image = render_scene(&self.spec, self.seed.wrapping_add(seq));
        Next::Frame(Frame {
            seq,
            captured: SystemTime::now(),
            image,
        })
    }

    fn state(&self) -> SourceState {
        SourceState::Running
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_are_reproducible_and_differ_by_seed() {
        let spec = SimSpec {
            width: 400,
            height: 300,
            fibres: 5,
        };
        let a = render_scene(&spec, 3);
        assert_eq!(a.dimensions(), (400, 300));
        assert_eq!(a, render_scene(&spec, 3));
        assert_ne!(a, render_scene(&spec, 4));
        // Fibres are drawn: some pixels have the fibre grey level.
        assert!(a.pixels().any(|p| p[0] == 170));
    }

    #[test]
    fn frames_are_numbered_from_zero() {
        let spec = SimSpec {
            width: 64,
            height: 64,
            fibres: 1,
        };
        let mut s = SimSource::new(spec, 1, 1000.0);
        for want in 0..3 {
            match s.next() {
                Next::Frame(f) => assert_eq!(f.seq, want),
                other => panic!("{other:?}"),
            }
        }
    }
}
