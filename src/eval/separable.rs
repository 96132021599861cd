//! Whether two fibres lying apart can be divided in the image at all: the
//! depth of the valley the blur leaves between them, without noise.
//!
//! The `fused` figure counts an expected fibre fused with a fibre it does
//! not touch. Where the two lie so close, or one is so thin beside the
//! other, that the blurred profile across them has no valley (or one
//! shallower than [`SEPARABLE_DEPTH`] of the lower peak), the image holds
//! nothing to divide them by: such pairs are counted apart
//! (`fused_shallow`), and the target holds the others. The model is that
//! of `examples/near_touching_valleys`: across their closest points the
//! two fibres are two bars of equal brightness, of their widths there (the
//! median of 11 samples of `widths_um`) and their edge gap, blurred by
//! the scene's σ (the truth's `optics`; without it, 1.3 px, the hard
//! preset's). Equal brightness is the kind case: a fainter partner leaves
//! a shallower valley.

use crate::geom::dist;
use crate::synth::visible::phi;
use crate::synth::GroundTruth;

/// The least valley depth (a share of the lower peak) that makes a pair
/// separable: the image's valley must fall a tenth below the lower peak,
/// about three times the noise the valley division averages down to.
pub const SEPARABLE_DEPTH: f64 = 0.1;

/// The blur σ (px) assumed for a truth document that does not say its own.
pub const FALLBACK_BLUR_PX: f64 = 1.3;

/// The noise-free valley depth between fibres `a` and `b` of `truth`
/// across their closest points ([`valley_depth`] of their widths there,
/// their edge gap and the scene's blur); `None` for an unknown fibre.
pub fn pair_valley_depth(truth: &GroundTruth, a: u32, b: u32) -> Option<f64> {
    let (fa, fb) = (truth.fibres.get(a as usize)?, truth.fibres.get(b as usize)?);
    let (ca, cb) = (&fa.centreline_px, &fb.centreline_px);
    if ca.is_empty() || cb.is_empty() {
        return None;
    }
    let (ia, ib) = closest(ca, cb);
    let width = |w: &[f64], i: usize| {
        if w.is_empty() {
            return 0.0;
        }
        let i = i.min(w.len() - 1);
        let mut near = w[i.saturating_sub(5)..(i + 6).min(w.len())].to_vec();
        near.sort_by(f64::total_cmp);
        near[near.len() / 2] / truth.um_per_px
    };
    let (wa, wb) = (width(&fa.widths_um, ia), width(&fb.widths_um, ib));
    let gap = truth
        .near_touching_gap(a, b)
        .unwrap_or_else(|| dist(ca[ia], cb[ib]) - wa / 2.0 - wb / 2.0);
    let blur = truth.optics.map_or(FALLBACK_BLUR_PX, |o| o.blur_sigma_px);
    Some(valley_depth(wa, wb, gap, blur))
}

/// Whether the image can divide fibres `a` and `b` of `truth`: their
/// valley is at least [`SEPARABLE_DEPTH`] deep (an unknown fibre: yes,
/// the strict answer).
pub fn pair_separable(truth: &GroundTruth, a: u32, b: u32) -> bool {
    pair_valley_depth(truth, a, b).is_none_or(|d| d >= SEPARABLE_DEPTH)
}

/// The indices of the closest vertices of two centrelines.
fn closest(a: &[[f64; 2]], b: &[[f64; 2]]) -> (usize, usize) {
    let mut best = (f64::INFINITY, 0, 0);
    for (i, p) in a.iter().enumerate() {
        for (j, q) in b.iter().enumerate() {
            let d = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if d < best.0 {
                best = (d, i, j);
            }
        }
    }
    (best.1, best.2)
}

/// The depth of the valley between bars `w1` and `w2` px wide, `gap` px
/// apart edge to edge, blurred by σ `blur` px: the lower peak less the
/// valley's floor, over the lower peak (0 where there is no valley).
///
/// ```
/// use fibregrasp::eval::separable::valley_depth;
/// // Two 4 px bars 3 px apart under σ 1.3: a deep valley.
/// assert!((0.5..0.8).contains(&valley_depth(4.0, 4.0, 3.0, 1.3)));
/// // A 1.3 px fibre 1.6 px beside a 3.5 px one: none.
/// assert_eq!(valley_depth(1.3, 3.5, 1.6, 1.3), 0.0);
/// ```
pub fn valley_depth(w1: f64, w2: f64, gap: f64, blur: f64) -> f64 {
    let blur = blur.max(1e-6);
    let bar =
        |x: f64, c: f64, w: f64| phi((x - c + w / 2.0) / blur) - phi((x - c - w / 2.0) / blur);
    let (c1, c2) = (0.0, w1 / 2.0 + gap + w2 / 2.0);
    if c2.is_nan() || c2 <= c1 {
        return 0.0;
    }
    let profile = |x: f64| bar(x, c1, w1) + bar(x, c2, w2);
    // Samples every 0.01 px from one centre to the other.
    let n = ((c2 - c1) / 0.01).ceil().max(2.0) as usize;
    let p: Vec<f64> = (0..=n).map(|k| profile(c1 + k as f64 * 0.01)).collect();
    let half = n / 2;
    let k1 = argmax(&p[..=half]);
    let k2 = half + argmax(&p[half..]);
    let floor = p[k1..=k2].iter().cloned().fold(f64::INFINITY, f64::min);
    let low = p[k1].min(p[k2]);
    if low <= 0.0 {
        return 0.0;
    }
    ((low - floor) / low).max(0.0)
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |m, i| if v[i] > v[m] { i } else { m })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sharper_the_optics_and_the_wider_the_gap_the_deeper_the_valley() {
        assert!(valley_depth(1.8, 1.8, 1.8, 0.9) > valley_depth(1.8, 1.8, 1.8, 1.3));
        assert!(valley_depth(3.0, 3.0, 3.0, 1.3) > valley_depth(3.0, 3.0, 1.5, 1.3));
        // Touching bars (no gap) are one bar: no valley.
        assert_eq!(valley_depth(3.0, 3.0, 0.0, 1.0), 0.0);
    }
}
