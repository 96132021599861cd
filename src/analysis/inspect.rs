//! The inspection of one blob that survived trash removal: stages 5–15 of
//! [`super::analyze`], each a helper below, run in this order by
//! [`BlobContext::inspect`]:
//!
//! 5. closing, in a window of the blob padded for the disc and the thinning;
//! 6. thinning to a one-pixel skeleton;
//! 7. pruning of spurs shorter than λ, and
//! 8. the branch-point / closed-loop (overlap) test;
//! 9. the centreline: the skeleton ordered from one end, smoothed;
//! 10. the coarse width, from the distance transform;
//! 11. the sub-pixel centreline (intensity centroid) extended to the tips,
//!     bridging dim stretches to cut-off tips;
//! 12. the half-maximum width and the double-width (overlap) test;
//! 13. length, curl and width;
//! 14. the clearance (d_min test);
//! 15. the grasp search (the paper's steps 2–4).
//!
//! A blob leaves the sequence with its status as soon as one test decides
//! it.

use image::GrayImage;

use super::geometry::{self, PIXEL_EXTENT};
use super::grasp::{self, GraspRules, GraspSearch};
use super::label::Labelling;
use super::polyline::Polyline;
use super::{centreline, clearance, closing, prune, skeleton, width, Stopwatch};
use crate::contract::{FibreObject, Grasp, Status};
use crate::geom::dist;
use crate::params::PixelParams;

/// What every blob's inspection needs from the whole image.
pub(super) struct BlobContext<'a> {
    /// The labelled image: the blob's runs, and its neighbours for the
    /// clearance and the tips.
    pub(super) lab: &'a Labelling,
    /// The grey image (inverted for dark fibres), sampled sub-pixel for the
    /// centroid, the widths and the tips.
    pub(super) grey: &'a GrayImage,
    /// The parameters, in pixels.
    pub(super) pp: &'a PixelParams,
    /// The background's grey level: the bottom of the half-maximum widths
    /// and of the tips' contrast.
    pub(super) background: f64,
    /// The threshold T as a grey level.
    pub(super) level: f64,
    /// The grasp search's rules, made once from the parameters.
    pub(super) rules: GraspRules,
    /// The scale, for the lengths reported in µm.
    pub(super) um_per_px: f64,
}

/// A blob's pixels in a padded window of its bounding box.
struct Window {
    /// Image x of the buffer's pixel (0, 0), to map buffer indices back
    /// to the image.
    ox: i64,
    /// Image y of the buffer's pixel (0, 0).
    oy: i64,
    /// Width of the buffer (px), its row stride.
    w: usize,
    /// Height of the buffer (px), for the distance transform's bounds.
    h: usize,
    /// The pixels, row by row: non-zero for foreground.
    buf: Vec<u8>,
}

impl Window {
    /// The image coordinates of buffer index `i`.
    fn to_image(&self, i: usize) -> [f64; 2] {
        [
            (i % self.w) as f64 + self.ox as f64,
            (i / self.w) as f64 + self.oy as f64,
        ]
    }

    /// The image pixel of buffer index `i`.
    fn pixel(&self, i: usize) -> [u32; 2] {
        let p = self.to_image(i);
        [p[0] as u32, p[1] as u32]
    }

    /// The image pixels of buffer indices `pts`, in buffer (scan) order.
    fn pixels_in_scan_order(&self, pts: &[usize]) -> Vec<[u32; 2]> {
        let mut v: Vec<usize> = pts.to_vec();
        v.sort_unstable();
        v.iter().map(|&i| self.pixel(i)).collect()
    }
}

/// Stage 10's coarse width of a fibre, and what the later stages need of it.
struct CoarseWidth {
    /// The distance-transform width at every centreline point: the local
    /// width of the outline for F_max.
    profile: Vec<f64>,
    /// The median width away from the ends (px): the centroid's reach, the
    /// tips' search and the cap of the outline.
    width_px: f64,
    /// Centreline points left out at either end, where the profile tapers;
    /// the half-maximum widths leave as many out.
    skip: usize,
    /// Arc length between centreline points (px), for the double-width
    /// test's stretch lengths.
    spacing: f64,
}

impl BlobContext<'_> {
    /// Stages 5–15 (see the module's header) for one blob that survived
    /// trash removal: its object, and the blobs that are its tips cut off by
    /// a dim stretch (part of this fibre).
    pub(super) fn inspect(
        &self,
        b: usize,
        hull: &[[f64; 2]],
        too_long: bool,
        sw: &mut Stopwatch,
    ) -> (FibreObject, Vec<usize>) {
        let blob = &self.lab.blobs[b];
        let pp = self.pp;
        // 5. Closing, in a window padded for the disc and the thinning.
        let (closed, closed_runs) = self.close(b);
        sw.lap("closing");

        // 6. Thinning.
        let (mut skel, mut pts) = thin(&closed, &closed_runs);
        sw.lap("skeleton");

        // 7–8. Pruning and the branch-point / loop test.
        let shape = prune_skeleton(&mut skel, closed.w, &mut pts, pp.lambda);
        sw.lap("prune");

        let mut obj = FibreObject::new(0, Status::TooLong, blob.bbox, blob.area, Vec::new());
        if too_long || shape.overlapping() {
            obj.status = if too_long {
                Status::TooLong
            } else {
                Status::Overlapping
            };
            obj.skeleton_px = closed.pixels_in_scan_order(&pts);
            return (obj, Vec::new());
        }

        // 9. The ordered, smoothed centreline.
        let start = shape.ends.iter().copied().min().or(pts.first().copied());
        let Some(start) = start else {
            // Nothing left of the skeleton: treat as too short to search.
            obj.status = Status::TooShort;
            return (obj, Vec::new());
        };
        let (skeleton_px, chain, smoothed) = order_and_smooth(&closed, &skel, start);
        obj.skeleton_px = skeleton_px;
        sw.lap("centreline");

        // 10. The distance-transform width profile: a coarse width for the
        // centroid's reach, the tips and the outline.
        let coarse = coarse_width(&closed, &smoothed);
        sw.lap("width");

        // 11. Sub-pixel: the intensity centroid across the fibre, smoothed
        // again, and extended to the tips.
        let (smoothed, line, tips) = self.refine(b, &smoothed, &chain, coarse.width_px);
        sw.lap("centreline");

        // 12. The half-maximum width across the refined centreline, and the
        // double-width test on it.
        let (width_hm, double) = self.half_max_width(&smoothed, &coarse);
        sw.lap("width");

        // 13. Length, curl and width.
        self.measure(&mut obj, &smoothed, &coarse, &line, hull, width_hm);
        if double {
            // Two fibres side by side: not a single fibre after all.
            obj.status = Status::Overlapping;
            obj.length_um = None;
            obj.curl = None;
            obj.width_um = None;
            return (obj, tips);
        }

        // 14. Clearance, from the skeleton and the tips.
        let clear = self.clearance(b, &chain, &line, &tips);
        obj.clearance_um = Some(self.um(clear));
        sw.lap("clearance");
        if clear < pp.d_min {
            obj.status = Status::TooClose;
            return (obj, tips);
        }

        // 15. The grasp search (the paper's steps 2–4).
        let found = grasp::search(&line, &self.rules);
        sw.lap("grasp");
        self.record_grasp(&mut obj, found);
        (obj, tips)
    }

    /// Pixels to µm.
    fn um(&self, px: f64) -> f64 {
        px * self.um_per_px
    }

    /// Stage 5: blob `b` closed with the disc, in a window of its bounding
    /// box padded for the disc and the thinning; the closed pixels as the
    /// window's buffer and as runs.
    fn close(&self, b: usize) -> (Window, closing::RowRuns) {
        let blob = &self.lab.blobs[b];
        let pp = self.pp;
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
            h,
            buf: closed_runs.to_buffer(),
        };
        (closed, closed_runs)
    }

    /// Stage 11: the centreline moved to the intensity centroid across the
    /// fibre and smoothed again, and that centreline extended to the tips
    /// ([`BlobContext::extend_tips`]), with the blobs of bridged tips.
    fn refine(
        &self,
        b: usize,
        smoothed: &Polyline,
        chain: &[[f64; 2]],
        width_px: f64,
    ) -> (Polyline, Polyline, Vec<usize>) {
        let sample = |p: [f64; 2]| bilinear(self.grey, p);
        let smoothed = {
            let refined =
                centreline::refine_by_centroid(smoothed.points(), sample, width_px / 2.0 + 2.0);
            Polyline::new(centreline::smooth(&refined, centreline::SMOOTHING_SIGMA))
        };
        let (line, tips) = self.extend_tips(b, &smoothed, chain, width_px);
        (smoothed, line, tips)
    }

    /// Stage 12: the median half-maximum width across the refined
    /// centreline (its tapering ends left out), and whether the width
    /// profile shows two fibres side by side.
    fn half_max_width(&self, smoothed: &Polyline, coarse: &CoarseWidth) -> (f64, bool) {
        let pp = self.pp;
        let width_px = coarse.width_px;
        let sample = |p: [f64; 2]| bilinear(self.grey, p);
        let (hm, peaks) = width::half_max_widths(
            smoothed.points(),
            sample,
            self.background,
            self.level,
            width_px / 2.0 + 1.5,
            2.0 * width_px + 4.0,
        );
        let trim = coarse.skip.min(hm.len() / 4);
        let core = &hm[trim..hm.len() - trim];
        let width_hm = width::median(core).unwrap_or(width_px);
        let double = width::has_double_width(
            core,
            &peaks[trim..peaks.len() - trim],
            coarse.spacing,
            &width::DoubleWidth {
                ratio: pp.double_width_ratio,
                min_len: pp.double_width_min,
                step_len: pp.double_width_step,
                step_ratio: pp.double_width_step_ratio,
                max_width: pp.fibre_width_max,
            },
        );
        (width_hm, double)
    }

    /// Stage 13: the fibre's length L(n) (of the extended centreline
    /// `line`), curl and half-maximum width `width_hm` into `obj`.
    fn measure(
        &self,
        obj: &mut FibreObject,
        smoothed: &Polyline,
        coarse: &CoarseWidth,
        line: &Polyline,
        hull: &[[f64; 2]],
        width_hm: f64,
    ) {
        let length = line.length();
        let f_max = outline_f_max(smoothed, &coarse.profile, coarse.width_px, line)
            .unwrap_or_else(|| geometry::min_area_rect(hull).long + PIXEL_EXTENT);
        obj.length_um = Some(self.um(length));
        // Curl is non-negative by definition (F_max ≤ L(n)); the outline's
        // rectangle can come out a hair longer than the centreline of a
        // straight fibre.
        obj.curl = Some(if f_max > 0.0 {
            (length / f_max - 1.0).max(0.0)
        } else {
            0.0
        });
        obj.width_um = Some(self.um(width_hm));
    }

    /// Stage 14: the clearance (px) of blob `b` and its bridged `tips`,
    /// measured from the skeleton `chain` and the ends of `line`.
    fn clearance(&self, b: usize, chain: &[[f64; 2]], line: &Polyline, tips: &[usize]) -> f64 {
        let length = line.length();
        let mut probe = chain.to_vec();
        probe.push(line.point_at(0.0));
        probe.push(line.point_at(length));
        // The fibre's own tips beyond a dim stretch are no neighbours.
        if !tips.is_empty() {
            probe.extend_from_slice(line.points());
        }
        let mut own = vec![b];
        own.extend_from_slice(tips);
        clearance::clearance_of(self.lab, &own, &probe, self.pp.clearance_search)
    }

    /// Stage 15's outcome into `obj`: its status and, if graspable, the grasp.
    fn record_grasp(&self, obj: &mut FibreObject, found: GraspSearch) {
        match found {
            GraspSearch::TooShort => obj.status = Status::TooShort,
            GraspSearch::NoGraspPoints => obj.status = Status::NoGraspPoints,
            GraspSearch::Found(g) => {
                obj.status = Status::Graspable;
                obj.grasp = Some(Grasp {
                    points_px: g.points,
                    span_um: self.um(g.span),
                    axis_deg: g.axis_deg,
                    points_stage_um: None,
                    table_rotation_deg: None,
                });
            }
        }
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
                raw.iter().any(|p| dist(*p, c) <= reach + 1.0)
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

/// Stage 6: the closed blob thinned to a one-pixel skeleton: the skeleton's
/// buffer (in the window) and its pixels' indices.
fn thin(closed: &Window, closed_runs: &closing::RowRuns) -> (Vec<u8>, Vec<usize>) {
    let mut skel = closed.buf.clone();
    let mut pts: Vec<usize> = closed_runs.indices();
    skeleton::thin_points(&mut skel, closed.w, &mut pts);
    (skel, pts)
}

/// Stages 7–8: spurs shorter than `lambda` pruned from the skeleton (in
/// place), and what is left classified for the overlap test.
fn prune_skeleton(
    skel: &mut [u8],
    w: usize,
    pts: &mut Vec<usize>,
    lambda: f64,
) -> prune::SkeletonShape {
    prune::prune_points(skel, w, pts, lambda);
    prune::shape(skel, w, pts)
}

/// Stage 9: the skeleton ordered from `start` (an end point) to the other
/// end, as image pixels and as points, and those points smoothed.
fn order_and_smooth(
    closed: &Window,
    skel: &[u8],
    start: usize,
) -> (Vec<[u32; 2]>, Vec<[f64; 2]>, Polyline) {
    let order = centreline::order_path(skel, closed.w, start);
    let skeleton_px = order.iter().map(|&i| closed.pixel(i)).collect();
    let chain: Vec<[f64; 2]> = order.iter().map(|&i| closed.to_image(i)).collect();
    let smoothed = Polyline::new(centreline::smooth(&chain, centreline::SMOOTHING_SIGMA));
    (skeleton_px, chain, smoothed)
}

/// Stage 10: the distance-transform width profile along the smoothed
/// centreline, and the coarse width: its median away from the tapering ends.
fn coarse_width(closed: &Window, smoothed: &Polyline) -> CoarseWidth {
    let local: Vec<[f64; 2]> = smoothed
        .points()
        .iter()
        .map(|p| [p[0] - closed.ox as f64, p[1] - closed.oy as f64])
        .collect();
    let profile = width::width_profile(&closed.buf, closed.w, closed.h, &local);
    let med = width::median(&profile).unwrap_or(1.0);
    let spacing = if local.len() > 1 {
        smoothed.length() / (local.len() - 1) as f64
    } else {
        1.0
    };
    // The profile tapers near the skeleton's ends: leave one width out.
    let skip = ((med / spacing).ceil() as usize).min(profile.len() / 4);
    let width_px = width::median(&profile[skip..profile.len() - skip]).unwrap_or(med);
    CoarseWidth {
        profile,
        width_px,
        skip,
        spacing,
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
        let l = dist(a, b);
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
