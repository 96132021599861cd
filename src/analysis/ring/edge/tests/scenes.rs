//! The ring's circle on rendered scenes (blur, vignetting, noise, the
//! ring's texture, bright rim and wobble): a hand-made crowded one, where
//! many fibres touch the inner border, and generated ones of several seeds,
//! with the evaluation set's optics and harder ones. The bound is the
//! project's target: centre and inner radius within 0.5 px of the truth.

use crate::analysis::analyze;
use crate::analysis::params::{AnalysisParams, Polarity};
use crate::contract::{AnalysisResult, Ring};
use crate::geom::dist;
use crate::synth::{
    generate, render_layout, FibreKind, FibreShape, Layout, RingTruth, Role, SceneSpec,
};

/// The target (px).
const TARGET: f64 = 0.5;

/// Centre distance and inner radius difference (px).
fn off(found: &Ring, truth: &RingTruth) -> (f64, f64) {
    (
        dist(found.center_px, truth.center_px),
        (found.inner_radius_px - truth.inner_radius_px).abs(),
    )
}

/// The analysis with the grey-level fit, and with the binary border's only.
fn both(image: &image::GrayImage, params: &AnalysisParams) -> (AnalysisResult, AnalysisResult) {
    let binary = AnalysisParams {
        ring_edge_rays: 0,
        ..params.clone()
    };
    (analyze(image, params), analyze(image, &binary))
}

/// A frame a little larger than an 8 mm ring's well, the ring running out
/// of it: the generator's geometry at half the ring's size.
fn small_ring_spec() -> SceneSpec {
    SceneSpec {
        width: 1100,
        height: 1000,
        ring_inner_diameter_um: 8000.0,
        fibres_min: 20,
        fibres_max: 40,
        ..SceneSpec::default()
    }
}

#[test]
fn many_fibres_touching_the_border_leave_the_centre_and_radius_exact() {
    let spec = small_ring_spec();
    let mut layout = Layout::empty(&spec);
    let ring = layout.ring.clone().expect("the spec has a ring");
    // 24 straight fibres over the upper half of the border, from within the
    // ring 60-250 px into the well, tilted up to 20° off the radius.
    for k in 0..24 {
        let a = (200.0 + 140.0 * k as f64 / 23.0).to_radians();
        let tilt = (20.0 * ((k * 7 % 9) as f64 / 4.0 - 1.0)).to_radians();
        let len = 60.0 + 190.0 * ((k * 5 % 11) as f64 / 10.0);
        let start = [
            ring.center[0] + (ring.inner_radius + 12.0) * a.cos(),
            ring.center[1] + (ring.inner_radius + 12.0) * a.sin(),
        ];
        let inward = a + std::f64::consts::PI + tilt;
        let end = [
            start[0] + (len + 12.0) * inward.cos(),
            start[1] + (len + 12.0) * inward.sin(),
        ];
        let width = 3.0 + (k % 3) as f64;
        let mut f = FibreShape::along(FibreKind::Straight, &[start, end], width, 130.0);
        f.role = Role::RingTouch;
        layout.fibres.push(f);
    }
    let scene = render_layout(&spec, &layout, 0, 7);
    let truth = scene.truth.ring.expect("a ring in the truth");
    assert!(scene.truth.fibres.iter().all(|f| f.touches_ring));
    let (new, old) = both(&scene.image, &scene.truth.params);
    let (dc, dr) = off(old.ring.as_ref().expect("a ring"), &truth);
    assert!(
        dc > 1.0 || dr > 1.0,
        "the binary border's fit is not pulled: {:?}",
        old.ring
    );
    let (nc, nr) = off(new.ring.as_ref().expect("a ring"), &truth);
    assert!(nc <= TARGET && nr <= TARGET, "{:?} vs {truth:?}", new.ring);
    eprintln!("centre / radius error {nc:.3} / {nr:.3} px (binary border: {dc:.2} / {dr:.2})");
    // Only the circle changes: the same objects either way.
    assert_eq!(new.objects, old.objects);
}

#[test]
fn the_ring_is_within_half_a_pixel_on_generated_scenes() {
    let hard = SceneSpec {
        blur_sigma_px: 1.3,
        noise_sigma: 7.0,
        ..small_ring_spec()
    };
    let mut dark = small_ring_spec();
    dark.polarity = Polarity::Dark;
    dark.params.polarity = Polarity::Dark;
    let mut cases: Vec<(&str, SceneSpec, u64)> = Vec::new();
    for seed in 0..4 {
        cases.push(("small", small_ring_spec(), seed));
        cases.push(("hard", hard.clone(), seed));
    }
    cases.push(("dark", dark, 5));
    // Full frames, the second one where the binary border's fit is far off.
    cases.push(("full", SceneSpec::default(), 0));
    cases.push(("full", SceneSpec::default(), 1));
    let mut worst = (0.0f64, 0.0f64);
    let mut binary_worst = (0.0f64, 0.0f64);
    for (name, spec, seed) in cases {
        let scene = render_layout(&spec, &generate(&spec, seed), seed, seed);
        let truth = scene.truth.ring.expect("a ring in the truth");
        let (new, old) = both(&scene.image, &scene.truth.params);
        let (dc, dr) = off(new.ring.as_ref().expect("a ring"), &truth);
        assert!(
            dc <= TARGET && dr <= TARGET,
            "{name} seed {seed}: {:?} vs {truth:?}",
            new.ring
        );
        assert_eq!(new.objects, old.objects, "{name} seed {seed}");
        worst = (worst.0.max(dc), worst.1.max(dr));
        let (bc, br) = off(old.ring.as_ref().expect("a ring"), &truth);
        binary_worst = (binary_worst.0.max(bc), binary_worst.1.max(br));
    }
    // These scenes are no easy ones for the binary border.
    assert!(
        binary_worst.0 > 1.0 && binary_worst.1 > 1.0,
        "{binary_worst:?}"
    );
    eprintln!("worst centre / radius error: {worst:?} (binary border: {binary_worst:?})");
}
