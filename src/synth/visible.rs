//! Whether the image can show that two touching fibres are two: the
//! partner's edge must stand out beyond its host's by at least
//! [`STICK_OUT_PX`] along at least `grasp_l_min_um` (or lie apart from it
//! there). The renderer draws where two fibres overlap as the brighter of
//! the two, so the overlap adds no brightness, and a thin fibre lying along
//! a wider one inside its outline leaves no trace in the image: no
//! analysis can tell such a pair from one fibre, and the evaluation counts
//! such graspable pairs apart from the visible ones.

use super::truth::{FibreTruth, GroundTruth};

/// How far (px) a partner's edge must stand beyond its host's to be seen:
/// half a pixel, where a blurred edge moves the half-maximum width by a
/// few tenths of a pixel.
pub const STICK_OUT_PX: f64 = 0.5;

/// Whether fibres `a` and `b` of `truth` are a pair the image shows: one
/// of the two stands at least [`STICK_OUT_PX`] beyond the other's edge
/// along a stretch of at least `params.grasp_l_min_um` of its length.
///
/// ```
/// use fibregrasp::synth::{render, SceneSpec};
/// use fibregrasp::synth::visible::pair_visible;
/// let spec = SceneSpec { width: 600, height: 400, ring: false, ..SceneSpec::default() };
/// let t = render(&spec, 3).truth;
/// // A fibre and itself are never two.
/// assert!(!pair_visible(&t, 0, 0));
/// ```
pub fn pair_visible(truth: &GroundTruth, a: u32, b: u32) -> bool {
    if a == b {
        return false;
    }
    let (Some(fa), Some(fb)) = (truth.fibres.get(a as usize), truth.fibres.get(b as usize)) else {
        return false;
    };
    let need = truth.params.grasp_l_min_um / truth.um_per_px;
    let px = truth.um_per_px;
    stands_out(fb, fa, px) >= need || stands_out(fa, fb, px) >= need
}

/// Whether some two fibres of `ids` are a pair the image shows.
pub fn any_pair_visible(truth: &GroundTruth, ids: &[u32]) -> bool {
    ids.iter()
        .enumerate()
        .any(|(i, &a)| ids[i + 1..].iter().any(|&b| pair_visible(truth, a, b)))
}

/// The longest stretch (px of arc length) along which `partner`'s outer
/// edge lies at least [`STICK_OUT_PX`] beyond `host`'s, beside it (not
/// beyond its ends), the partner's tips left out.
fn stands_out(partner: &FibreTruth, host: &FibreTruth, um_per_px: f64) -> f64 {
    let (p, h) = (&partner.centreline_px, &host.centreline_px);
    if p.len() < 2 || h.len() < 2 {
        return 0.0;
    }
    let hw = |f: &FibreTruth, i: usize| {
        f.widths_um.get(i).copied().unwrap_or(f.width_um) / um_per_px / 2.0
    };
    let (mut best, mut run) = (0.0f64, 0.0f64);
    for i in 0..p.len() {
        let step = if i > 0 {
            crate::geom::dist(p[i], p[i - 1])
        } else {
            0.0
        };
        // The nearest point of the host's centreline (its vertices, about
        // a pixel apart) and the host's half-width there.
        let (mut d, mut at) = (f64::INFINITY, 0);
        for (j, &q) in h.iter().enumerate() {
            let e = crate::geom::dist(p[i], q);
            if e < d {
                (d, at) = (e, j);
            }
        }
        let tip = partner.widths_um.get(i).is_some_and(|&w| w <= 0.0);
        // Beyond the host's ends the partner only goes on where the host
        // stops, as one longer fibre would: only its edge beside the host
        // shows two.
        let beside = at > 0 && at + 1 < h.len();
        if !tip && beside && d + hw(partner, i) - hw(host, at) >= STICK_OUT_PX {
            run += step;
            best = best.max(run);
        } else {
            run = 0.0;
        }
    }
    best
}
