//! Beyond the paper: the tips of a fibre cut off by a dim (twisted)
//! stretch below the threshold. The centreline's ends are extended to the
//! fibre's tips; where the fibre goes on through a dim stretch to a piece
//! too small to be an object, lying along its ridge, the end follows the
//! ridge to that piece ([`crate::analysis::centreline::bridge_tip`]) and the
//! piece is part of the fibre (the per-blob pass of the sub-pixel
//! centreline, stage 11).

use crate::analysis::centreline;
use crate::analysis::context::BlobContext;
use crate::analysis::geometry::PIXEL_EXTENT;
use crate::analysis::polyline::Polyline;
use crate::analysis::sample::bilinear;
use crate::geom::dist;
use crate::stats::median;

/// The blobs of a fibre's tips bridged across dim stretches.
#[derive(Default)]
pub(super) struct Tips {
    /// Their blobs.
    pub(super) blobs: Vec<usize>,
    /// The ends of each bridged dim stretch: the centreline's end and the
    /// first point of the path inside the tip.
    pub(super) gaps: Vec<[[f64; 2]; 2]>,
}

/// A centreline's end bridged to a cut-off tip ([`bridge`]).
struct Bridge {
    /// The smoothed path from the end through the dim stretch to the tip.
    path: Vec<[f64; 2]>,
    /// The blobs the path runs through: the tip.
    pieces: Vec<usize>,
    /// The ends of the dim stretch: the centreline's end and the path's
    /// first point in the tip.
    gap: [[f64; 2]; 2],
}

/// Extends both ends of the smoothed centreline to the fibre's tips.
///
/// Where the fibre goes on beyond an end through a dim (twisted) stretch
/// below the threshold to a cut-off piece — a blob too small to be an
/// object, lying along the fibre's ridge — the end follows the ridge to
/// that piece's tip ([`centreline::bridge_tip`]), and the piece's blob is
/// returned as part of the fibre, so that it counts neither as a
/// neighbour for the clearance nor as a shorter fibre for the grasp.
pub(super) fn extend_tips(
    ctx: &BlobContext,
    blob: usize,
    smoothed: &Polyline,
    chain: &[[f64; 2]],
    width_px: f64,
) -> (Polyline, Tips) {
    if smoothed.len() < 2 {
        return (smoothed.clone(), Tips::default());
    }
    let half = width_px / 2.0;
    let sample = |p: [f64; 2]| bilinear(ctx.grey, p);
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
        let peak = median(&own).unwrap_or(0.0);
        let level = (peak + ctx.background) / 2.0;
        if peak - ctx.background < 4.0 {
            continue;
        }
        let end = if at_start {
            smoothed.point_at(0.0)
        } else {
            smoothed.point_at(smoothed.length())
        };
        if let Some(e) = centreline::tip_extension(sample, end, dir, level, 2.0 * width_px + 4.0) {
            ext[k] = e;
        }
        if let Some(b) = bridge(ctx, blob, end, dir, width_px) {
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
fn bridge(
    ctx: &BlobContext,
    blob: usize,
    end: [f64; 2],
    dir: [f64; 2],
    width_px: f64,
) -> Option<Bridge> {
    let pp = ctx.pp;
    if pp.tip_bridge <= 0.0 {
        return None;
    }
    let reach = width_px / 2.0 + 1.5;
    let rule = centreline::BridgeRule {
        background: ctx.background,
        threshold: ctx.level,
        bridge_level: ctx.background
            + pp.tip_bridge_contrast * (ctx.level - ctx.background).max(0.0),
        max_gap: pp.tip_bridge,
        max_len: 2.0 * width_px + 4.0 + pp.tip_bridge + pp.l_min,
        reach,
    };
    let sample = |p: [f64; 2]| bilinear(ctx.grey, p);
    let raw = centreline::bridge_tip(sample, end, dir, &rule)?;
    // The blobs the path runs through.
    let mut pieces: Vec<usize> = Vec::new();
    let mut entry = None;
    for p in &raw {
        if let Some(q) = ctx.blob_at(p[0].round(), p[1].round()) {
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
    let own = ctx.extent_at_level(blob);
    for &q in &pieces {
        let at_t = ctx.extent_at_level(q);
        if at_t + PIXEL_EXTENT >= pp.l_min || (at_t, q) > (own, blob) {
            return None;
        }
        let along = ctx.lab.blob_pixels(q).all(|px| {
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
