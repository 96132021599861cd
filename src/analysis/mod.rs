//! The paper's fibre detection and inspection, as a pure library: an image in,
//! an [`AnalysisResult`] out. Nothing here knows of cameras, threads or sockets.
//!
//! One module per stage, each a pure function over image buffers:
//! [`threshold`] → [`label`] → [`ring`] → trash removal by [`geometry`]'s
//! Feret diameter (with a second look at pieces of fibres cut by a dim
//! stretch) → [`closing`] → [`skeleton`] → [`prune`] (and the overlap
//! test) → [`centreline`] → [`width`] → [`clearance`] → [`grasp`].
//! After labelling, every stage works on one blob's bounding box (grown by a
//! small pad), never on the whole image again.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::time::Instant;

use image::GrayImage;

use crate::contract::{AnalysisResult, FibreObject, Grasp, Ring, Status, Timing, SCHEMA};
use crate::params::{AnalysisParams, PixelParams};

pub mod centreline;
pub mod clearance;
pub mod closing;
pub mod geometry;
pub mod grasp;
pub mod label;
pub mod polyline;
pub mod prune;
pub mod ring;
pub mod skeleton;
pub mod threshold;
pub mod width;

use geometry::PIXEL_EXTENT;
use grasp::{GraspRules, GraspSearch};
use label::{Connectivity, Labelling};
use polyline::Polyline;

/// Stage timings, accumulated over blobs.
struct Stopwatch {
    stages: BTreeMap<String, f64>,
    last: Instant,
}

impl Stopwatch {
    fn new() -> Self {
        Stopwatch {
            stages: BTreeMap::new(),
            last: Instant::now(),
        }
    }

    /// Charges the time since the last lap to `stage`.
    fn lap(&mut self, stage: &str) {
        let now = Instant::now();
        let ms = (now - self.last).as_secs_f64() * 1e3;
        *self.stages.entry(stage.to_string()).or_insert(0.0) += ms;
        self.last = now;
    }
}

/// Analyses one grey image with validated parameters.
pub fn analyze(image: &GrayImage, params: &AnalysisParams) -> AnalysisResult {
    let start = Instant::now();
    let pp = params.to_pixels();
    let mut sw = Stopwatch::new();

    // 1. Binarisation.
    let grey: Cow<GrayImage> = if pp.invert {
        Cow::Owned(threshold::invert(image))
    } else {
        Cow::Borrowed(image)
    };
    let hist = sampled_histogram(&grey);
    let t = pp
        .threshold
        .unwrap_or_else(|| threshold::triangle_threshold(&hist));
    let background = threshold::background_level(&hist) as f64;
    sw.lap("threshold");

    // 2. Labelling, reading the grey image at T directly (the binary image
    // of `threshold::binarize` is never written).
    let lab = label::label_at(&grey, t, Connectivity::Eight);
    sw.lap("label");

    // 3. Ring and region of interest.
    let region = ring::find_region(&lab, pp.ring, pp.ring_min_diameter, pp.border_margin);
    sw.lap("ring");

    let ctx = BlobContext {
        lab: &lab,
        grey: &grey,
        pp: &pp,
        background,
        level: t as f64,
        rules: GraspRules::from_params(&pp),
        um_per_px: params.um_per_px,
    };
    // Blob index and object, in blob order at the end.
    let mut found: Vec<(usize, FibreObject)> = Vec::new();
    // Blobs that are some object's bridged tip: part of that fibre.
    let mut absorbed = vec![false; lab.blobs.len()];
    // Blobs below L_min that may be a fibre cut by a dim stretch (see below).
    let mut cut_candidates: Vec<(usize, f64, Vec<[f64; 2]>)> = Vec::new();
    let rescue_min = if pp.tip_bridge > 0.0 {
        (pp.l_min - pp.tip_bridge) / 2.0
    } else {
        f64::INFINITY
    };
    for b in 0..lab.blobs.len() {
        if !region.contains_blob(&lab, b) {
            continue;
        }
        // 4. Trash removal by Feret diameter (the bounding box's diagonal
        // bounds it, which spares the hull of most specks).
        let [x0, y0, x1, y1] = lab.blobs[b].bbox;
        let diag = ((x1 - x0) as f64).hypot((y1 - y0) as f64) + PIXEL_EXTENT;
        if diag < pp.l_min.min(rescue_min) {
            sw.lap("trash");
            continue;
        }
        let hull = geometry::blob_hull(&lab, b);
        let feret = geometry::diameter(&hull) + PIXEL_EXTENT;
        sw.lap("trash");
        if feret < pp.l_min {
            if feret >= rescue_min {
                cut_candidates.push((b, feret, hull));
            }
            continue;
        }
        let (obj, tips) = ctx.inspect(b, &hull, feret > pp.l_max, &mut sw);
        for q in tips {
            absorbed[q] = true;
        }
        found.push((b, obj));
    }

    // Beyond the paper: a fibre cut by a dim stretch into pieces that are
    // each shorter than L_min is still a fibre when its bridged pieces
    // together reach L_min. Larger pieces first, so that a fibre is found
    // from its main piece, and every piece belongs to one object at most.
    cut_candidates.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    for (b, _, hull) in cut_candidates {
        if absorbed[b] || !could_bridge_to_l_min(&lab, b, &pp) {
            continue;
        }
        let (obj, tips) = ctx.inspect(b, &hull, false, &mut sw);
        if tips.is_empty() || tips.iter().any(|&q| absorbed[q]) {
            continue;
        }
        let mut pts = hull;
        for &q in &tips {
            pts.extend(geometry::blob_hull(&lab, q));
        }
        let feret = geometry::diameter(&geometry::convex_hull(pts)) + PIXEL_EXTENT;
        sw.lap("trash");
        if feret < pp.l_min || feret > pp.l_max {
            continue;
        }
        absorbed[b] = true;
        for q in tips {
            absorbed[q] = true;
        }
        found.push((b, obj));
    }
    found.sort_by_key(|(b, _)| *b);
    let objects: Vec<FibreObject> = found
        .into_iter()
        .enumerate()
        .map(|(i, (_, mut obj))| {
            obj.id = i as u32;
            obj
        })
        .collect();

    let ring = region.circle().map(|c| Ring {
        center_px: c.center,
        inner_radius_px: c.radius,
    });
    AnalysisResult {
        schema: SCHEMA.to_string(),
        width: image.width(),
        height: image.height(),
        um_per_px: params.um_per_px,
        params: params.to_document(t),
        ring,
        objects,
        timing_ms: Timing {
            total: start.elapsed().as_secs_f64() * 1e3,
            stages: sw.stages,
        },
    }
}

/// Whether some other blob lies within `tip_bridge` of blob `b`'s bounding
/// box such that the box around both is long enough for L_min: a cheap
/// test that spares the inspection of pieces with nothing to bridge to.
fn could_bridge_to_l_min(lab: &Labelling, b: usize, pp: &PixelParams) -> bool {
    let [x0, y0, x1, y1] = lab.blobs[b].bbox.map(|v| v as f64);
    lab.blobs.iter().enumerate().any(|(q, other)| {
        if q == b {
            return false;
        }
        let [u0, v0, u1, v1] = other.bbox.map(|v| v as f64);
        let gap_x = (u0 - x1).max(x0 - u1).max(0.0);
        let gap_y = (v0 - y1).max(y0 - v1).max(0.0);
        if gap_x.hypot(gap_y) > pp.tip_bridge + 1.0 {
            return false;
        }
        let (w, h) = (x1.max(u1) - x0.min(u0), y1.max(v1) - y0.min(v0));
        w.hypot(h) + PIXEL_EXTENT >= pp.l_min
    })
}

/// The histogram of every fourth row: enough for the triangle threshold and
/// the background level at a quarter of the cost.
fn sampled_histogram(img: &GrayImage) -> [u32; 256] {
    let mut h = [0u32; 256];
    let w = img.width() as usize;
    if w == 0 {
        return h;
    }
    for row in img.as_raw().chunks_exact(w).step_by(4) {
        for &v in row {
            h[v as usize] += 1;
        }
    }
    h
}

/// What every blob's inspection needs from the whole image.
struct BlobContext<'a> {
    lab: &'a Labelling,
    grey: &'a GrayImage,
    pp: &'a PixelParams,
    background: f64,
    /// The threshold T as a grey level.
    level: f64,
    rules: GraspRules,
    um_per_px: f64,
}

/// A blob's pixels in a padded window of its bounding box.
struct Window {
    /// Image coordinates of the buffer's pixel (0, 0).
    ox: i64,
    oy: i64,
    w: usize,
    buf: Vec<u8>,
}

impl Window {
    fn to_image(&self, i: usize) -> [f64; 2] {
        [
            (i % self.w) as f64 + self.ox as f64,
            (i / self.w) as f64 + self.oy as f64,
        ]
    }
}

impl BlobContext<'_> {
    /// Stages 5–11 for one blob that survived trash removal.
    fn inspect(
        &self,
        b: usize,
        hull: &[[f64; 2]],
        too_long: bool,
        sw: &mut Stopwatch,
    ) -> (FibreObject, Vec<usize>) {
        let blob = &self.lab.blobs[b];
        let pp = self.pp;
        // 5. Closing, in a window padded for the disc and the thinning.
        let pad = pp.closing_radius as i64 + 2;
        let [x0, y0, x1, y1] = blob.bbox;
        let (ox, oy) = (x0 as i64 - pad, y0 as i64 - pad);
        let w = (x1 - x0) as usize + 1 + 2 * pad as usize;
        let h = (y1 - y0) as usize + 1 + 2 * pad as usize;
        // On the blob's runs, so the cost follows the blob, not its window.
        let runs = closing::RowRuns::from_row_runs(
            w,
            h,
            self.lab.blob_runs(b).map(|r| {
                let (a, z) = ((r.x0 as i64 - ox) as u32, (r.x1 as i64 - ox) as u32);
                ((r.y as i64 - oy) as usize, [a, z])
            }),
        );
        let closed_runs = closing::close_runs(&runs, pp.closing_radius);
        let closed = Window {
            ox,
            oy,
            w,
            buf: closed_runs.to_buffer(),
        };
        sw.lap("closing");

        // 6. Thinning.
        let mut skel = closed.buf.clone();
        let mut pts: Vec<usize> = closed_runs.indices();
        skeleton::thin_points(&mut skel, w, &mut pts);
        sw.lap("skeleton");

        // 7–8. Pruning and the branch-point / loop test.
        prune::prune_points(&mut skel, w, &mut pts, pp.lambda);
        let shape = prune::shape(&skel, w, &pts);
        sw.lap("prune");

        let mut obj = FibreObject::new(0, Status::TooLong, blob.bbox, blob.area, Vec::new());
        let raster_skeleton = |pts: &[usize]| -> Vec<[u32; 2]> {
            let mut v: Vec<usize> = pts.to_vec();
            v.sort_unstable();
            v.iter()
                .map(|&i| {
                    let p = closed.to_image(i);
                    [p[0] as u32, p[1] as u32]
                })
                .collect()
        };
        if too_long || shape.overlapping() {
            obj.status = if too_long {
                Status::TooLong
            } else {
                Status::Overlapping
            };
            obj.skeleton_px = raster_skeleton(&pts);
            return (obj, Vec::new());
        }

        // 10–11. The ordered, smoothed, tip-extended centreline.
        let start = shape.ends.iter().copied().min().or(pts.first().copied());
        let Some(start) = start else {
            // Nothing left of the skeleton: treat as too short to search.
            obj.status = Status::TooShort;
            return (obj, Vec::new());
        };
        let order = centreline::order_path(&skel, w, start);
        obj.skeleton_px = order
            .iter()
            .map(|&i| {
                let p = closed.to_image(i);
                [p[0] as u32, p[1] as u32]
            })
            .collect();
        let chain: Vec<[f64; 2]> = order.iter().map(|&i| closed.to_image(i)).collect();
        let smoothed = Polyline::new(centreline::smooth(&chain, centreline::SMOOTHING_SIGMA));
        sw.lap("centreline");

        // 12. The distance-transform width profile: a coarse width for the
        // centroid's reach, the tips and the outline.
        let local: Vec<[f64; 2]> = smoothed
            .points()
            .iter()
            .map(|p| [p[0] - ox as f64, p[1] - oy as f64])
            .collect();
        let profile = width::width_profile(&closed.buf, w, h, &local);
        let med = width::median(&profile).unwrap_or(1.0);
        let spacing = if local.len() > 1 {
            smoothed.length() / (local.len() - 1) as f64
        } else {
            1.0
        };
        // The profile tapers near the skeleton's ends: leave one width out.
        let skip = ((med / spacing).ceil() as usize).min(profile.len() / 4);
        let width_px = width::median(&profile[skip..profile.len() - skip]).unwrap_or(med);
        sw.lap("width");

        // Sub-pixel: the intensity centroid across the fibre, smoothed again.
        let sample = |p: [f64; 2]| bilinear(self.grey, p);
        let smoothed = {
            let refined =
                centreline::refine_by_centroid(smoothed.points(), sample, width_px / 2.0 + 2.0);
            Polyline::new(centreline::smooth(&refined, centreline::SMOOTHING_SIGMA))
        };
        let (line, tips) = self.extend_tips(b, &smoothed, &chain, width_px);
        sw.lap("centreline");

        // The half-maximum width across the refined centreline, and the
        // double-width test on it.
        let (hm, peaks) = width::half_max_widths(
            smoothed.points(),
            sample,
            self.background,
            self.level,
            width_px / 2.0 + 1.5,
            2.0 * width_px + 4.0,
        );
        let trim = skip.min(hm.len() / 4);
        let core = &hm[trim..hm.len() - trim];
        let width_hm = width::median(core).unwrap_or(width_px);
        let double = width::has_double_width(
            core,
            &peaks[trim..peaks.len() - trim],
            spacing,
            &width::DoubleWidth {
                ratio: pp.double_width_ratio,
                min_len: pp.double_width_min,
                step_len: pp.double_width_step,
                step_ratio: pp.double_width_step_ratio,
                max_width: pp.fibre_width_max,
            },
        );
        sw.lap("width");
        let um = |px: f64| px * self.um_per_px();
        let length = line.length();
        let f_max = outline_f_max(&smoothed, &profile, width_px, &line)
            .unwrap_or_else(|| geometry::min_area_rect(hull).long + PIXEL_EXTENT);
        obj.length_um = Some(um(length));
        // Curl is non-negative by definition (F_max ≤ L(n)); the outline's
        // rectangle can come out a hair longer than the centreline of a
        // straight fibre.
        obj.curl = Some(if f_max > 0.0 {
            (length / f_max - 1.0).max(0.0)
        } else {
            0.0
        });
        obj.width_um = Some(um(width_hm));
        if double {
            // Two fibres side by side: not a single fibre after all.
            obj.status = Status::Overlapping;
            obj.length_um = None;
            obj.curl = None;
            obj.width_um = None;
            return (obj, tips);
        }

        // 9. Clearance, from the skeleton and the tips.
        let mut probe = chain.clone();
        probe.push(line.point_at(0.0));
        probe.push(line.point_at(length));
        // The fibre's own tips beyond a dim stretch are no neighbours.
        if !tips.is_empty() {
            probe.extend_from_slice(line.points());
        }
        let mut own = vec![b];
        own.extend_from_slice(&tips);
        let clear = clearance::clearance_of(self.lab, &own, &probe, pp.clearance_search);
        obj.clearance_um = Some(um(clear));
        sw.lap("clearance");
        if clear < pp.d_min {
            obj.status = Status::TooClose;
            return (obj, tips);
        }

        // Steps 2–4: the grasp search.
        let found = grasp::search(&line, &self.rules);
        sw.lap("grasp");
        match found {
            GraspSearch::TooShort => obj.status = Status::TooShort,
            GraspSearch::NoGraspPoints => obj.status = Status::NoGraspPoints,
            GraspSearch::Found(g) => {
                obj.status = Status::Graspable;
                obj.grasp = Some(Grasp {
                    points_px: g.points,
                    span_um: um(g.span),
                    axis_deg: g.axis_deg,
                    points_stage_um: None,
                    table_rotation_deg: None,
                });
            }
        }
        (obj, tips)
    }

    fn um_per_px(&self) -> f64 {
        self.um_per_px
    }

    /// Extends both ends of the smoothed centreline to the fibre's tips.
    ///
    /// Where the fibre goes on beyond an end through a dim (twisted) stretch
    /// below the threshold to a cut-off piece — a blob too small to be an
    /// object, lying along the fibre's ridge — the end follows the ridge to
    /// that piece's tip ([`centreline::bridge_tip`]), and the piece's blob is
    /// returned as part of the fibre, so that it counts neither as a
    /// neighbour for the clearance nor as a shorter fibre for the grasp.
    fn extend_tips(
        &self,
        blob: usize,
        smoothed: &Polyline,
        chain: &[[f64; 2]],
        width_px: f64,
    ) -> (Polyline, Vec<usize>) {
        if smoothed.len() < 2 {
            return (smoothed.clone(), Vec::new());
        }
        let half = width_px / 2.0;
        let sample = |p: [f64; 2]| bilinear(self.grey, p);
        let n = chain.len();
        let near = (n / 3).clamp(1, 15);
        let mut ext = [half, half];
        let mut bridged: [Option<Vec<[f64; 2]>>; 2] = [None, None];
        let mut tips = Vec::new();
        for (k, at_start) in [(0usize, true), (1, false)] {
            let Some(dir) = centreline::end_tangent(smoothed, at_start, centreline::TANGENT_SPAN)
            else {
                continue;
            };
            let own: Vec<f64> = if at_start {
                chain[..near].iter().map(|&p| sample(p)).collect()
            } else {
                chain[n - near..].iter().map(|&p| sample(p)).collect()
            };
            let peak = width::median(&own).unwrap_or(0.0);
            let level = (peak + self.background) / 2.0;
            if peak - self.background < 4.0 {
                continue;
            }
            let end = if at_start {
                smoothed.point_at(0.0)
            } else {
                smoothed.point_at(smoothed.length())
            };
            if let Some(e) =
                centreline::tip_extension(sample, end, dir, level, 2.0 * width_px + 4.0)
            {
                ext[k] = e;
            }
            if let Some((path, pieces)) = self.bridge(blob, end, dir, width_px) {
                bridged[k] = Some(path);
                tips.extend(pieces);
            }
        }
        let line = centreline::extend(smoothed, ext);
        if bridged.iter().all(Option::is_none) {
            return (line, tips);
        }
        // Replace the straight extension of a bridged end by its path.
        let mut pts: Vec<[f64; 2]> = Vec::new();
        match &bridged[0] {
            Some(path) => pts.extend(path.iter().rev()),
            None => pts.push(line.points()[0]),
        }
        pts.extend_from_slice(&smoothed.points()[1..smoothed.len() - 1]);
        match &bridged[1] {
            Some(path) => pts.extend(path.iter()),
            None => pts.push(*line.points().last().expect("non-empty")),
        }
        (Polyline::new(pts), tips)
    }

    /// The path from `end` through a dim stretch to a cut-off tip of blob
    /// `blob`'s fibre, and the blobs of that tip; `None` if there is none.
    fn bridge(
        &self,
        blob: usize,
        end: [f64; 2],
        dir: [f64; 2],
        width_px: f64,
    ) -> Option<(Vec<[f64; 2]>, Vec<usize>)> {
        let pp = self.pp;
        if pp.tip_bridge <= 0.0 {
            return None;
        }
        let reach = width_px / 2.0 + 1.5;
        let rule = centreline::BridgeRule {
            background: self.background,
            threshold: self.level,
            bridge_level: self.background
                + pp.tip_bridge_contrast * (self.level - self.background).max(0.0),
            max_gap: pp.tip_bridge,
            max_len: 2.0 * width_px + 4.0 + pp.tip_bridge + pp.l_min,
            reach,
        };
        let sample = |p: [f64; 2]| bilinear(self.grey, p);
        let raw = centreline::bridge_tip(sample, end, dir, &rule)?;
        // The blobs the path runs through.
        let mut pieces: Vec<usize> = Vec::new();
        for p in &raw {
            if let Some(q) = self.blob_at(p[0].round(), p[1].round()) {
                if q != blob && !pieces.contains(&q) {
                    pieces.push(q);
                }
            }
        }
        if pieces.is_empty() {
            return None;
        }
        // Each must be a fibre's tip: too small to be an object itself, and
        // lying along the path (no speck or neighbour beside it).
        for &q in &pieces {
            let hull = geometry::blob_hull(self.lab, q);
            if geometry::diameter(&hull) + PIXEL_EXTENT >= pp.l_min {
                return None;
            }
            let along = self.lab.blob_pixels(q).all(|px| {
                let c = [px[0] as f64, px[1] as f64];
                raw.iter().any(|p| polyline::dist(*p, c) <= reach + 1.0)
            });
            if !along {
                return None;
            }
        }
        // Smooth the walk as the centreline is smoothed (its first point,
        // the centreline's end, stays).
        let path = centreline::smooth(&raw, centreline::SMOOTHING_SIGMA);
        Some((path, pieces))
    }

    /// The blob whose run holds pixel (x, y), if any.
    fn blob_at(&self, x: f64, y: f64) -> Option<usize> {
        if x < 0.0 || y < 0.0 || y >= self.lab.height as f64 || x >= self.lab.width as f64 {
            return None;
        }
        let (x, y) = (x as u32, y as u32);
        self.lab
            .row(y)
            .find(|(r, _)| r.x0 <= x && x <= r.x1)
            .map(|(_, b)| b as usize)
    }
}

/// F_max, the long side of the blob's minimum-area rectangle, measured on
/// the fibre's sub-pixel outline rather than on pixel centres: the smoothed
/// centreline offset on both sides by the local half-width (capped at the
/// median, so that a pixel-quantised spike does not widen it), closed by the
/// two tips. On pixel centres the rectangle is up to a pixel off depending
/// on where the tips fall in their pixels, which is 0.005 of curl on a 2 mm
/// fibre; the outline has no such quantisation.
fn outline_f_max(
    smoothed: &Polyline,
    profile: &[f64],
    width_px: f64,
    line: &Polyline,
) -> Option<f64> {
    let pts = smoothed.points();
    if pts.len() < 2 || profile.len() != pts.len() {
        return None;
    }
    let n = pts.len();
    let mut outline = Vec::with_capacity(2 * n + 2);
    for i in 0..n {
        let (a, b) = (pts[i.saturating_sub(1)], pts[(i + 1).min(n - 1)]);
        let l = polyline::dist(a, b);
        if l <= 0.0 {
            continue;
        }
        let hw = profile[i].min(width_px) / 2.0;
        let (nx, ny) = (-(b[1] - a[1]) / l * hw, (b[0] - a[0]) / l * hw);
        outline.push([pts[i][0] + nx, pts[i][1] + ny]);
        outline.push([pts[i][0] - nx, pts[i][1] - ny]);
    }
    outline.push(line.point_at(0.0));
    outline.push(line.point_at(line.length()));
    let hull = geometry::convex_hull(outline);
    Some(geometry::min_area_rect(&hull).long)
}

/// Bilinear interpolation of a grey image at `p`; outside reads as 0.
fn bilinear(img: &GrayImage, p: [f64; 2]) -> f64 {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (fx, fy) = (p[0].floor(), p[1].floor());
    let (tx, ty) = (p[0] - fx, p[1] - fy);
    let (x, y) = (fx as i64, fy as i64);
    let raw = img.as_raw();
    let at = |x: i64, y: i64| -> f64 {
        if x < 0 || y < 0 || x >= w || y >= h {
            0.0
        } else {
            raw[(y * w + x) as usize] as f64
        }
    };
    let top = at(x, y) * (1.0 - tx) + at(x + 1, y) * tx;
    let bot = at(x, y + 1) * (1.0 - tx) + at(x + 1, y + 1) * tx;
    top * (1.0 - ty) + bot * ty
}

#[cfg(test)]
mod tests;
