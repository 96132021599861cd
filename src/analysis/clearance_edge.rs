//! The clearance to sub-pixel: where the nearest other object's edge lies
//! between the pixels, read from the grey levels along the direction
//! between the two objects.
//!
//! The pixel search of [`super::clearance`] measures to the centre of the
//! other object's nearest foreground pixel, a whole-pixel answer that
//! errs by up to a pixel either way (11 µm at 11 µm/px): a fibre whose true
//! clearance is just under d_min could pass the test, one just over fail
//! it. Here the other object's edge is put where its grey profile, read
//! along the line from that pixel towards the fibre, falls to half of its
//! peak above the background: the half-maximum edge the widths use, which
//! on a wide object is the drawn edge and on a thin blurred one lies a
//! little outside it (so the clearance errs short, towards `too_close`).
//! The fibre's side is its sub-pixel centreline, not the skeleton's pixels.

use image::GrayImage;

use super::clearance::{other_runs_near, Nearest};
use super::label::Labelling;
use super::sample::bilinear;
use crate::geom::dist;

/// How far (px) beyond the nearest pixel's distance another pixel can
/// still be the nearest edge: a pixel's edge lies within about a pixel of
/// its centre, and a candidate must be within twice that to win.
const CANDIDATE_SLACK_PX: f64 = 2.0;

/// Most candidates refined (the nearest first): beside a long neighbour
/// every point of the centreline has one, all about as near.
const MAX_CANDIDATES: usize = 256;

/// Step (px) of the profile read across the edge.
const STEP_PX: f64 = 0.25;

/// How deep (px) into the other object its peak is looked for: beyond the
/// half-width of the widest fibre the blur leaves a peak to.
const DEPTH_PX: f64 = 8.0;

/// How far (px) the edge may lie beyond the pixel centre towards the
/// fibre, and inside it: the profile of a foreground pixel crosses its
/// half maximum within a pixel and a half; a profile that does not (a
/// valley between divided parts, a grey plateau) is held at the pixel's
/// own distance less [`MAX_OUT_PX`], the short side.
const MAX_OUT_PX: f64 = 1.0;
const MAX_IN_PX: f64 = 1.5;

/// The grey image and its background, which the half-maximum edge is read
/// from.
#[derive(Debug, Clone, Copy)]
pub struct EdgeImage<'a> {
    /// The grey image the foreground was labelled from (inverted for dark
    /// fibres, flattened).
    pub grey: &'a GrayImage,
    /// Its background's grey level: the bottom of the half maximum.
    pub background: f64,
}

/// Where, along the unit direction `u` from the pixel centre `q` of
/// another object towards the fibre, that object's grey profile falls to
/// half of its peak above the background: the offset (px, positive
/// towards the fibre), within −1.5..=1.0 px (`MAX_IN_PX`, `MAX_OUT_PX`).
///
/// ```
/// use fibregrasp::analysis::clearance_edge::{edge_offset, EdgeImage};
/// // A bar of 200 over a background of 0, columns 0–9, with a
/// // partly covered column 10 (60): between x = 9 and 10 the grey falls
/// // by 140 a pixel, to the half maximum (100) at 9 + 100/140.
/// let mut img = image::GrayImage::new(30, 5);
/// for y in 0..5 {
///     for x in 0..10 { img.put_pixel(x, y, image::Luma([200])); }
///     img.put_pixel(10, y, image::Luma([60]));
/// }
/// let e = EdgeImage { grey: &img, background: 0.0 };
/// let s = edge_offset(&e, [9.0, 2.0], [1.0, 0.0]);
/// assert!((s - 100.0 / 140.0).abs() < 1e-9, "{s}");
/// // Read from the other side, the same edge lies inwards of x = 11.
/// let s = edge_offset(&e, [11.0, 2.0], [-1.0, 0.0]);
/// assert!(s.abs() < 1.5);
/// ```
pub fn edge_offset(img: &EdgeImage, q: [f64; 2], u: [f64; 2]) -> f64 {
    let at = |s: f64| bilinear(img.grey, [q[0] + s * u[0], q[1] + s * u[1]]);
    // The peak: the brightest sample from the pixel inwards, read until
    // the profile has fallen well below it again (the far edge of a thin
    // fibre; a wide object reads on to DEPTH_PX).
    let n_in = (DEPTH_PX / STEP_PX) as i32;
    let (mut peak, mut k_peak) = (at(0.0), 0i32);
    for k in 1..=n_in {
        let v = at(-(k as f64) * STEP_PX);
        if v > peak {
            (peak, k_peak) = (v, k);
        }
        if v < img.background + 0.25 * (peak - img.background) {
            break;
        }
    }
    let half = img.background + 0.5 * (peak - img.background);
    // From the peak outwards to the first sample below the half maximum.
    let n_out = (MAX_OUT_PX / STEP_PX) as i32;
    let mut prev = (-(k_peak as f64) * STEP_PX, peak);
    for k in (-k_peak + 1)..=n_out {
        let s = k as f64 * STEP_PX;
        let v = at(s);
        if v < half {
            let (s0, v0) = prev;
            let t = if v0 > v { (v0 - half) / (v0 - v) } else { 0.0 };
            return (s0 + t * (s - s0)).clamp(-MAX_IN_PX, MAX_OUT_PX);
        }
        prev = (s, v);
    }
    MAX_OUT_PX
}

/// The nearest other object's edge to the centreline `line_pts` (the
/// fibre's sub-pixel centreline, sampled), refined from the pixel search's
/// `pixel` answer (over the same blobs `own` excluded, capped at
/// `radius`): every other blob's pixel within `CANDIDATE_SLACK_PX` of
/// the nearest one's distance is measured to its half-maximum edge
/// ([`edge_offset`]), and the nearest of those is the clearance. Nothing
/// within the radius: `pixel` as it is.
pub fn refine(
    lab: &Labelling,
    img: &EdgeImage,
    own: &[usize],
    line_pts: &[[f64; 2]],
    pixel: Nearest,
    radius: f64,
) -> Nearest {
    if pixel.blob.is_none() || line_pts.is_empty() || lab.height == 0 {
        return pixel;
    }
    // The centreline's own nearest pixel distance bounds the candidates:
    // the skeleton's pixel answer may lie half a pixel nearer or farther.
    let reach = pixel.distance + CANDIDATE_SLACK_PX + 1.0;
    let others = other_runs_near(lab, own, line_pts, reach);
    // Each centreline point's nearest pixel of each run near enough.
    let mut cands: Vec<(f64, [f64; 2], [f64; 2], u32)> = Vec::new();
    for &p in line_pts {
        for &(y, a, b, blob) in &others {
            let dy = y - p[1];
            if dy.abs() >= reach {
                continue;
            }
            let q = [p[0].round().clamp(a, b), y];
            let d = dist(p, q);
            if d < reach {
                cands.push((d, p, q, blob));
            }
        }
    }
    if cands.is_empty() {
        return pixel;
    }
    cands.sort_by(|a, b| a.0.total_cmp(&b.0));
    let limit = cands[0].0 + CANDIDATE_SLACK_PX;
    let mut best = pixel;
    best.distance = f64::INFINITY;
    for &(d, p, q, blob) in cands.iter().take(MAX_CANDIDATES) {
        if d > limit {
            break;
        }
        if d <= 0.0 {
            // The centreline on another blob's pixel: no clearance.
            return Nearest {
                distance: 0.0,
                from: Some(p),
                to: Some(q),
                blob: Some(blob as usize),
            };
        }
        let u = [(p[0] - q[0]) / d, (p[1] - q[1]) / d];
        let s = edge_offset(img, q, u);
        let e = (d - s).max(0.0);
        if e < best.distance {
            best = Nearest {
                distance: e,
                from: Some(p),
                to: Some([q[0] + s * u[0], q[1] + s * u[1]]),
                blob: Some(blob as usize),
            };
        }
    }
    best.distance = best.distance.min(radius);
    best
}

/// `line`'s points every half pixel of arc length, its ends included: the
/// sub-pixel centreline the clearance is measured from.
pub fn sample_line(line: &super::polyline::Polyline) -> Vec<[f64; 2]> {
    let len = line.length();
    let n = (len / 0.5).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| line.point_at(len * i as f64 / n as f64))
        .collect()
}
