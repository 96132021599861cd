//! A globally consistent assignment of tracks to the objects of a frame.
//!
//! Greedy matching (each track takes its nearest object in turn) swaps ids
//! when two fibres drift close: the first track can take the second's
//! fibre. Instead the assignment minimises the total cost over all tracks
//! at once — the sum of matching costs plus, for every track left
//! unmatched, its miss cost — with the Kuhn–Munkres (Hungarian) algorithm
//! of the `pathfinding` crate. Only plausible pairs are candidates, so the
//! problem splits into independent groups of tracks and objects that compete
//! for each other; each group is solved on its own (mostly one track and one
//! object), which is exact and keeps a frame of 55 fibres far below a
//! millisecond.

use pathfinding::prelude::{kuhn_munkres, Matrix};

/// A plausible pairing of a track with an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Index of the track.
    pub track: usize,
    /// Index of the object in the frame.
    pub object: usize,
    /// Cost of the pairing (px); pairs costing at least the track's miss
    /// cost are never chosen.
    pub cost: f64,
}

/// Costs are compared as integers in 1/1024 px.
const SCALE: f64 = 1024.0;

/// For every track, the object it is assigned to, or `None`: the assignment
/// minimising Σ cost of the pairs + Σ `miss_cost[t]` of the unmatched tracks,
/// each object used at most once.
pub fn assign(miss_cost: &[f64], n_objects: usize, candidates: &[Candidate]) -> Vec<Option<usize>> {
    let n_tracks = miss_cost.len();
    let mut out = vec![None; n_tracks];
    let usable: Vec<Candidate> = candidates
        .iter()
        .copied()
        .filter(|c| c.track < n_tracks && c.object < n_objects && c.cost < miss_cost[c.track])
        .collect();

    // Groups: connected components of the candidate graph (tracks, then objects).
    let mut uf = UnionFind::new(n_tracks + n_objects);
    for c in &usable {
        uf.union(c.track, n_tracks + c.object);
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<Candidate>> = Default::default();
    for c in &usable {
        groups.entry(uf.find(c.track)).or_default().push(*c);
    }

    for cands in groups.values() {
        if cands.len() == 1 {
            out[cands[0].track] = Some(cands[0].object);
            continue;
        }
        let mut rows: Vec<usize> = cands.iter().map(|c| c.track).collect();
        rows.sort_unstable();
        rows.dedup();
        let mut cols: Vec<usize> = cands.iter().map(|c| c.object).collect();
        cols.sort_unstable();
        cols.dedup();
        // Columns: the objects, then one "unmatched" column per track, so the
        // matrix is never taller than wide and every track may stay unmatched.
        let width = cols.len() + rows.len();
        let forbidden = -(1i64 << 40);
        let mut w = Matrix::new(rows.len(), width, forbidden);
        for (r, _) in rows.iter().enumerate() {
            w[(r, cols.len() + r)] = 0;
        }
        for c in cands {
            let r = rows.binary_search(&c.track).expect("row of candidate");
            let k = cols.binary_search(&c.object).expect("column of candidate");
            // Gain of matching over leaving the track unmatched (> 0).
            let gain = ((miss_cost[c.track] - c.cost) * SCALE).round().max(1.0) as i64;
            w[(r, k)] = w[(r, k)].max(gain);
        }
        let (_, chosen) = kuhn_munkres(&w);
        for (r, &k) in chosen.iter().enumerate() {
            if k < cols.len() && w[(r, k)] > 0 {
                out[rows[r]] = Some(cols[k]);
            }
        }
    }
    out
}

struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n).collect(),
        }
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb)] = ra.min(rb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn total(miss: &[f64], cands: &[Candidate], a: &[Option<usize>]) -> f64 {
        a.iter()
            .enumerate()
            .map(|(t, o)| match o {
                None => miss[t],
                Some(o) => cands
                    .iter()
                    .filter(|c| c.track == t && c.object == *o)
                    .map(|c| c.cost)
                    .fold(f64::INFINITY, f64::min),
            })
            .sum()
    }

    /// The slow obvious solution: try every partial injection.
    fn brute(miss: &[f64], n_objects: usize, cands: &[Candidate]) -> f64 {
        fn go(
            t: usize,
            used: &mut Vec<bool>,
            miss: &[f64],
            cands: &[Candidate],
            n_objects: usize,
        ) -> f64 {
            if t == miss.len() {
                return 0.0;
            }
            let mut best = miss[t] + go(t + 1, used, miss, cands, n_objects);
            for o in 0..n_objects {
                if used[o] {
                    continue;
                }
                let cost = cands
                    .iter()
                    .filter(|c| c.track == t && c.object == o && c.cost < miss[t])
                    .map(|c| c.cost)
                    .fold(f64::INFINITY, f64::min);
                if cost.is_finite() {
                    used[o] = true;
                    best = best.min(cost + go(t + 1, used, miss, cands, n_objects));
                    used[o] = false;
                }
            }
            best
        }
        go(0, &mut vec![false; n_objects], miss, cands, n_objects)
    }

    #[test]
    fn the_global_optimum_beats_greedy() {
        // Track 0 is nearest to object 0, but taking it leaves track 1 with
        // nothing; the optimum gives object 0 to track 1.
        let miss = [30.0, 30.0];
        let cands = [
            Candidate {
                track: 0,
                object: 0,
                cost: 2.0,
            },
            Candidate {
                track: 0,
                object: 1,
                cost: 4.0,
            },
            Candidate {
                track: 1,
                object: 0,
                cost: 3.0,
            },
        ];
        assert_eq!(assign(&miss, 2, &cands), vec![Some(1), Some(0)]);
    }

    #[test]
    fn pairs_dearer_than_a_miss_are_never_made() {
        let cands = [Candidate {
            track: 0,
            object: 0,
            cost: 31.0,
        }];
        assert_eq!(assign(&[30.0], 1, &cands), vec![None]);
        assert_eq!(assign(&[], 3, &[]), Vec::<Option<usize>>::new());
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn the_assignment_is_optimal_and_one_to_one(
            n_tracks in 0usize..6,
            n_objects in 0usize..6,
            raw in proptest::collection::vec((0usize..6, 0usize..6, 0.0f64..40.0), 0..30),
            miss in proptest::collection::vec(5.0f64..35.0, 6),
        ) {
            let miss = &miss[..n_tracks];
            let cands: Vec<Candidate> = raw
                .iter()
                .filter(|&&(t, o, _)| t < n_tracks && o < n_objects)
                .map(|&(track, object, cost)| Candidate { track, object, cost })
                .collect();
            let a = assign(miss, n_objects, &cands);
            let mut used: Vec<usize> = a.iter().flatten().copied().collect();
            let n = used.len();
            used.sort_unstable();
            used.dedup();
            prop_assert_eq!(used.len(), n, "an object assigned twice: {:?}", a);
            let got = total(miss, &cands, &a);
            let want = brute(miss, n_objects, &cands);
            prop_assert!((got - want).abs() < 0.02, "got {} want {} ({:?})", got, want, a);
        }
    }
}
