//! `tune`: the paper's "teaching group" step as a command. The analysis
//! parameters are fitted to a set of images with their truth (a person's
//! annotations, or synthetic scenes) by a coordinate search
//! ([`search`]) that minimises a loss weighing a wrongly graspable fibre
//! most ([`loss`]), over the keys chosen ([`keys`]).
//!
//! So that the figures reported do not flatter a fit to a handful of
//! frames, every image is also scored with the parameters fitted on the
//! *other* images (leave-one-image-out cross-validation): those figures are
//! what the fitted parameters can be expected to give on a new frame.
//!
//! The parameters proposed are those fitted on every image, but only where
//! the change pays ([`MARGIN`]): a key whose fitted value lowers the loss
//! on the images by less than the margin (a value moved along a plateau of
//! equal scores) keeps its starting value, and when the cross-validated
//! loss does not beat the starting parameters' by the margin, nothing is
//! proposed at all. Each key left alone is reported with why
//! ([`Tuning::left_alone`]). Nothing here writes a configuration; the
//! command prints the section to paste.

pub mod keys;
pub mod loss;
pub mod search;

use std::time::{Duration, Instant};

use crate::analysis::params::AnalysisParams;
use crate::eval::{Sample, Tally};
use keys::Key;
use loss::Loss;
use search::Evaluator;

/// How much lower (in [`loss`] units) a change must make the loss to be
/// proposed: half the weight of one wrong count (an overlap or a
/// detection), so that a change must set a fibre right, or bring the grasp
/// points 10 µm closer on average, not merely score the same.
pub const MARGIN: f64 = 0.5;

/// A key `tune` did not propose to change, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LeftAlone {
    /// The key's name in `[analysis]`.
    pub key: String,
    /// Its value, kept.
    pub value: f64,
    /// Why it is kept.
    pub why: String,
}

/// What to search and for how long.
#[derive(Debug, Clone)]
pub struct Options {
    /// The keys searched.
    pub keys: Vec<Key>,
    /// The time for every search together; searches still running at the
    /// end keep their best so far (and the outcome says so).
    pub budget: Duration,
}

/// The parameters of one fold: fitted without one image.
#[derive(Debug, Clone)]
pub struct Fold {
    /// The image left out, scored with these parameters.
    pub held_out: String,
    /// The parameters fitted on the other images.
    pub params: AnalysisParams,
}

/// Everything `tune` found.
#[derive(Debug, Clone)]
pub struct Tuning {
    /// The parameters it started from.
    pub start: AnalysisParams,
    /// The parameters fitted on every image (the search's result).
    pub fitted: AnalysisParams,
    /// The parameters proposed: `fitted` where a change pays by [`MARGIN`],
    /// else `start`.
    pub proposed: AnalysisParams,
    /// The keys of `start` that `proposed` keeps, with why.
    pub left_alone: Vec<LeftAlone>,
    /// The loss of `proposed` on every image.
    pub loss_proposed: Loss,
    /// Every image scored with `start`.
    pub before: Tally,
    /// Every image scored with `fitted` (the figures of the fit itself).
    pub in_sample: Tally,
    /// Every image scored with the parameters fitted without it; `None`
    /// with a single image.
    pub cross_validated: Option<Tally>,
    /// The folds of the cross-validation.
    pub folds: Vec<Fold>,
    /// The loss before and after, on every image.
    pub loss_before: Loss,
    /// See `loss_before`.
    pub loss_after: Loss,
    /// Analyses run.
    pub analyses: usize,
    /// Whether the budget cut a search short.
    pub budget_reached: bool,
}

/// Fits `options.keys` from `start` to `samples`; `on_search` is called
/// after each of the searches (1 + one per image), with how many are done
/// and how many there are.
pub fn tune(
    samples: &[Sample],
    start: &AnalysisParams,
    options: &Options,
    on_search: &(dyn Fn(usize, usize) + Sync),
) -> Tuning {
    let deadline = Instant::now() + options.budget;
    let eval = Evaluator::new(samples);
    let all: Vec<usize> = (0..samples.len()).collect();
    // Leave-one-out needs two images at least.
    let held_out: &[Sample] = if samples.len() > 1 { samples } else { &[] };
    let searches = 1 + held_out.len();
    let whole = eval.search(&all, start, &options.keys, deadline);
    on_search(1, searches);
    let mut budget_reached = whole.cut_short;
    let mut folds = Vec::new();
    let mut cv: Option<Tally> = None;
    for (held, sample) in held_out.iter().enumerate() {
        let others: Vec<usize> = all.iter().copied().filter(|&i| i != held).collect();
        // From `start`, not from the whole set's fit, which has seen the
        // image held out.
        let fit = eval.search(&others, start, &options.keys, deadline);
        budget_reached |= fit.cut_short;
        let t = eval.tallies(std::slice::from_ref(&fit.params), &[held]);
        cv.get_or_insert_with(Tally::default)
            .merge(t.into_iter().next().unwrap_or_default());
        folds.push(Fold {
            held_out: sample.name.clone(),
            params: fit.params,
        });
        on_search(2 + held, searches);
    }
    let before = eval
        .tallies(std::slice::from_ref(start), &all)
        .pop()
        .unwrap_or_default();
    let in_sample = eval
        .tallies(std::slice::from_ref(&whole.params), &all)
        .pop()
        .unwrap_or_default();
    let loss_before = loss::loss(&before);
    let (proposed, left_alone, loss_proposed) = propose(
        &eval,
        &all,
        start,
        &whole.params,
        &options.keys,
        loss_before,
        cv.as_ref().map(loss::loss),
    );
    Tuning {
        start: start.clone(),
        loss_before,
        loss_after: whole.loss,
        proposed,
        left_alone,
        loss_proposed,
        fitted: whole.params,
        before,
        in_sample,
        cross_validated: cv,
        folds,
        analyses: eval.analyses(),
        budget_reached,
    }
}

/// The parameters to propose from the fit: each changed key is set back to
/// its start when that costs less than [`MARGIN`] on the images (one key at
/// a time, the search's order); then, unless the cross-validated loss
/// (`cv_loss`, or the fit's own with a single image) beats the start's by
/// [`MARGIN`], everything is set back.
fn propose(
    eval: &Evaluator<'_>,
    all: &[usize],
    start: &AnalysisParams,
    fitted: &AnalysisParams,
    keys: &[Key],
    loss_before: Loss,
    cv_loss: Option<Loss>,
) -> (AnalysisParams, Vec<LeftAlone>, Loss) {
    let loss_of = |p: &AnalysisParams| loss::loss(&eval.tallies(std::slice::from_ref(p), all)[0]);
    let mut proposed = fitted.clone();
    let mut current = loss_of(&proposed);
    let mut left_alone = Vec::new();
    for k in keys {
        let (from, to) = (k.get(start), k.get(&proposed));
        if from == to {
            left_alone.push(LeftAlone {
                key: k.name.clone(),
                value: from,
                why: "the search found no value that scores better".into(),
            });
            continue;
        }
        let Some(back) = k.set(&proposed, from) else {
            continue;
        };
        let l = loss_of(&back);
        if l.value < current.value + MARGIN {
            left_alone.push(LeftAlone {
                key: k.name.clone(),
                value: from,
                why: format!(
                    "{to} scores {:.2} on the images, {from} {:.2}: less than the margin {MARGIN} better",
                    current.value, l.value
                ),
            });
            proposed = back;
            current = l;
        }
    }
    let judged = cv_loss.unwrap_or(current);
    if proposed != *start && judged.value > loss_before.value - MARGIN {
        let why =
            format!(
            "the {} loss of the fit, {:.2}, is not {MARGIN} below the starting parameters' {:.2}",
            if cv_loss.is_some() { "cross-validated" } else { "in-sample" },
            judged.value,
            loss_before.value
        );
        for k in keys {
            if k.get(start) != k.get(&proposed) {
                left_alone.push(LeftAlone {
                    key: k.name.clone(),
                    value: k.get(start),
                    why: why.clone(),
                });
            }
        }
        return (start.clone(), left_alone, loss_before);
    }
    (proposed, left_alone, current)
}
