//! The search: a coordinate (pattern) search over the keys, on a subset of
//! the images, with every analysis of a (parameters, image) pair kept in a
//! cache that all the searches of one `tune` share.
//!
//! Each round tries, key by key, the value one step below and one above;
//! the best of the three is kept when it lowers the loss, and a key whose
//! two neighbours are no better has its step halved, down to its finest.
//! When no key has a step left, each key is moved to the middle of the
//! values around it that score as well ([`PLATEAU`]); the search ends
//! there, or at the deadline. The
//! folds of the cross-validation leave out one image each, so they walk
//! mostly the same candidates as the search on every image: with the cache
//! they cost little more than one search.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::keys::Key;
use super::loss::{loss, Loss};
use crate::analysis::params::AnalysisParams;
use crate::eval::{score_sample, Sample, Tally};

/// The images and the analyses done so far.
pub struct Evaluator<'a> {
    /// The set.
    samples: &'a [Sample],
    /// Tallies by parameters (as JSON, exact) and image index.
    cache: Mutex<HashMap<(String, usize), Tally>>,
}

/// The result of one search.
#[derive(Debug, Clone)]
pub struct Fit {
    /// The best parameters found.
    pub params: AnalysisParams,
    /// Their loss on the images searched.
    pub loss: Loss,
    /// Whether the deadline ended the search before it converged.
    pub cut_short: bool,
}

impl<'a> Evaluator<'a> {
    /// An evaluator of `samples` with an empty cache.
    pub fn new(samples: &'a [Sample]) -> Self {
        Evaluator {
            samples,
            cache: Mutex::new(HashMap::new()),
        }
    }

    /// Analyses done so far (distinct parameters × image).
    pub fn analyses(&self) -> usize {
        self.cache.lock().expect("cache lock").len()
    }

    /// The merged tally of each candidate on the images `subset`, analysing
    /// (in parallel) only the pairs not yet in the cache.
    pub fn tallies(&self, candidates: &[AnalysisParams], subset: &[usize]) -> Vec<Tally> {
        let ids: Vec<String> = candidates
            .iter()
            .map(|p| serde_json::to_string(p).expect("parameters serialise"))
            .collect();
        let missing: Vec<(usize, usize)> = {
            let cache = self.cache.lock().expect("cache lock");
            (0..candidates.len())
                .flat_map(|c| subset.iter().map(move |&i| (c, i)))
                .filter(|(c, i)| !cache.contains_key(&(ids[*c].clone(), *i)))
                .collect()
        };
        let done: Vec<((String, usize), Tally)> = missing
            .par_iter()
            .map(|&(c, i)| {
                let (t, _) = score_sample(&self.samples[i], &candidates[c], false);
                ((ids[c].clone(), i), t)
            })
            .collect();
        let mut cache = self.cache.lock().expect("cache lock");
        cache.extend(done);
        ids.iter()
            .map(|id| {
                let mut total = Tally::default();
                for &i in subset {
                    total.merge(cache[&(id.clone(), i)].clone());
                }
                total
            })
            .collect()
    }

    /// Searches `keys` from `start` on the images `subset` until converged
    /// or `deadline`.
    pub fn search(
        &self,
        subset: &[usize],
        start: &AnalysisParams,
        keys: &[Key],
        deadline: Instant,
    ) -> Fit {
        let mut best = start.clone();
        let mut best_loss = loss(&self.tallies(std::slice::from_ref(start), subset)[0]);
        let mut steps: Vec<f64> = keys.iter().map(|k| k.first_step).collect();
        loop {
            let mut any_step = false;
            for (k, key) in keys.iter().enumerate() {
                if steps[k] < key.finest_step {
                    continue;
                }
                any_step = true;
                if Instant::now() >= deadline {
                    return Fit {
                        params: best,
                        loss: best_loss,
                        cut_short: true,
                    };
                }
                let here = key.get(&best);
                let candidates: Vec<AnalysisParams> = [here - steps[k], here + steps[k]]
                    .into_iter()
                    .filter_map(|v| key.set(&best, v))
                    .filter(|p| p != &best)
                    .collect();
                let losses: Vec<Loss> =
                    self.tallies(&candidates, subset).iter().map(loss).collect();
                let winner = losses
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.value.total_cmp(&b.1.value))
                    .filter(|(_, l)| l.value < best_loss.value - 1e-9);
                match winner {
                    Some((c, l)) => {
                        best = candidates[c].clone();
                        best_loss = *l;
                    }
                    None => steps[k] /= 2.0,
                }
            }
            if !any_step {
                return self.centre(subset, best, best_loss, keys, deadline);
            }
        }
    }

    /// Moves each key of a converged search to the middle of the values
    /// around it that score as well (within [`PLATEAU`]): the optimum of a
    /// few images is often the edge of a range of equally good values,
    /// and a value at an edge is the first to fail on a new image.
    fn centre(
        &self,
        subset: &[usize],
        mut best: AnalysisParams,
        optimum: Loss,
        keys: &[Key],
        deadline: Instant,
    ) -> Fit {
        let mut best_loss = optimum;
        let good = |p: &AnalysisParams| {
            let l = loss(&self.tallies(std::slice::from_ref(p), subset)[0]);
            (l.value <= optimum.value + PLATEAU).then_some(l)
        };
        for key in keys {
            let here = key.get(&best);
            let mut reach = [0.0; 2];
            for (side, sign) in [-1.0, 1.0].into_iter().enumerate() {
                let at = |n: u32| key.set(&best, here + sign * f64::from(n) * key.finest_step);
                // Double the distance while the values stay good, then
                // halve the gap between the last good and the first bad.
                let (mut ok, mut bad) = (0u32, None);
                let mut n = 1u32;
                while n <= MAX_REACH {
                    if Instant::now() >= deadline {
                        return Fit {
                            params: best,
                            loss: best_loss,
                            cut_short: true,
                        };
                    }
                    match at(n).as_ref().and_then(good) {
                        Some(_) => ok = n,
                        None => {
                            bad = Some(n);
                            break;
                        }
                    }
                    n *= 2;
                }
                if let Some(mut bad) = bad {
                    while bad - ok > 1 {
                        let mid = ok + (bad - ok) / 2;
                        match at(mid).as_ref().and_then(good) {
                            Some(_) => ok = mid,
                            None => bad = mid,
                        }
                    }
                }
                reach[side] = f64::from(ok) * key.finest_step;
            }
            let middle = here + (reach[1] - reach[0]) / 2.0;
            if let Some((p, l)) = key
                .set(&best, middle)
                .and_then(|p| good(&p).map(|l| (p, l)))
            {
                best = p;
                best_loss = l;
            }
        }
        Fit {
            params: best,
            loss: best_loss,
            cut_short: false,
        }
    }
}

/// How much worse than the optimum a value may score and still count as
/// as good when a key is centred: half the lightest error's weight, so
/// that only the grasp points' distance may differ, never a count.
pub const PLATEAU: f64 = 0.5;

/// A key is centred within this many finest steps of the optimum (a third
/// of its default value; the threshold's 16 grey levels): a range open on
/// one side (a width cap above every fibre) must not carry the key far
/// from anything the images tested.
const MAX_REACH: u32 = 16;
