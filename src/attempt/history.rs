//! The recent morphology of every tracked fibre, so that an attempt records
//! the fibre as the frames before the grasp saw it — each measure's median
//! over its last [`FRAMES_BEFORE`] frames with a morphology
//! ([`median_morphology`]) — rather than as the one frame before, where a
//! pixel step may read as a kink or a blur widen it.
//!
//! Bounded: at most [`FRAMES_BEFORE`] frames a track, and a track not seen
//! for [`FORGET_AFTER_FRAMES`] frames is forgotten (an attempt needs a
//! fibre seen now).

use std::collections::{HashMap, VecDeque};

use crate::analysis::morphology::median::median_morphology;
use crate::contract::{AnalysisResult, Morphology};

/// Frames before the grasp the record's morphology is the median of.
pub const FRAMES_BEFORE: usize = 9;

/// Frames after which a track not seen is forgotten.
pub const FORGET_AFTER_FRAMES: u64 = 50;

/// The last frames' morphologies of every track seen lately.
#[derive(Debug, Default)]
pub struct MorphologyHistory {
    /// By `track_id`: the frame it was last seen in, and its last
    /// [`FRAMES_BEFORE`] morphologies, oldest first.
    tracks: HashMap<u64, (u64, VecDeque<Morphology>)>,
}

impl MorphologyHistory {
    /// Takes frame `seq`'s tracked `result`; forgets the tracks not seen for
    /// [`FORGET_AFTER_FRAMES`] frames.
    pub fn observe(&mut self, seq: u64, result: &AnalysisResult) {
        for o in &result.objects {
            let (Some(id), Some(m)) = (o.track_id, &o.morphology) else {
                continue;
            };
            let (last, frames) = self
                .tracks
                .entry(id)
                .or_insert_with(|| (seq, VecDeque::with_capacity(FRAMES_BEFORE)));
            *last = seq;
            if frames.len() == FRAMES_BEFORE {
                frames.pop_front();
            }
            frames.push_back(m.clone());
        }
        self.tracks
            .retain(|_, (last, _)| seq.saturating_sub(*last) <= FORGET_AFTER_FRAMES);
    }

    /// The median morphology of `track_id` over its last frames; `None` if
    /// it had none lately.
    pub fn median(&self, track_id: u64) -> Option<Morphology> {
        let (_, frames) = self.tracks.get(&track_id)?;
        let frames: Vec<Morphology> = frames.iter().cloned().collect();
        median_morphology(&frames)
    }

    /// Tracks remembered now.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    /// Whether none is remembered.
    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{FibreObject, Status, WidthSpread};

    fn object(id: u64, l: f64) -> FibreObject {
        let mut o = FibreObject::new(0, Status::Graspable, [10, 10, 30, 12], 60, vec![]);
        o.track_id = Some(id);
        o.morphology = Some(Morphology {
            contour_um: l,
            projected_um: l,
            curl_index: 0.0,
            shape_factor_pct: 100.0,
            kinks: vec![],
            kink_classes: Default::default(),
            kink_index_per_mm: 0.0,
            width_um: WidthSpread {
                median: 30.0,
                p10: 28.0,
                p90: 32.0,
            },
        });
        o
    }

    #[test]
    fn the_median_is_over_the_last_frames_and_old_tracks_are_forgotten() {
        let mut h = MorphologyHistory::default();
        // Twelve frames: the first three (5000 µm) fall out of the last nine,
        // and of those one reads 1500.
        for seq in 0..12u64 {
            let l = match seq {
                0..=2 => 5000.0,
                7 => 1500.0,
                _ => 1000.0 + seq as f64,
            };
            h.observe(seq, &crate::contract::bench_frame(vec![object(1, l)]));
        }
        let m = h.median(1).unwrap();
        // Frames 3..=11 but 7: 1003..1011 without 1007, and 1500: median 1008.
        assert_eq!(m.contour_um, 1008.0);
        assert_eq!(h.median(2), None);
        h.observe(
            12 + FORGET_AFTER_FRAMES,
            &crate::contract::bench_frame(vec![]),
        );
        assert!(h.is_empty());
    }
}
