//! The stage timings of one analysis: the wall time of each [`Stage`],
//! charged lap by lap (on one blob's own stopwatch when the blobs are
//! inspected on several threads, added up after), into the result's
//! `timing_ms.stages`.

use std::collections::BTreeMap;
use std::time::Instant;

/// A stage of the analysis as it is timed. Its [`Stage::name`] is its key
/// in the result's `timing_ms.stages`, which result documents, the
/// `analyze` command's output and the benches carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Stage {
    /// The background's flattening, the histogram and the threshold T.
    Threshold,
    /// The labelling at T grown down to the hysteresis level, and the
    /// hysteresis notes.
    Label,
    /// The ring and the region of interest.
    Ring,
    /// The division of blobs along their valleys.
    Valley,
    /// Trash removal by the Feret diameter, and the second look at the
    /// pieces of cut fibres.
    Trash,
    /// A blob's closing.
    Closing,
    /// A blob's thinning.
    Skeleton,
    /// The pruning of a blob's skeleton, and the overlap test on it.
    Prune,
    /// The ordered, smoothed centreline, its sub-pixel refinement and the
    /// extension to the tips.
    Centreline,
    /// The coarse and the half-maximum widths, and the double-width test.
    Width,
    /// Length, curl and clearance.
    Clearance,
    /// The grasp search.
    Grasp,
    /// A single fibre's morphology: its kinks and the width's spread.
    Morphology,
}

impl Stage {
    /// Every stage, in the order of [`Stage`]'s variants.
    const ALL: [Stage; 13] = [
        Stage::Threshold,
        Stage::Label,
        Stage::Ring,
        Stage::Valley,
        Stage::Trash,
        Stage::Closing,
        Stage::Skeleton,
        Stage::Prune,
        Stage::Centreline,
        Stage::Width,
        Stage::Clearance,
        Stage::Grasp,
        Stage::Morphology,
    ];

    /// The stage's key in `timing_ms.stages`.
    pub(super) fn name(self) -> &'static str {
        match self {
            Stage::Threshold => "threshold",
            Stage::Label => "label",
            Stage::Ring => "ring",
            Stage::Valley => "valley",
            Stage::Trash => "trash",
            Stage::Closing => "closing",
            Stage::Skeleton => "skeleton",
            Stage::Prune => "prune",
            Stage::Centreline => "centreline",
            Stage::Width => "width",
            Stage::Clearance => "clearance",
            Stage::Grasp => "grasp",
            Stage::Morphology => "morphology",
        }
    }
}

/// Stage timings, accumulated over blobs.
pub(super) struct Stopwatch {
    /// Milliseconds charged to each stage so far (by its place in
    /// [`Stage::ALL`]); `None` for a stage never lapped, which the result
    /// leaves out.
    stages: [Option<f64>; Stage::ALL.len()],
    /// When the last lap ended, where the next one starts.
    last: Instant,
}

impl Stopwatch {
    /// A stopwatch with nothing charged, its first lap starting now.
    pub(super) fn new() -> Self {
        Stopwatch {
            stages: [None; Stage::ALL.len()],
            last: Instant::now(),
        }
    }

    /// Charges the time since the last lap to `stage`.
    pub(super) fn lap(&mut self, stage: Stage) {
        let now = Instant::now();
        let ms = (now - self.last).as_secs_f64() * 1e3;
        let t = &mut self.stages[stage as usize];
        *t = Some(t.map_or(ms, |t| t + ms));
        self.last = now;
    }

    /// Adds the stages timed by `other` (one blob's, perhaps on another
    /// thread), and starts the next lap now.
    pub(super) fn add(&mut self, other: Stopwatch) {
        for (t, ms) in self.stages.iter_mut().zip(other.stages) {
            if let Some(ms) = ms {
                *t = Some(t.unwrap_or(0.0) + ms);
            }
        }
        self.last = Instant::now();
    }

    /// The result's `timing_ms.stages`: every stage lapped, by its name.
    pub(super) fn into_stages(self) -> BTreeMap<String, f64> {
        Stage::ALL
            .iter()
            .zip(self.stages)
            .filter_map(|(s, ms)| Some((s.name().to_string(), ms?)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timings_carry_the_names_of_the_stages_lapped_and_only_those() {
        let mut sw = Stopwatch::new();
        sw.lap(Stage::Threshold);
        sw.lap(Stage::Trash);
        let mut blob = Stopwatch::new();
        blob.lap(Stage::Closing);
        blob.lap(Stage::Trash);
        sw.add(blob);
        let stages = sw.into_stages();
        let names: Vec<&str> = stages.keys().map(String::as_str).collect();
        assert_eq!(names, ["closing", "threshold", "trash"]);
        assert!(stages.values().all(|ms| *ms >= 0.0));
    }

    #[test]
    fn every_stage_has_its_own_name_in_the_order_of_the_variants() {
        let names: Vec<&str> = Stage::ALL.iter().map(|s| s.name()).collect();
        assert_eq!(
            names,
            [
                "threshold",
                "label",
                "ring",
                "valley",
                "trash",
                "closing",
                "skeleton",
                "prune",
                "centreline",
                "width",
                "clearance",
                "grasp",
                "morphology"
            ]
        );
        for (i, s) in Stage::ALL.iter().enumerate() {
            assert_eq!(*s as usize, i, "{s:?}");
        }
    }
}
