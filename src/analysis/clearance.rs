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
    if pts.is_empty() || lab.height == 0 {
        return radius;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in pts {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let clamp_row = |v: f64| v.clamp(0.0, (lab.height - 1) as f64) as u32;
    let (ry0, ry1) = (
        clamp_row((y0 - radius).floor()),
        clamp_row((y1 + radius).ceil()),
    );
    let (wx0, wx1) = (x0 - radius, x1 + radius);
    // Other blobs' runs in the window, as (y, x0, x1).
    let mut others: Vec<(f64, f64, f64)> = Vec::new();
    for y in ry0..=ry1 {
        for (r, b) in lab.row(y) {
            if !own.contains(&(b as usize)) && (r.x1 as f64) >= wx0 && (r.x0 as f64) <= wx1 {
                others.push((y as f64, r.x0 as f64, r.x1 as f64));
            }
        }
    }
    let mut best2 = radius * radius;
    for p in pts {
        for &(y, a, b) in &others {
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
            }
        }
    }
    best2.sqrt()
}
