//! The foreground no object is made of: what the result does not list but
//! a hand moving over the stage must still keep clear of.
//!
//! The result lists the objects (fibres, clusters, `too_close` ones, ...),
//! not the trash dropped by its Feret diameter (fines, specks), nor fibres
//! touching the ring (part of the ring's blob). A plan that puts a fibre
//! down somewhere (`pairs`) must know them too. [`Foreground`] is their
//! pixels, as the labelling's runs, inside the region of interest: carried
//! beside the result ([`super::Analysed`]), never on the wire.

use super::inspect::Inspected;
use super::label::{Labelling, Run};
use super::ring::Region;

/// The frame's foreground that no object of the result is made of: the
/// blobs no object was found in (nor took as a bridged tip), inside the
/// ring's circle (pixels beyond it are the ring's, which the result gives
/// as a circle) or anywhere in a frame without a ring.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Foreground {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// The pixels, as horizontal runs in raster order.
    pub runs: Vec<Run>,
}

impl Foreground {
    /// How many pixels it has.
    pub fn area(&self) -> u64 {
        self.runs.iter().map(|r| r.len() as u64).sum()
    }

    /// Its pixels sampled for a distance query: every run's ends and every
    /// `step`-th pixel between, so that every pixel lies within `step / 2`
    /// px of a sample (and on its row).
    ///
    /// ```
    /// use fibregrasp::analysis::foreground::Foreground;
    /// use fibregrasp::analysis::label::Run;
    /// let f = Foreground { width: 20, height: 2, runs: vec![Run { y: 1, x0: 3, x1: 8 }] };
    /// let pts: Vec<_> = f.samples(2).collect();
    /// assert_eq!(pts, vec![[3, 1], [5, 1], [7, 1], [8, 1]]);
    /// assert_eq!(f.area(), 6);
    /// ```
    pub fn samples(&self, step: u32) -> impl Iterator<Item = [u32; 2]> + '_ {
        let step = step.max(1);
        self.runs.iter().flat_map(move |r| {
            let last = (r.x1 - r.x0) % step != 0;
            (r.x0..=r.x1)
                .step_by(step as usize)
                .chain(last.then_some(r.x1))
                .map(move |x| [x, r.y])
        })
    }
}

/// The foreground of `lab` no object of `found` is made of (its blob or
/// its tips), inside `region`'s circle.
pub(super) fn unlisted(
    lab: &Labelling,
    found: &[(usize, Inspected)],
    region: &Region,
) -> Foreground {
    let mut listed = vec![false; lab.blobs.len()];
    for (b, ins) in found {
        listed[*b] = true;
        for &q in &ins.tips {
            listed[q] = true;
        }
    }
    let circle = region.circle();
    let mut runs = Vec::new();
    for (run, &blob) in lab.runs.iter().zip(&lab.run_blob) {
        if listed[blob as usize] {
            continue;
        }
        let Some(c) = circle else {
            runs.push(*run);
            continue;
        };
        let dy = run.y as f64 - c.center[1];
        if dy.abs() >= c.radius {
            continue;
        }
        let half = (c.radius * c.radius - dy * dy).sqrt();
        let (lo, hi) = (c.center[0] - half, c.center[0] + half);
        let x0 = (run.x0 as f64).max(lo.ceil());
        let x1 = (run.x1 as f64).min(hi.floor());
        if x0 <= x1 {
            runs.push(Run {
                y: run.y,
                x0: x0 as u32,
                x1: x1 as u32,
            });
        }
    }
    Foreground {
        width: lab.width,
        height: lab.height,
        runs,
    }
}
