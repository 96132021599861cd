//! Matching an analysis result to the ground truth of its scene.
//!
//! The rules (the README repeats them):
//!
//! - A centreline vertex of a true fibre is **covered** by an object when one
//!   of the object's skeleton pixels lies within the fibre's tolerance of it:
//!   [`TOL_WIDTHS`] of the fibre's true width (inside its outline), and at
//!   least [`TOL_PX`] (3 px) ([`tolerance_px`]). The skeleton of a cluster
//!   of fibres 8–14 px wide runs where the fibres' union has its middle,
//!   several px off each one's own centreline, and still inside it.
//! - A fibre's **primary object** is the object covering most of its
//!   vertices; an object's **owner** is the fibre of which it covers most
//!   vertices (ties: the lower id). An object is a **piece** of a fibre when
//!   it covers at least [`MIN_PIECE`] of its vertices.
//! - **Detected**: at least half of the fibre's vertices are covered (by any objects).
//! - **Cut**: detected, and two or more objects are pieces of it, or one of
//!   its ends has more than [`LOST_TIP_PX`] uncovered vertices (the tip was cut
//!   off and dropped as trash). **Cut in the tip**: every cut (the vertex where
//!   the covering object changes, or the first covered vertex after a lost
//!   tip) lies within [`TIP_SHARE`] of the fibre's length from an end.
//! - **Fused**: the fibre's primary object also covers at least half of the
//!   vertices of a fibre of another true blob (fibres that do not touch),
//!   unless the two are a near-touching pair with an edge gap below
//!   [`MERGE_GAP_PX`]: so close, they may stay one object (**merged**), as
//!   long as it is not called graspable (it then counts among the graspable
//!   objects of two or more fibres, and as a false positive).
//! - **Made of two or more fibres**: an object covering at least [`MIN_PIECE`]
//!   vertices and [`MULTI_SHARE`] of the centreline of each of two or more fibres.

use std::collections::HashMap;

use crate::contract::AnalysisResult;
use crate::synth::{FibreTruth, GroundTruth};

/// Distance (px) within which a skeleton pixel covers a centreline vertex,
/// at least: the floor of [`tolerance_px`].
pub const TOL_PX: f64 = 3.0;
/// Share of a fibre's true width within which a skeleton pixel covers one
/// of its vertices ([`tolerance_px`]): half, the fibre's own outline.
pub const TOL_WIDTHS: f64 = 0.5;

/// The distance (px) within which a skeleton pixel covers a vertex of a
/// fibre `width_um` wide: [`TOL_WIDTHS`] of its true width, at least
/// [`TOL_PX`]. Paper fibres (16–70 µm, at most 6.4 px at 11 µm/px) keep
/// about the 3 px; a fibre of unknown width (0, as from an annotation)
/// keeps them.
///
/// ```
/// use fibregrasp::eval::matching::tolerance_px;
/// assert_eq!(tolerance_px(35.0, 11.0), 3.0);
/// assert_eq!(tolerance_px(0.0, 7.576), 3.0);
/// assert!((tolerance_px(95.0, 7.6) - 6.25).abs() < 1e-9);
/// ```
pub fn tolerance_px(width_um: f64, um_per_px: f64) -> f64 {
    let w = if um_per_px > 0.0 && width_um.is_finite() {
        width_um / um_per_px
    } else {
        0.0
    };
    (TOL_WIDTHS * w).max(TOL_PX)
}

/// Vertices an object must cover to be a piece of a fibre.
pub const MIN_PIECE: usize = 10;
/// Uncovered vertices at an end beyond which the tip counts as cut off.
pub const LOST_TIP_PX: usize = 10;
/// Share of the length from an end within which a cut is "in the tip".
pub const TIP_SHARE: f64 = 0.15;
/// Share of a fibre an object must cover to count as made of it too.
pub const MULTI_SHARE: f64 = 0.10;
/// Edge gap (px) below which a near-touching pair may stay one object.
pub const MERGE_GAP_PX: f64 = 1.5;

/// How one true fibre was seen.
#[derive(Debug, Clone, PartialEq)]
pub struct FibreMatch {
    /// The fibre's id.
    pub id: u32,
    /// Vertices of its centreline.
    pub vertices: usize,
    /// Share of the vertices covered by any object.
    pub covered: f64,
    /// Index (into `objects`) of the primary object, if any vertex is covered.
    pub primary: Option<usize>,
    /// Whether this fibre owns its primary object.
    pub owns_primary: bool,
    /// Objects that are pieces of it, with the vertices each covers.
    pub pieces: Vec<(usize, usize)>,
    /// At least half covered.
    pub detected: bool,
    /// Cut into pieces, or a tip lost.
    pub cut: bool,
    /// Cut, and only near its ends.
    pub cut_in_tip: bool,
    /// Fibres of other true blobs that its primary object covers at least half of.
    pub fused_with: Vec<u32>,
    /// Near-touching partners closer than [`MERGE_GAP_PX`] that its primary
    /// object covers at least half of: merged, which is allowed.
    pub merged_with: Vec<u32>,
}

/// The matching of one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneMatch {
    /// Per true fibre, in id order.
    pub fibres: Vec<FibreMatch>,
    /// Per object: its owner fibre, if it covers any vertex.
    pub owner: Vec<Option<u32>>,
    /// Per object: `(fibre id, vertices covered)` for every fibre it covers.
    pub covers: Vec<Vec<(u32, usize)>>,
    /// Index into the truth's fibres (and into `fibres`) by fibre id: ids
    /// are unique but need not be `0..n` (a person deletes a fibre, an
    /// unconfirmed suggestion is left out).
    pub by_id: HashMap<u32, usize>,
}

impl SceneMatch {
    /// The true fibre of id `id`.
    pub fn fibre<'t>(&self, truth: &'t GroundTruth, id: u32) -> Option<&'t FibreTruth> {
        self.by_id.get(&id).and_then(|&i| truth.fibres.get(i))
    }

    /// Whether object `o` is made of two or more fibres.
    pub fn multi_fibre(&self, o: usize, truth: &GroundTruth) -> Vec<u32> {
        self.covers[o]
            .iter()
            .filter(|&&(f, n)| {
                let total = self
                    .fibre(truth, f)
                    .map_or(0, |t| t.centreline_px.len())
                    .max(1);
                n >= MIN_PIECE && n as f64 >= MULTI_SHARE * total as f64
            })
            .map(|&(f, _)| f)
            .collect::<Vec<_>>()
    }
}

/// The skeleton pixels in one grid cell: (object index, pixel position).
type Cell = Vec<(usize, [f64; 2])>;

/// Skeleton pixels bucketed on a grid of 4 px cells.
struct Grid {
    cells: HashMap<(i64, i64), Cell>,
}

const CELL: f64 = 4.0;

impl Grid {
    fn new(result: &AnalysisResult) -> Self {
        let mut cells: HashMap<(i64, i64), Cell> = HashMap::new();
        for (o, obj) in result.objects.iter().enumerate() {
            for p in &obj.skeleton_px {
                let q = [p[0] as f64, p[1] as f64];
                let key = ((q[0] / CELL).floor() as i64, (q[1] / CELL).floor() as i64);
                cells.entry(key).or_default().push((o, q));
            }
        }
        Grid { cells }
    }

    /// Objects with a skeleton pixel within `tol` px of `p`, sorted, unique.
    fn near(&self, p: [f64; 2], tol: f64, out: &mut Vec<usize>) {
        out.clear();
        let (x0, x1) = (
            ((p[0] - tol) / CELL).floor() as i64,
            ((p[0] + tol) / CELL).floor() as i64,
        );
        let (y0, y1) = (
            ((p[1] - tol) / CELL).floor() as i64,
            ((p[1] + tol) / CELL).floor() as i64,
        );
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                if let Some(v) = self.cells.get(&(cx, cy)) {
                    for &(o, q) in v {
                        if (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) <= tol * tol {
                            out.push(o);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// Matches `result` (in the truth's coordinates) to `truth`.
pub fn match_scene(truth: &GroundTruth, result: &AnalysisResult) -> SceneMatch {
    let by_id: HashMap<u32, usize> = truth
        .fibres
        .iter()
        .enumerate()
        .map(|(i, f)| (f.id, i))
        .collect();
    let grid = Grid::new(result);
    let n_obj = result.objects.len();
    let mut covers: Vec<HashMap<u32, usize>> = vec![HashMap::new(); n_obj];
    let mut per_vertex: Vec<Vec<Vec<usize>>> = Vec::with_capacity(truth.fibres.len());
    let mut near = Vec::new();
    for f in &truth.fibres {
        let tol = tolerance_px(f.width_um, truth.um_per_px);
        let mut pv = Vec::with_capacity(f.centreline_px.len());
        for p in &f.centreline_px {
            grid.near(*p, tol, &mut near);
            for &o in &near {
                *covers[o].entry(f.id).or_default() += 1;
            }
            pv.push(near.clone());
        }
        per_vertex.push(pv);
    }
    let covers: Vec<Vec<(u32, usize)>> = covers
        .into_iter()
        .map(|m| {
            let mut v: Vec<(u32, usize)> = m.into_iter().collect();
            v.sort_unstable();
            v
        })
        .collect();
    let owner: Vec<Option<u32>> = covers
        .iter()
        .map(|v| {
            v.iter()
                .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|&(f, _)| f)
        })
        .collect();

    let mut fibres = Vec::with_capacity(truth.fibres.len());
    for (fi, f) in truth.fibres.iter().enumerate() {
        let pv = &per_vertex[fi];
        let n = pv.len();
        let covered_n = pv.iter().filter(|v| !v.is_empty()).count();
        let mut counts: HashMap<usize, usize> = HashMap::new();
        for v in pv {
            for &o in v {
                *counts.entry(o).or_default() += 1;
            }
        }
        let primary = counts
            .iter()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            .map(|(&o, _)| o);
        let mut pieces: Vec<(usize, usize)> = counts
            .iter()
            .filter(|&(_, &c)| c >= MIN_PIECE)
            .map(|(&o, &c)| (o, c))
            .collect();
        pieces.sort_unstable();
        let detected = n > 0 && covered_n * 2 >= n;

        // Cut positions: where the covering piece changes, and lost tips.
        let mut cuts: Vec<usize> = Vec::new();
        if pieces.len() >= 2 {
            let is_piece = |o: &usize| pieces.iter().any(|p| p.0 == *o);
            let mut last: Option<usize> = None;
            for (i, v) in pv.iter().enumerate() {
                // The vertex's piece: the lowest-index piece covering it.
                if let Some(&o) = v.iter().find(|o| is_piece(o)) {
                    if last.is_some_and(|l| l != o && !v.contains(&l)) {
                        cuts.push(i);
                    }
                    last = Some(o);
                }
            }
            if cuts.is_empty() {
                // Pieces that never hand over directly still cut the fibre.
                cuts.push(n / 2);
            }
        }
        if detected {
            let head = pv.iter().take_while(|v| v.is_empty()).count();
            let tail = pv.iter().rev().take_while(|v| v.is_empty()).count();
            if head > LOST_TIP_PX {
                cuts.push(head);
            }
            if tail > LOST_TIP_PX {
                cuts.push(n - 1 - tail);
            }
        }
        let cut = detected && !cuts.is_empty();
        let tip = (TIP_SHARE * n as f64).ceil() as usize;
        let cut_in_tip = cut && cuts.iter().all(|&i| i.min(n - 1 - i.min(n - 1)) <= tip);

        let together: Vec<u32> = match primary {
            Some(o) => covers[o]
                .iter()
                .filter(|&&(g, c)| {
                    by_id.get(&g).map(|&k| &truth.fibres[k]).is_some_and(|gt| {
                        g != f.id && gt.blob != f.blob && c * 2 >= gt.centreline_px.len()
                    })
                })
                .map(|&(g, _)| g)
                .collect(),
            None => Vec::new(),
        };
        let (merged_with, fused_with): (Vec<u32>, Vec<u32>) =
            together.into_iter().partition(|&g| {
                truth
                    .near_touching_gap(f.id, g)
                    .is_some_and(|gap| gap < MERGE_GAP_PX)
            });
        fibres.push(FibreMatch {
            id: f.id,
            vertices: n,
            covered: if n > 0 {
                covered_n as f64 / n as f64
            } else {
                0.0
            },
            primary,
            owns_primary: primary.is_some_and(|o| owner[o] == Some(f.id)),
            pieces,
            detected,
            cut,
            cut_in_tip,
            fused_with,
            merged_with,
        });
    }
    SceneMatch {
        fibres,
        owner,
        covers,
        by_id,
    }
}
