//! Clearance: the distance from a fibre's skeleton to the nearest foreground
//! pixel of any *other* blob — other fibres, trash, clusters and the ring
//! alike (the paper's d_min test).
//!
//! The search is limited to a radius R (the `clearance_search` parameter,
//! at least 2·d_min): only the runs of other blobs in the fibre's bounding
//! box grown by R are collected, straight from the labelling's row index,
//! and each skeleton point is compared with those runs (a run's nearest
//! pixel to a point is found in constant time). No image-sized pass is made
//! per fibre; an isolated fibre, the common case, has no runs to compare.

use super::label::Labelling;

/// The clearance of blob `blob` measured from `pts` (image coordinates),
/// capped at `radius`.
///
/// ```
/// use fibregrasp::analysis::clearance::clearance;
/// use fibregrasp::analysis::label::{label, Connectivity};
/// let mut img = image::GrayImage::new(30, 10);
/// for x in 2..10 { img.put_pixel(x, 5, image::Luma([255])); }  // the fibre
/// img.put_pixel(16, 1, image::Luma([255]));                     // a speck
/// let lab = label(&img, Connectivity::Eight);
/// // Blobs are numbered in scan order: the speck (row 1) is 0, the fibre 1.
/// let skeleton: Vec<[f64; 2]> = (2..10).map(|x| [x as f64, 5.0]).collect();
/// let c = clearance(&lab, 1, &skeleton, 20.0);
/// assert!((c - (49.0f64 + 16.0).sqrt()).abs() < 1e-9);
/// assert_eq!(clearance(&lab, 1, &skeleton, 5.0), 5.0);
/// ```
pub fn clearance(lab: &Labelling, blob: usize, pts: &[[f64; 2]], radius: f64) -> f64 {
    clearance_of(lab, &[blob], pts, radius)
}

/// The clearance of a fibre made of the blobs `own` (its main blob and tips
/// cut off from it by a dim stretch) measured from `pts`, capped at `radius`.
pub fn clearance_of(lab: &Labelling, own: &[usize], pts: &[[f64; 2]], radius: f64) -> f64 {
    nearest_other(lab, own, pts, radius).distance
}

/// The nearest foreground of another blob, the evidence of a clearance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest {
    /// The clearance (px), capped at the search radius.
    pub distance: f64,
    /// The point of `pts` it is measured from; `None` when nothing lies
    /// within the radius.
    pub from: Option<[f64; 2]>,
    /// The other blob's nearest pixel centre.
    pub to: Option<[f64; 2]>,
    /// That blob.
    pub blob: Option<usize>,
}

/// [`clearance_of`] with where it is measured from and to, and which blob
/// is nearest.
///
/// ```
/// use fibregrasp::analysis::clearance::nearest_other;
/// use fibregrasp::analysis::label::{label, Connectivity};
/// let mut img = image::GrayImage::new(30, 10);
/// for x in 2..10 { img.put_pixel(x, 5, image::Luma([255])); }  // the fibre
/// for y in 1..3 { img.put_pixel(16, y, image::Luma([255])); }   // a speck
/// let lab = label(&img, Connectivity::Eight);
/// let skeleton: Vec<[f64; 2]> = (2..10).map(|x| [x as f64, 5.0]).collect();
/// let n = nearest_other(&lab, &[1], &skeleton, 20.0);
/// assert_eq!((n.from, n.to, n.blob), (Some([9.0, 5.0]), Some([16.0, 2.0]), Some(0)));
/// ```
pub fn nearest_other(lab: &Labelling, own: &[usize], pts: &[[f64; 2]], radius: f64) -> Nearest {
    let mut out = Nearest {
        distance: radius,
        from: None,
        to: None,
        blob: None,
    };
    if pts.is_empty() || lab.height == 0 {
        return out;
    }
    let others = other_runs_near(lab, own, pts, radius);
    let mut best2 = radius * radius;
    // The point and run of the best so far, resolved to pixels at the end.
    let mut best: Option<(usize, usize)> = None;
    for (i, p) in pts.iter().enumerate() {
        // `others` is in row order: only the rows within the best distance
        // so far (and a pixel more) can come nearer; the test below skips
        // the others, in the same order, so nothing else changes.
        let reach = best2.sqrt() + 1.0;
        let lo = others.partition_point(|o| o.0 < p[1] - reach);
        let hi = others.partition_point(|o| o.0 <= p[1] + reach);
        for (k, &(y, a, b, _)) in others.iter().enumerate().take(hi).skip(lo) {
            let dy = y - p[1];
            let dy2 = dy * dy;
            if dy2 >= best2 {
                continue;
            }
            let dx = if p[0] < a {
                a - p[0]
            } else if p[0] > b {
                p[0] - b
            } else {
                0.0
            };
            let d2 = dx * dx + dy2;
            if d2 < best2 {
                best2 = d2;
                best = Some((i, k));
            }
        }
    }
    out.distance = best2.sqrt();
    if let Some((i, k)) = best {
        let (p, (y, a, b, blob)) = (pts[i], others[k]);
        out.from = Some(p);
        out.to = Some([p[0].round().clamp(a, b), y]);
        out.blob = Some(blob as usize);
    }
    out
}

/// The runs of blobs other than `own` in the window `reach` around the
/// bounding box of `pts`, as (y, x0, x1, blob) in row order: what the
/// pixel search and its sub-pixel refinement both measure against.
/// `pts` must not be empty and `lab` must have rows.
pub(crate) fn other_runs_near(
    lab: &Labelling,
    own: &[usize],
    pts: &[[f64; 2]],
    reach: f64,
) -> Vec<(f64, f64, f64, u32)> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in pts {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let clamp_row = |v: f64| v.clamp(0.0, (lab.height - 1) as f64) as u32;
    let (ry0, ry1) = (
        clamp_row((y0 - reach).floor()),
        clamp_row((y1 + reach).ceil()),
    );
    let (wx0, wx1) = (x0 - reach, x1 + reach);
    let mut others = Vec::new();
    for y in ry0..=ry1 {
        for (r, b) in lab.row(y) {
            if !own.contains(&(b as usize)) && (r.x1 as f64) >= wx0 && (r.x0 as f64) <= wx1 {
                others.push((y as f64, r.x0 as f64, r.x1 as f64, b));
            }
        }
    }
    others
}
