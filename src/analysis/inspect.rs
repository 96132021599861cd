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
use super::sample::bilinear;
use super::{centreline, clearance, closing, prune, skeleton, why, width, Stopwatch};
use crate::contract::{FibreObject, Grasp, Reason, Status};
use crate::geom::dist;
use crate::params::{AnalysisParams, PixelParams};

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
    /// The parameters as configured (µm, by their keys), for the reasons.
    pub(super) params: &'a AnalysisParams,
    /// Per blob, whether it is a part of a blob divided along a valley: it
    /// lies beside the part it was divided from, so its clearance is tested
    /// before its shape and width, which the cut's ragged edge and the
    /// neighbour's light beyond it can mislead.
    pub(super) divided: &'a [bool],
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

/// What the inspection has found of a blob so far. It becomes an object
/// only with the reason that decides its status ([`Findings::decide`]),
/// whose rule gives the status: so no exit of the inspection can give a
/// status without its reason, or a reason of another status.
struct Findings {
    /// The blob's bounding box, for the object.
    bbox: [u32; 4],
    /// The blob's area, for the object.
    area: u32,
    /// The pruned skeleton's pixels (ordered for single fibres).
    skeleton_px: Vec<[u32; 2]>,
    /// L(n) in µm, once measured.
    length_um: Option<f64>,
    /// The curl, once measured.
    curl: Option<f64>,
    /// The clearance in µm, once measured.
    clearance_um: Option<f64>,
    /// The half-maximum width in µm, once measured.
    width_um: Option<f64>,
}

impl Findings {
    /// The object with the status of `reason`'s rule and that reason; the
    /// measurements only for single fibres, the grasp only if graspable.
    fn decide(self, reason: Reason, grasp: Option<Grasp>) -> FibreObject {
        let mut obj = FibreObject::decided(0, reason, self.bbox, self.area, self.skeleton_px);
        if obj.status.is_single_fibre() {
            obj.length_um = self.length_um;
            obj.curl = self.curl;
            obj.clearance_um = self.clearance_um;
            obj.width_um = self.width_um;
        }
        if obj.status == Status::Graspable {
            obj.grasp = grasp;
        }
        obj
    }
}

/// One blob's inspection: its object and what the whole image's pass needs
/// to finish it.
pub(super) struct Inspected {
    /// The object (its `id` set later).
    pub(super) object: FibreObject,
    /// The blobs that are its tips, cut off by a dim stretch (part of it).
    pub(super) tips: Vec<usize>,
    /// The ends of each bridged dim stretch, for the notes.
    pub(super) gaps: Vec<[[f64; 2]; 2]>,
    /// For `too_close`: the nearest other blob, named once ids are known.
    pub(super) neighbour: Option<usize>,
}

/// The blobs of a fibre's tips bridged across dim stretches.
#[derive(Default)]
struct Tips {
    /// Their blobs.
    blobs: Vec<usize>,
    /// The ends of each bridged dim stretch: the centreline's end and the
    /// first point of the path inside the tip.
    gaps: Vec<[[f64; 2]; 2]>,
}

/// A centreline's end bridged to a cut-off tip ([`BlobContext::bridge`]).
struct Bridge {
    /// The smoothed path from the end through the dim stretch to the tip.
    path: Vec<[f64; 2]>,
    /// The blobs the path runs through: the tip.
    pieces: Vec<usize>,
    /// The ends of the dim stretch: the centreline's end and the path's
    /// first point in the tip.
    gap: [[f64; 2]; 2],
}

impl BlobContext<'_> {
    /// Stages 5–15 (see the module's header) for one blob that survived
    /// trash removal: its object, and the blobs that are its tips cut off by
    /// a dim stretch (part of this fibre). `too_long` is the Feret diameter
    /// (px) when it is above L_max.
    pub(super) fn inspect(
        &self,
        b: usize,
        hull: &[[f64; 2]],
        too_long: Option<f64>,
        sw: &mut Stopwatch,
    ) -> Inspected {
        let blob = &self.lab.blobs[b];
        let pp = self.pp;
        let mut found = Findings {
            bbox: blob.bbox,
            area: blob.area,
            skeleton_px: Vec::new(),
            length_um: None,
            curl: None,
            clearance_um: None,
            width_um: None,
        };
        let done = |object: FibreObject, tips: Tips, neighbour: Option<usize>| Inspected {
            object,
            tips: tips.blobs,
            gaps: tips.gaps,
            neighbour,
        };
        // 5. Closing, in a window padded for the disc and the thinning.
        let (closed, closed_runs) = self.close(b);
        sw.lap("closing");

        // 6. Thinning.
        let (mut skel, mut pts) = thin(&closed, &closed_runs);
        sw.lap("skeleton");

        // 7–8. Pruning and the branch-point / loop test.
        let shape = prune_skeleton(&mut skel, closed.w, &mut pts, pp.lambda);
        sw.lap("prune");

        let reason = if let Some(feret) = too_long {
            Some(why::feret_over_l_max(self.params, feret, feret_ends(hull)))
        } else if !shape.branches.is_empty() {
            let at: Vec<[f64; 2]> = shape.branches.iter().map(|&i| closed.to_image(i)).collect();
            Some(why::branch_point(self.params, &at))
        } else if shape.closed_loop {
            Some(why::closed_loop(self.params, pts.len()))
        } else {
            None
        };
        // A divided part's shape is held back until its clearance is known.
        let divided = self.divided.get(b).copied().unwrap_or(false) && too_long.is_none();
        let mut held_back = None;
        if let Some(reason) = reason {
            if divided {
                held_back = Some(reason);
            } else {
                found.skeleton_px = closed.pixels_in_scan_order(&pts);
                return done(found.decide(reason, None), Tips::default(), None);
            }
        }

        // 9. The ordered, smoothed centreline.
        let start = shape.ends.iter().copied().min().or(pts.first().copied());
        let Some(start) = start else {
            // Nothing left of the skeleton: too short to search.
            let reason = why::length_under_minimum(self.params, 0.0);
            return done(found.decide(reason, None), Tips::default(), None);
        };
        let (skeleton_px, chain, smoothed) = order_and_smooth(&closed, &skel, start);
        found.skeleton_px = skeleton_px;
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
        self.measure(&mut found, &smoothed, &coarse, &line, hull, width_hm);
        if let Some(reason) = double {
            if divided {
                held_back = held_back.or(Some(reason));
            } else {
                // Two fibres side by side: not a single fibre after all.
                return done(found.decide(reason, None), tips, None);
            }
        }

        // 14. Clearance, from the skeleton and the tips.
        let near = self.clearance(b, &chain, &line, &tips.blobs);
        found.clearance_um = Some(self.um(near.distance));
        sw.lap("clearance");
        if near.distance < pp.d_min {
            if let (Some(from), Some(to)) = (near.from, near.to) {
                let reason = why::clearance_under_d_min(self.params, near.distance, from, to, None);
                return done(found.decide(reason, None), tips, near.blob);
            }
        }
        if let Some(reason) = held_back {
            return done(found.decide(reason, None), tips, None);
        }

        // 15. The grasp search (the paper's steps 2–4).
        let result = grasp::search(&line, &self.rules);
        let (mut reason, g) = match result {
            GraspSearch::TooShort => (why::length_under_minimum(self.params, line.length()), None),
            GraspSearch::NoGraspPoints => {
                let s = grasp::shortfall(&line, &self.rules);
                (why::no_grasp_points(self.params, &s), None)
            }
            GraspSearch::Found(g) => {
                let m = grasp::pair_margins(&line, &self.rules, &g);
                let grasp = Grasp {
                    points_px: g.points,
                    span_um: self.um(g.span),
                    axis_deg: g.axis_deg,
                    points_stage_um: None,
                    table_rotation_deg: None,
                };
                (why::graspable(self.params, &m, g.points), Some(grasp))
            }
        };
        sw.lap("grasp");
        if !tips.blobs.is_empty() {
            // Did the bridging spare it `too_close`? The tips as neighbours.
            let alone = clearance::nearest_other(self.lab, &[b], &chain, pp.clearance_search);
            if alone.distance < pp.d_min && alone.blob.is_some_and(|q| tips.blobs.contains(&q)) {
                reason
                    .notes
                    .push(why::tip_bridged(self.params, alone.distance, &tips.gaps));
            }
        }
        done(found.decide(reason, g), tips, None)
    }

    /// Pixels to µm.
    fn um(&self, px: f64) -> f64 {
        px * self.um_per_px
    }

    /// Stage 5: blob `b` closed with the disc, in a window of its bounding
    /// box padded for the disc and the thinning; the closed pixels as the
    /// window's buffer and as runs.
    #[inline(never)] // a stage of its own in callgrind (docs/performance.md)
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
    #[inline(never)] // a stage of its own in callgrind (docs/performance.md)
    fn refine(
        &self,
        b: usize,
        smoothed: &Polyline,
        chain: &[[f64; 2]],
        width_px: f64,
    ) -> (Polyline, Polyline, Tips) {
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
    /// centreline (its tapering ends left out), and, if the width profile
    /// shows two fibres side by side, the reason.
    #[inline(never)] // a stage of its own in callgrind (docs/performance.md)
    fn half_max_width(&self, smoothed: &Polyline, coarse: &CoarseWidth) -> (f64, Option<Reason>) {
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
        // Where the hysteresis holds the fibre through a stretch below T,
        // that stretch is a twist, not where one of two fibres ends (the
        // other would be bright): its width takes the median's, so that the
        // double-width test neither sees a step nor a narrow stretch there.
        let mut held: Vec<f64>;
        let core = if pp.hysteresis_low < 1.0 {
            held = core.to_vec();
            for (w, &peak) in held.iter_mut().zip(&peaks[trim..peaks.len() - trim]) {
                if peak < self.level {
                    *w = width_hm;
                }
            }
            &held[..]
        } else {
            core
        };
        let failure = width::width_failure(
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
        let reason = failure.map(|f| {
            // Core sample k is centreline point trim + k.
            let (pts, cum) = (smoothed.points(), smoothed.cumulative());
            let [i, j] = f.stretch.map(|k| (trim + k).min(pts.len() - 1));
            why::width(self.params, &f, cum[i], cum[j] - cum[i], [pts[i], pts[j]])
        });
        (width_hm, reason)
    }

    /// Stage 13: the fibre's length L(n) (of the extended centreline
    /// `line`), curl and half-maximum width `width_hm` into `obj`.
    #[inline(never)] // a stage of its own in callgrind (docs/performance.md)
    fn measure(
        &self,
        obj: &mut Findings,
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
    /// measured from the skeleton `chain` and the ends of `line`, with the
    /// nearest other blob.
    #[inline(never)] // a stage of its own in callgrind (docs/performance.md)
    fn clearance(
        &self,
        b: usize,
        chain: &[[f64; 2]],
        line: &Polyline,
        tips: &[usize],
    ) -> clearance::Nearest {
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
        clearance::nearest_other(self.lab, &own, &probe, self.pp.clearance_search)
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
    ) -> (Polyline, Tips) {
        if smoothed.len() < 2 {
            return (smoothed.clone(), Tips::default());
        }
        let half = width_px / 2.0;
        let sample = |p: [f64; 2]| bilinear(self.grey, p);
        let n = chain.len();
        let near = (n / 3).clamp(1, 15);
        let mut ext = [half, half];
        let mut bridged: [Option<Vec<[f64; 2]>>; 2] = [None, None];
        let mut tips = Tips::default();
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
            if let Some(b) = self.bridge(blob, end, dir, width_px) {
                bridged[k] = Some(b.path);
                tips.blobs.extend(b.pieces);
                tips.gaps.push(b.gap);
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
    /// `blob`'s fibre, the blobs of that tip, and the ends of the dim
    /// stretch (`end` and the path's first point in the tip); `None` if
    /// there is none.
    fn bridge(&self, blob: usize, end: [f64; 2], dir: [f64; 2], width_px: f64) -> Option<Bridge> {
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
        let mut entry = None;
        for p in &raw {
            if let Some(q) = self.blob_at(p[0].round(), p[1].round()) {
                if q != blob && !pieces.contains(&q) {
                    pieces.push(q);
                    entry.get_or_insert(*p);
                }
            }
        }
        if pieces.is_empty() {
            return None;
        }
        // Each must be a fibre's tip: too small to be an object itself at T
        // (its pixels below T, which the hysteresis added, are the dim
        // stretch bridged, so they do not count: as with a single
        // threshold), no longer at T than the piece it is bridged from (no
        // two pieces take each other as tips, whatever the hysteresis added
        // to either), and lying along the path (no speck or neighbour).
        let own = self.extent_at_level(blob);
        for &q in &pieces {
            let at_t = self.extent_at_level(q);
            if at_t + PIXEL_EXTENT >= pp.l_min || (at_t, q) > (own, blob) {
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
        Some(Bridge {
            path,
            pieces,
            gap: [end, entry?],
        })
    }

    /// The Feret diameter (px, pixel centres) of blob `q`'s pixels at or
    /// above T; 0 if it has none.
    pub(super) fn extent_at_level(&self, q: usize) -> f64 {
        let mut pts = Vec::new();
        let mut row: Option<(u32, u32, u32)> = None;
        let mut flush = |r: Option<(u32, u32, u32)>| {
            if let Some((y, a, z)) = r {
                pts.push([a as f64, y as f64]);
                if z != a {
                    pts.push([z as f64, y as f64]);
                }
            }
        };
        for [x, y] in self.lab.blob_pixels(q) {
            if (self.grey.get_pixel(x, y)[0] as f64) < self.level {
                continue;
            }
            row = match row {
                Some((ry, a, _)) if ry == y => Some((y, a, x)),
                other => {
                    flush(other);
                    Some((y, x, x))
                }
            };
        }
        flush(row);
        geometry::diameter(&geometry::convex_hull_of_rows(&pts))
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

/// The two hull vertices farthest apart: the ends of the Feret diameter, the
/// evidence of `too_long` (only for those, so by all pairs).
fn feret_ends(hull: &[[f64; 2]]) -> [[f64; 2]; 2] {
    let mut best = (0.0, [[0.0; 2]; 2]);
    for (i, &a) in hull.iter().enumerate() {
        for &b in &hull[i + 1..] {
            let d = dist(a, b);
            if d > best.0 {
                best = (d, [a, b]);
            }
        }
    }
    if best.0 == 0.0 {
        if let Some(&a) = hull.first() {
            return [a, a];
        }
    }
    best.1
}

/// Stage 6: the closed blob thinned to a one-pixel skeleton: the skeleton's
/// buffer (in the window) and its pixels' indices.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
fn thin(closed: &Window, closed_runs: &closing::RowRuns) -> (Vec<u8>, Vec<usize>) {
    let mut skel = closed.buf.clone();
    let mut pts: Vec<usize> = closed_runs.indices();
    skeleton::thin_points(&mut skel, closed.w, &mut pts);
    (skel, pts)
}

/// Stages 7–8: spurs shorter than `lambda` pruned from the skeleton (in
/// place), and what is left classified for the overlap test.
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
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
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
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
#[inline(never)] // a stage of its own in callgrind (docs/performance.md)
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
