//! The simulated camera: synthetic scenes made on the fly, at a frame rate.
//! It is the built-in default source, so `serve` with no configuration runs a
//! complete demo with no camera and no files. The scenes come from the
//! project's generator ([`synth::render`]), the same the evaluation uses.

use std::time::{Duration, SystemTime};

use super::pace::Pacer;
use super::{Frame, FrameSource, Next, SourceState};
use crate::synth::{self, SceneSpec};

/// Makes one scene per frame; scene `n` is rendered from seed `seed + n`.
pub struct SimSource {
    /// What the scenes look like.
    spec: SceneSpec,
    /// Seed of the first scene.
    seed: u64,
    /// When each frame is due (a schedule, so rendering time does not slow the rate).
    pacer: Pacer,
    /// Sequence number of the next frame.
    next_seq: u64,
}

impl SimSource {
    /// A simulated camera; `fps` must be positive (the config validates it).
    pub fn new(spec: SceneSpec, seed: u64, fps: f64) -> Self {
        SimSource {
            spec,
            seed,
            pacer: Pacer::new(Duration::from_secs_f64(1.0 / fps.max(1e-3))),
            next_seq: 0,
        }
    }
}

impl FrameSource for SimSource {
    fn describe(&self) -> String {
        format!(
            "simulated camera, {}x{} px, {}-{} fibres per scene, {:.3} fps, seed {}",
            self.spec.width,
            self.spec.height,
            self.spec.fibres_min,
            self.spec.fibres_max,
            1.0 / self.pacer.interval().as_secs_f64(),
            self.seed
        )
    }

    fn next(&mut self) -> Next {
        if !self.pacer.wait() {
            return Next::Waiting;
        }
        let seq = self.next_seq;
        self.next_seq += 1;
        let image = synth::render(&self.spec, self.seed.wrapping_add(seq)).image;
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
    fn frames_are_numbered_from_zero_and_are_the_generators_scenes() {
        let spec = SceneSpec {
            width: 200,
            height: 160,
            ring: false,
            fibres_min: 2,
            fibres_max: 2,
            ..SceneSpec::default()
        };
        let mut s = SimSource::new(spec.clone(), 5, 1000.0);
        for want in 0..3 {
            match s.next() {
                Next::Frame(f) => {
                    assert_eq!(f.seq, want);
                    assert_eq!(f.image, synth::render(&spec, 5 + want).image);
                }
                other => panic!("{other:?}"),
            }
        }
    }
}
