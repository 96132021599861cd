//! Whether the image can show that two touching fibres are two: along at
//! least `grasp_l_min_um` of one fibre's length, at every point, either
//! the thinner's edge stands out beyond the wider's by at least
//! [`STICK_OUT_PX`] (or they lie apart there), or, where it lies inside the other's
//! outline, the overlap changes the noise-free image's brightness by more
//! than the noise there ([`BRIGHTER_BY_NOISE`]).
//!
//! The renderer draws where two fibres overlap as the brighter of the two
//! plus a quarter of the dimmer (`raster::combine`: crossed fibres let a
//! little more light through), so inside its host a partner adds a
//! stripe of a quarter of its own signal (all of the excess when it is
//! the brighter), blurred across its width. The brightness is judged from
//! the truth's `signal` (per vertex) and `optics` (blur and noise); a
//! document without them (written before they were recorded) is judged
//! by the edges alone. A thin fibre inside a wider one that
//! neither sticks out nor brightens it leaves no trace in the image: no
//! analysis can tell such a pair from one fibre, and the evaluation
//! counts such graspable pairs apart from the visible ones.

use super::truth::{FibreTruth, GroundTruth, OpticsTruth};

/// How far (px) a partner's edge must stand beyond its host's to be seen:
/// half a pixel, where a blurred edge moves the half-maximum width by a
/// few tenths of a pixel.
pub const STICK_OUT_PX: f64 = 0.5;

/// How many σ of the noise (read and shot noise at that grey level) the
/// overlap's added brightness must exceed to be seen: one, "more than the
/// noise" (along l_min the analysis has hundreds of pixels to average).
pub const BRIGHTER_BY_NOISE: f64 = 1.0;

/// Whether fibres `a` and `b` of `truth` are a pair the image shows:
/// along a stretch of at least `params.grasp_l_min_um` of one's length,
/// the thinner's edge stands at least [`STICK_OUT_PX`] beyond the
/// wider's, or the overlap brightens the image by more than the noise.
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
    let optics = truth.optics;
    shows_two(fb, fa, px, optics) >= need || shows_two(fa, fb, px, optics) >= need
}

/// Whether some two fibres of `ids` are a pair the image shows.
pub fn any_pair_visible(truth: &GroundTruth, ids: &[u32]) -> bool {
    ids.iter()
        .enumerate()
        .any(|(i, &a)| ids[i + 1..].iter().any(|&b| pair_visible(truth, a, b)))
}

/// The longest stretch (px of arc length) along which, at every point,
/// the thinner of `partner` and `host` there has its outer edge at least
/// [`STICK_OUT_PX`] beyond the wider's (a wider fibre over a thinner one
/// shows as the wider alone),
/// or the overlap brightens the host by more than the noise
/// ([`overlap_brightening`]; only with `optics` and both fibres'
/// signals), beside the host (not beyond its ends), the partner's tips left
/// out.
fn shows_two(
    partner: &FibreTruth,
    host: &FibreTruth,
    um_per_px: f64,
    optics: Option<OpticsTruth>,
) -> f64 {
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
        let (hp, hh) = (hw(partner, i), hw(host, at));
        // The wider of the two there is the host: a wider fibre covering a
        // thinner one stands beyond its edges, yet the image shows only
        // the wider. Two show where the thinner's edge stands beyond the
        // wider's (or they lie apart).
        let sticks_out = d - (hp - hh).abs() >= STICK_OUT_PX;
        let brighter = || {
            let (Some(o), Some(sp), Some(sh)) =
                (optics, partner.signal.get(i), host.signal.get(at))
            else {
                return false;
            };
            let ((sh, hh), (sp, hp)) = if hh >= hp {
                ((sh, hh), (sp, hp))
            } else {
                ((sp, hp), (sh, hh))
            };
            let b = overlap_brightening(sh[0], sp[0], hh, hp, d, o.blur_sigma_px);
            let level = sh[1] + sh[0] * bar_peak(hh, o.blur_sigma_px) + b;
            let noise = (o.noise_sigma.powi(2) + 0.05 * level.max(0.0)).sqrt();
            b > BRIGHTER_BY_NOISE * noise
        };
        if !tip && beside && (sticks_out || brighter()) {
            run += step;
            best = best.max(run);
        } else {
            run = 0.0;
        }
    }
    best
}

/// How much brighter (grey levels, noise-free, after the blur σ `blur`
/// px) a host of signal `host` and half-width `hw_host` px is where a
/// partner of signal `partner` and half-width `hw_partner` px lies along
/// it, `d` px from its centreline: the overlap's excess over the host
/// alone, `combine(host, partner) − host` (the brighter plus a quarter of
/// the dimmer), on the strip both cover, blurred across as a bar.
///
/// ```
/// use fibregrasp::synth::visible::overlap_brightening;
/// // A thin fibre of signal 150 on the centre of a wider one of 150:
/// // a quarter of its signal, less what the blur spreads.
/// let b = overlap_brightening(150.0, 150.0, 1.5, 0.8, 0.0, 0.9);
/// assert!(b > 20.0 && b < 37.5, "{b}");
/// // Apart, no overlap, nothing added.
/// assert_eq!(overlap_brightening(150.0, 150.0, 1.5, 0.8, 4.0, 0.9), 0.0);
/// ```
pub fn overlap_brightening(
    host: f64,
    partner: f64,
    hw_host: f64,
    hw_partner: f64,
    d: f64,
    blur: f64,
) -> f64 {
    let excess = host.max(partner) + 0.25 * host.min(partner) - host;
    let lo = (d - hw_partner).max(-hw_host);
    let hi = (d + hw_partner).min(hw_host);
    let strip = (hi - lo).max(0.0);
    if strip <= 0.0 || excess <= 0.0 {
        return 0.0;
    }
    excess * bar_peak(strip / 2.0, blur)
}

/// The peak of a bar of half-width `hw` px and height 1 blurred by σ
/// `blur` px: `2Φ(hw/σ) − 1`.
fn bar_peak(hw: f64, blur: f64) -> f64 {
    if blur <= 0.0 {
        return 1.0;
    }
    2.0 * phi(hw / blur) - 1.0
}

/// The standard normal distribution function, by Abramowitz and Stegun
/// 7.1.26 (error below 1.5e-7).
pub(crate) fn phi(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    0.5 * (1.0 + erf.copysign(x))
}
