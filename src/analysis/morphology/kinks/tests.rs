//! The kink detector on drawn centrelines: corners of known angle on
//! straight and curled fibres are found where they are, with their angle;
//! smooth curl and pixel steps are not kinks.

use super::*;
use proptest::prelude::*;

/// A centreline drawn by its curvature: `len` px from `start` heading
/// `dir` (radians), sampled every `step` px, turning `kappa(s)` radians per
/// px at arc length `s`.
fn drawn(
    start: [f64; 2],
    dir: f64,
    len: f64,
    step: f64,
    kappa: impl Fn(f64) -> f64,
) -> Vec<[f64; 2]> {
    let (mut p, mut th) = (start, dir);
    let mut out = vec![p];
    let sub = 8;
    let mut s = 0.0;
    while s < len {
        for _ in 0..sub {
            let ds = step / sub as f64;
            th += kappa(s + ds / 2.0) * ds;
            p = [p[0] + th.cos() * ds, p[1] + th.sin() * ds];
            s += ds;
        }
        out.push(p);
    }
    out
}

/// The curvature of a kink of `angle` radians at `at`, spread as a
/// Gaussian of σ `spread` px (as the generator draws them).
fn kink(s: f64, at: f64, angle: f64, spread: f64) -> f64 {
    let z = (s - at) / spread;
    angle * (-0.5 * z * z).exp() / (spread * std::f64::consts::TAU.sqrt())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// A kink of 12–150° on a straight fibre is found once, where it is,
    /// with its angle.
    #[test]
    fn a_kink_on_a_straight_fibre_is_found_with_its_angle(
        angle in 12f64..150.0, sign in prop::bool::ANY, spread in 0.3f64..2.5,
        dir in 0f64..std::f64::consts::TAU, width in 2.5f64..4.0,
        before in 50f64..120.0, after in 50f64..120.0,
    ) {
        let a = angle.to_radians() * if sign { 1.0 } else { -1.0 };
        let pts = drawn([500.0, 500.0], dir, before + after, 1.0, |s| kink(s, before, a, spread));
        let k = find_kinks(&pts, width);
        prop_assert_eq!(k.len(), 1, "{:?}", k);
        prop_assert!((k[0].angle_deg - angle).abs() < 2.0, "{:?} for {}", k, angle);
        prop_assert!((k[0].s - before).abs() < width, "{:?} at {}", k, before);
    }

    /// A kink on a curled fibre (a bend of radius 40–400 px) is found with
    /// its own angle: the bend is taken out.
    #[test]
    fn a_kink_on_a_curled_fibre_is_found_with_its_own_angle(
        angle in 20f64..120.0, radius in 40f64..400.0, spread in 0.3f64..2.0,
        curl_sign in prop::bool::ANY, dir in 0f64..std::f64::consts::TAU,
    ) {
        let c = if curl_sign { 1.0 } else { -1.0 } / radius;
        let pts = drawn([500.0, 500.0], dir, 160.0, 1.0, |s| c + kink(s, 80.0, angle.to_radians(), spread));
        let k = find_kinks(&pts, 3.0);
        prop_assert_eq!(k.len(), 1, "{:?}", k);
        prop_assert!((k[0].angle_deg - angle).abs() < 3.0, "{:?} for {}", k, angle);
    }

    /// A curly fibre without kinks — curvature up to 1/70 px⁻¹ changing
    /// over wavelengths of 80–250 px — has none.
    #[test]
    fn a_curly_fibre_without_kinks_has_none(
        c0 in -0.005f64..0.005, amp in 0.0f64..0.009, wl in 80f64..250.0,
        phase in 0f64..std::f64::consts::TAU, dir in 0f64..std::f64::consts::TAU,
    ) {
        let k0 = std::f64::consts::TAU / wl;
        let pts = drawn([500.0, 500.0], dir, 300.0, 1.0, |s| c0 + amp * (k0 * s + phase).sin());
        let k = find_kinks(&pts, 3.0);
        prop_assert!(k.is_empty(), "{:?}", k);
    }

    /// A straight fibre's skeleton, pixel centres in 8-connected steps at
    /// any slope, has no kink: pixel steps are neither kinks nor curl.
    #[test]
    fn pixel_steps_are_no_kinks(dir in 0f64..std::f64::consts::TAU, len in 40f64..300.0) {
        let mut px: Vec<[f64; 2]> = Vec::new();
        for i in 0..=(len as usize) {
            let p = [(100.0 + i as f64 * dir.cos()).round(), (100.0 + i as f64 * dir.sin()).round()];
            if px.last() != Some(&p) {
                px.push(p);
            }
        }
        prop_assert!(find_kinks(&px, 3.0).is_empty());
    }
}

#[test]
fn two_kinks_far_apart_are_both_found_in_order() {
    let pts = drawn([0.0, 0.0], 0.0, 300.0, 1.0, |s| {
        kink(s, 90.0, 45f64.to_radians(), 1.0) + kink(s, 200.0, -90f64.to_radians(), 1.0)
    });
    let k = find_kinks(&pts, 3.0);
    assert_eq!(k.len(), 2, "{k:?}");
    assert!(
        (k[0].s - 90.0).abs() < 3.0 && (k[0].angle_deg - 45.0).abs() < 2.0,
        "{k:?}"
    );
    assert!(
        (k[1].s - 200.0).abs() < 3.0 && (k[1].angle_deg - 90.0).abs() < 2.0,
        "{k:?}"
    );
}

#[test]
fn the_arc_grows_with_the_kinks_spread() {
    let arc = |spread: f64| {
        let pts = drawn([0.0, 0.0], 0.0, 200.0, 1.0, |s| kink(s, 100.0, 1.0, spread));
        find_kinks(&pts, 3.0)[0].arc_px
    };
    let (sharp, soft) = (arc(0.5), arc(3.0));
    assert!(sharp < soft, "{sharp} {soft}");
    // A Gaussian turn's 10–90 % span is 2.56 σ, over 0.8: 3.2 σ.
    assert!((soft - 3.2 * 3.0).abs() < 3.0, "{soft}");
}

#[test]
fn a_kink_nearer_a_tip_than_the_stretches_reach_is_not_seen() {
    // 3 px wide: arc 9 px (half 5), stretch 12 px: 17 px from the tip.
    let pts = drawn([0.0, 0.0], 0.0, 200.0, 1.0, |s| kink(s, 10.0, 1.0, 0.5));
    assert!(find_kinks(&pts, 3.0).is_empty());
}

#[test]
fn too_short_or_degenerate_centrelines_have_no_kinks() {
    assert!(find_kinks(&[], 3.0).is_empty());
    assert!(find_kinks(&[[1.0, 1.0]], 3.0).is_empty());
    assert!(find_kinks(&[[1.0, 1.0]; 50], 3.0).is_empty());
    let short: Vec<[f64; 2]> = (0..20).map(|i| [i as f64, 0.0]).collect();
    assert!(find_kinks(&short, f64::NAN).is_empty());
}
