//! The frame's second estimate of its single fibre (beyond the paper): the
//! widths of the clear stretches of its clusters' skeletons, for a frame
//! with too few objects of no branch point to measure the reference on
//! (`reference_width.rs`).
//!
//! A cluster of wide fibres is mostly single fibres between their
//! crossings: each piece of its skeleton between two branch points (or a
//! branch point and an end) runs along one fibre, or along a pair side by
//! side, twice as wide, which the reference's main mode leaves out. Each
//! piece's half-maximum width is measured as a single fibre's is
//! ([`super::width::half_max_widths`]) and its median taken away from the
//! piece's ends (where the crossing fibres widen it); pieces shorter than
//! [`MIN_WIDTHS`] of their width are left out. So a lone wide fibre among
//! clusters of its own kind is judged against its kind, not against the
//! configured `fibre_width_um`.

use std::collections::{HashMap, HashSet};

use super::reference_width::SingleFibre;
use super::sample::bilinear;
use super::{centreline, width};

/// Pieces shorter than this many times their median width are left out.
pub const MIN_WIDTHS: f64 = 4.0;
/// How far (px) the half-maximum width is searched for across a piece.
const REACH_PX: f64 = 64.0;

/// The pieces of the skeleton `skeleton_px` (one object's pixels) between
/// its branch points and ends, each as the path of its pixel centres in
/// order; pieces of fewer than 3 pixels are left out.
///
/// ```
/// use fibregrasp::analysis::stretch_widths::pieces;
/// // A cross: four arms of 10 pixels about a centre.
/// let mut px = vec![[20u32, 20u32]];
/// for k in 1..=10u32 {
///     px.extend([[20 + k, 20], [20 - k, 20], [20, 20 + k], [20, 20 - k]]);
/// }
/// let p = pieces(&px);
/// assert_eq!(p.len(), 4);
/// assert!(p.iter().all(|a| a.len() >= 8), "{p:?}");
/// ```
pub fn pieces(skeleton_px: &[[u32; 2]]) -> Vec<Vec<[f64; 2]>> {
    let set: HashSet<(i64, i64)> = skeleton_px
        .iter()
        .map(|p| (p[0] as i64, p[1] as i64))
        .collect();
    let around = |(x, y): (i64, i64)| {
        let mut v = Vec::with_capacity(8);
        for dy in -1..=1 {
            for dx in -1..=1 {
                if (dx, dy) != (0, 0) && set.contains(&(x + dx, y + dy)) {
                    v.push((x + dx, y + dy));
                }
            }
        }
        v
    };
    // Pixels of two neighbours are the pieces' insides; the others are
    // branch points and ends.
    let inner: HashSet<(i64, i64)> = set
        .iter()
        .copied()
        .filter(|&p| around(p).len() == 2)
        .collect();
    let next_of: HashMap<(i64, i64), Vec<(i64, i64)>> = inner
        .iter()
        .map(|&p| {
            (
                p,
                around(p)
                    .into_iter()
                    .filter(|q| inner.contains(q))
                    .collect(),
            )
        })
        .collect();
    let mut seen: HashSet<(i64, i64)> = HashSet::new();
    let mut out = Vec::new();
    let mut starts: Vec<(i64, i64)> = inner.iter().copied().collect();
    // Ends of pieces first (fewer than two inner neighbours), in a fixed order.
    starts.sort_unstable_by_key(|&p| (next_of[&p].len(), p.1, p.0));
    for s in starts {
        if seen.contains(&s) {
            continue;
        }
        let mut path = vec![s];
        seen.insert(s);
        let mut at = s;
        while let Some(&q) = next_of[&at].iter().find(|q| !seen.contains(q)) {
            seen.insert(q);
            path.push(q);
            at = q;
        }
        if path.len() >= 3 {
            out.push(path.iter().map(|&(x, y)| [x as f64, y as f64]).collect());
        }
    }
    out
}

/// What each long enough piece of the skeletons `skeletons` gives the
/// frame's reference, measured in `grey` over `background` with the
/// threshold `level` (the walk across a piece stops below it).
pub(super) fn clear_stretches(
    skeletons: &[&[[u32; 2]]],
    grey: &image::GrayImage,
    background: f64,
    level: f64,
) -> Vec<SingleFibre> {
    let sample = |p: [f64; 2]| bilinear(grey, p);
    let mut out = Vec::new();
    for sk in skeletons {
        for piece in pieces(sk) {
            let pts = centreline::smooth(&piece, centreline::SMOOTHING_SIGMA);
            let (w, _) = width::half_max_widths(&pts, sample, background, level, 3.0, REACH_PX);
            let Some(med) = crate::stats::median(&w) else {
                continue;
            };
            // Away from the ends, where crossing fibres widen the piece.
            let trim = (1.5 * med).ceil() as usize;
            if med <= 0.0 || w.len() <= 2 * trim || (w.len() as f64) < MIN_WIDTHS * med {
                continue;
            }
            let core = &w[trim..w.len() - trim];
            if let Some(m) = crate::stats::median(core) {
                out.push(SingleFibre {
                    width_px: m,
                    length_px: core.len() as f64,
                    blur_px: None,
                });
            }
        }
    }
    out
}
