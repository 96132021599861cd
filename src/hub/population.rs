//! The fibres the service saw, each tracked fibre once, for the population
//! statistics of `population` and the live page's histograms.
//!
//! Every published result is looked at: each single fibre with a
//! `track_id` and a morphology that lies wholly inside the frame (its box
//! touches no edge: a fibre cut by the edge reads short) is a *clear* frame
//! of that fibre. A fibre is measured by the median of each measure over
//! its first [`FRAMES_PER_FIBRE`] clear frames
//! ([`median_summary`]): the frames are alike but for noise, so that a
//! fibre seen for minutes weighs as much as one seen for a second, and its
//! measure is fixed once those frames are in. Frames where it touches
//! another fibre or the edge, or where it is one of a cluster, do not count.
//!
//! Bounded: at most [`MAX_FIBRES`] fibres are kept (each with at most
//! [`FRAMES_PER_FIBRE`] summaries of 32 bytes: some 7 MB in all). Beyond
//! that the fibre seen least recently is forgotten; the answer then says how
//! many were, and whether the span asked about lost any
//! ([`PopulationView::complete`]).

use std::collections::{BTreeMap, BTreeSet};

use crate::analysis::morphology::median::median_summary;
use crate::analysis::morphology::population::FibreSummary;
use crate::contract::AnalysisResult;

/// Fibres kept at most: a lab runs the service for days, seeing a few new
/// fibres a minute; 20 000 is weeks of that at some 7 MB.
pub const MAX_FIBRES: usize = 20_000;

/// A fibre's clear frames its measure is the median of: enough that one
/// noisy frame does not decide it, few enough to keep.
pub const FRAMES_PER_FIBRE: usize = 9;

/// One fibre as kept.
#[derive(Debug, Clone)]
struct Fibre {
    /// Its first clear frames' measures, at most [`FRAMES_PER_FIBRE`].
    frames: Vec<FibreSummary>,
    /// Its last clear frame (the source's `seq`): what `since_seq` asks of.
    last_seq: u64,
    /// When that frame was captured (ms since the Unix epoch): what
    /// `since_unix_ms` asks of.
    last_unix_ms: f64,
}

/// Which fibres a view counts: those seen clear at or after both bounds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Since {
    /// Fibres whose last clear frame is this one or later.
    pub seq: Option<u64>,
    /// Fibres whose last clear frame was captured at this time or later
    /// (ms since the Unix epoch).
    pub unix_ms: Option<f64>,
}

/// The fibres a view counts, with what the book knows of its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct PopulationView {
    /// Each fibre's measure (the median over its clear frames), by track id.
    pub fibres: Vec<FibreSummary>,
    /// The last frame looked at (`None`: none yet).
    pub last_seq: Option<u64>,
    /// Fibres kept now, in all.
    pub kept: usize,
    /// Fibres forgotten to stay within [`MAX_FIBRES`], in all.
    pub evicted: u64,
    /// Whether no fibre of the span asked about was forgotten: false when
    /// one forgotten had been seen within it.
    pub complete: bool,
}

/// The fibres seen, by track id.
#[derive(Debug)]
pub struct PopulationBook {
    /// The fibres, by `track_id`.
    fibres: BTreeMap<u64, Fibre>,
    /// `(last_seq, track_id)` of every fibre kept: the least recently seen
    /// is the first, and is forgotten first.
    by_last_seen: BTreeSet<(u64, u64)>,
    /// The most fibres kept (normally [`MAX_FIBRES`]).
    max_fibres: usize,
    /// Fibres forgotten so far.
    evicted: u64,
    /// The latest last clear frame (seq, capture time) of a fibre forgotten:
    /// a span starting after it lost nothing.
    evicted_until: Option<(u64, f64)>,
    /// The last frame looked at.
    last_seq: Option<u64>,
}

impl Default for PopulationBook {
    fn default() -> Self {
        PopulationBook::with_max(MAX_FIBRES)
    }
}

/// Whether `object`'s box lies inside the frame without touching its edge.
fn inside(bbox: [u32; 4], width: u32, height: u32) -> bool {
    bbox[0] > 0 && bbox[1] > 0 && bbox[2] + 1 < width && bbox[3] + 1 < height
}

impl PopulationBook {
    /// A book keeping at most `max_fibres` fibres (at least one).
    pub fn with_max(max_fibres: usize) -> PopulationBook {
        PopulationBook {
            fibres: BTreeMap::new(),
            by_last_seen: BTreeSet::new(),
            max_fibres: max_fibres.max(1),
            evicted: 0,
            evicted_until: None,
            last_seq: None,
        }
    }

    /// Looks at frame `seq`'s tracked `result`, captured at
    /// `captured_unix_ms`: its clear single fibres.
    pub fn observe(&mut self, seq: u64, captured_unix_ms: f64, result: &AnalysisResult) {
        self.last_seq = Some(seq);
        for o in &result.objects {
            let (Some(id), Some(m)) = (o.track_id, o.morphology.as_ref()) else {
                continue;
            };
            if !inside(o.bbox_px, result.width, result.height) {
                continue;
            }
            let summary = FibreSummary::from(m);
            match self.fibres.get_mut(&id) {
                Some(f) => {
                    self.by_last_seen.remove(&(f.last_seq, id));
                    if f.frames.len() < FRAMES_PER_FIBRE {
                        f.frames.push(summary);
                    }
                    f.last_seq = seq;
                    f.last_unix_ms = captured_unix_ms;
                }
                None => {
                    while self.fibres.len() >= self.max_fibres {
                        self.evict_least_recent();
                    }
                    let mut frames = Vec::with_capacity(FRAMES_PER_FIBRE);
                    frames.push(summary);
                    self.fibres.insert(
                        id,
                        Fibre {
                            frames,
                            last_seq: seq,
                            last_unix_ms: captured_unix_ms,
                        },
                    );
                }
            }
            self.by_last_seen.insert((seq, id));
        }
    }

    /// Forgets the fibre seen least recently.
    fn evict_least_recent(&mut self) {
        let Some((_, id)) = self.by_last_seen.pop_first() else {
            return;
        };
        if let Some(f) = self.fibres.remove(&id) {
            self.evicted += 1;
            let (s, t) = self.evicted_until.unwrap_or((0, f64::NEG_INFINITY));
            self.evicted_until = Some((s.max(f.last_seq), t.max(f.last_unix_ms)));
        }
    }

    /// The fibres seen clear since `since`, each by its median.
    pub fn view(&self, since: Since) -> PopulationView {
        let counts = |f: &Fibre| {
            since.seq.is_none_or(|s| f.last_seq >= s)
                && since.unix_ms.is_none_or(|t| f.last_unix_ms >= t)
        };
        let fibres = self
            .fibres
            .values()
            .filter(|f| counts(f))
            .filter_map(|f| median_summary(&f.frames))
            .collect();
        let complete = match self.evicted_until {
            None => true,
            Some((s, t)) => {
                since.seq.is_some_and(|q| q > s) || since.unix_ms.is_some_and(|u| u > t)
            }
        };
        PopulationView {
            fibres,
            last_seq: self.last_seq,
            kept: self.fibres.len(),
            evicted: self.evicted,
            complete,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{FibreObject, Morphology, Status, WidthSpread};

    /// A tracked single fibre `id` of contour `l` with its box at `x`.
    fn fibre(id: u64, l: f64, x: u32) -> FibreObject {
        let mut o = FibreObject::new(0, Status::Graspable, [x, 10, x + 20, 12], 60, vec![]);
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

    fn frame(objects: Vec<FibreObject>) -> AnalysisResult {
        let mut r = crate::contract::bench_frame(objects);
        r.width = 200;
        r.height = 100;
        r
    }

    #[test]
    fn each_fibre_counts_once_by_its_median_over_its_first_clear_frames() {
        let mut b = PopulationBook::default();
        // Fibre 1 in ten frames: 1000 µm but one frame reads 1500; after its
        // first nine frames it reads 5000 (too late to count).
        for (seq, l) in [
            1000.0, 1500.0, 1000.0, 990.0, 1010.0, 1000.0, 1000.0, 1000.0, 1000.0, 5000.0,
        ]
        .into_iter()
        .enumerate()
        {
            // Fibre 2 touches the left edge in every frame but the last: one
            // clear frame of 300 µm.
            let x2 = if seq == 9 { 50 } else { 0 };
            b.observe(
                seq as u64,
                seq as f64,
                &frame(vec![fibre(1, l, 30), fibre(2, 300.0, x2)]),
            );
        }
        let v = b.view(Since::default());
        assert_eq!(v.fibres.len(), 2);
        assert_eq!(v.fibres[0].contour_um, 1000.0);
        assert_eq!(v.fibres[1].contour_um, 300.0);
        assert_eq!(
            (v.last_seq, v.kept, v.evicted, v.complete),
            (Some(9), 2, 0, true)
        );
        // Objects without a track or a morphology are not counted.
        let mut untracked = fibre(3, 700.0, 60);
        untracked.track_id = None;
        let mut cluster = fibre(4, 700.0, 60);
        cluster.morphology = None;
        b.observe(10, 10.0, &frame(vec![untracked, cluster]));
        assert_eq!(b.view(Since::default()).fibres.len(), 2);
    }

    #[test]
    fn since_counts_the_fibres_seen_clear_from_then_on() {
        let mut b = PopulationBook::default();
        b.observe(
            1,
            100.0,
            &frame(vec![fibre(1, 1000.0, 30), fibre(2, 2000.0, 60)]),
        );
        b.observe(
            2,
            200.0,
            &frame(vec![fibre(2, 2000.0, 60), fibre(3, 3000.0, 90)]),
        );
        let n = |since: Since| b.view(since).fibres.len();
        assert_eq!(n(Since::default()), 3);
        assert_eq!(
            n(Since {
                seq: Some(2),
                unix_ms: None
            }),
            2
        );
        assert_eq!(
            n(Since {
                seq: Some(3),
                unix_ms: None
            }),
            0
        );
        assert_eq!(
            n(Since {
                seq: None,
                unix_ms: Some(150.0)
            }),
            2
        );
        assert_eq!(
            n(Since {
                seq: Some(1),
                unix_ms: Some(201.0)
            }),
            0
        );
    }

    #[test]
    fn beyond_its_cap_the_book_forgets_the_least_recently_seen_and_says_so() {
        let mut b = PopulationBook::with_max(3);
        // Fibre 1 stays in view; fibres 2, 3, 4, 5 come one a frame.
        for seq in 1..=4u64 {
            b.observe(
                seq,
                seq as f64,
                &frame(vec![fibre(1, 1000.0, 30), fibre(seq + 1, 500.0, 60)]),
            );
        }
        let v = b.view(Since::default());
        // Kept: 1 (seen last in frame 4), 4 and 5; forgotten 2 (frame 1) and 3 (frame 2).
        assert_eq!((v.kept, v.evicted, v.complete), (3, 2, false));
        assert_eq!(v.fibres.len(), 3);
        assert!(
            !b.view(Since {
                seq: Some(2),
                unix_ms: None
            })
            .complete
        );
        assert!(
            b.view(Since {
                seq: Some(3),
                unix_ms: None
            })
            .complete
        );
        assert!(
            b.view(Since {
                seq: None,
                unix_ms: Some(2.5)
            })
            .complete
        );
        assert_eq!(
            b.view(Since {
                seq: Some(3),
                unix_ms: None
            })
            .fibres
            .len(),
            3
        );
    }
}
