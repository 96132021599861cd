//! The foreground no object is made of: what the result does not list but
//! a hand moving over the stage must still keep clear of.
//!
//! The result lists the objects (fibres, clusters, `too_close` ones, ...),
//! not the trash dropped by its Feret diameter (fines, specks), nor fibres
//! touching the ring (part of the ring's blob). A plan that puts a fibre
//! down somewhere (`pairs`) must know them too, and the objects' edges as
//! they are (a skeleton is shorter than its fibre by about its width at
//! either end, and a cluster's width is not measured). [`Foreground`] is
//! the frame's foreground pixels, as the labelling's runs, each with the
//! object it is part of (none for the unlisted), inside the region of
//! interest: carried beside the result ([`super::Analysed`]), never on
//! the wire.

use super::inspect::Inspected;
use super::label::{Labelling, Run};
use super::ring::Region;

/// The frame's foreground: every blob's pixels, each run with the object
/// of the result it is part of (its blob or a bridged tip of it), `None`
/// for what no object is made of; inside the ring's circle less
/// [`RING_INSET_PX`] (pixels beyond it are the ring's own, which the
/// result gives as a circle), or anywhere in a frame without a ring.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Foreground {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// The pixels, as horizontal runs in raster order.
    pub runs: Vec<Run>,
    /// Per run, the index in the result's `objects` of the object it is
    /// part of; `None`: no object (trash, specks, fibres touching the ring).
    pub owner: Vec<Option<u32>>,
}

/// How far (px) inside the ring's circle the foreground stops: the ring's
/// own edge is rough by a pixel or so, and is not to count as foreground
/// in the well.
pub const RING_INSET_PX: f64 = 2.0;

impl Foreground {
    /// How many pixels it has.
    pub fn area(&self) -> u64 {
        self.runs.iter().map(|r| r.len() as u64).sum()
    }

    /// Its edge pixels sampled for a distance query, with their owners:
    /// every run's ends, and from the pixel after the first every
    /// `step`-th pixel that has no foreground above or below it (the
    /// nearest foreground pixel to a point outside is an edge pixel).
    ///
    /// ```
    /// use fibregrasp::analysis::foreground::Foreground;
    /// use fibregrasp::analysis::label::Run;
    /// let runs = vec![Run { y: 1, x0: 3, x1: 8 }, Run { y: 2, x0: 3, x1: 5 }];
    /// let f = Foreground { width: 20, height: 3, runs, owner: vec![Some(0), None] };
    /// let pts = f.edge_samples(2);
    /// assert_eq!(pts, vec![([3, 1], Some(0)), ([4, 1], Some(0)), ([6, 1], Some(0)),
    ///                      ([8, 1], Some(0)), ([3, 2], None), ([4, 2], None), ([5, 2], None)]);
    /// assert_eq!(f.area(), 9);
    /// ```
    pub fn edge_samples(&self, step: u32) -> Vec<([u32; 2], Option<u32>)> {
        let step = step.max(1) as usize;
        // Where each row's runs start, for the rows above and below.
        let mut row_start = vec![0usize; self.height as usize + 2];
        for r in &self.runs {
            row_start[r.y as usize + 1] += 1;
        }
        for y in 1..row_start.len() {
            row_start[y] += row_start[y - 1];
        }
        let covered = |y: i64, x: u32| {
            if y < 0 || y >= self.height as i64 {
                return false;
            }
            let row = &self.runs[row_start[y as usize]..row_start[y as usize + 1]];
            let i = row.partition_point(|r| r.x1 < x);
            i < row.len() && row[i].x0 <= x
        };
        let mut out = Vec::new();
        for (r, &o) in self.runs.iter().zip(&self.owner) {
            let y = r.y as i64;
            out.push(([r.x0, r.y], o));
            for x in (r.x0 + 1..r.x1).step_by(step) {
                if !covered(y - 1, x) || !covered(y + 1, x) {
                    out.push(([x, r.y], o));
                }
            }
            if r.x1 > r.x0 {
                out.push(([r.x1, r.y], o));
            }
        }
        out
    }
}

/// The foreground of `lab`, each run with the object of `found` (in its
/// order, the objects' numbering) it is part of, inside `region`'s circle.
pub(super) fn of_frame(
    lab: &Labelling,
    found: &[(usize, Inspected)],
    region: &Region,
) -> Foreground {
    let mut by_blob: Vec<Option<u32>> = vec![None; lab.blobs.len()];
    for (i, (b, ins)) in found.iter().enumerate() {
        by_blob[*b] = Some(i as u32);
        for &q in &ins.tips {
            by_blob[q] = Some(i as u32);
        }
    }
    let circle = region.circle();
    let mut runs = Vec::new();
    let mut owner = Vec::new();
    for (run, &blob) in lab.runs.iter().zip(&lab.run_blob) {
        let o = by_blob[blob as usize];
        let Some(c) = circle else {
            runs.push(*run);
            owner.push(o);
            continue;
        };
        let r = c.radius - RING_INSET_PX;
        let dy = run.y as f64 - c.center[1];
        if dy.abs() >= r {
            continue;
        }
        let half = (r * r - dy * dy).sqrt();
        let (lo, hi) = (c.center[0] - half, c.center[0] + half);
        let x0 = (run.x0 as f64).max(lo.ceil());
        let x1 = (run.x1 as f64).min(hi.floor());
        if x0 <= x1 {
            runs.push(Run {
                y: run.y,
                x0: x0 as u32,
                x1: x1 as u32,
            });
            owner.push(o);
        }
    }
    Foreground {
        width: lab.width,
        height: lab.height,
        runs,
        owner,
    }
}
