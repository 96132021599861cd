//! Synthetic polarised-backlight fibre scenes with exact ground truth.
//!
//! A scene is made in two steps: [`generate`] draws a random [`Layout`] (the
//! ring, fibres and trash as sub-pixel geometry with brightness), and
//! [`render_layout`] rasterises it with blur, vignetting and noise and
//! computes its [`GroundTruth`], including the oracle (the paper's rules on
//! the true centrelines). [`render`] does both from one seed.
//!
//! ```
//! use fibregrasp::synth::{render, SceneSpec};
//! let spec = SceneSpec { width: 400, height: 300, ring: false, fibres_min: 3, fibres_max: 3,
//!                        ..SceneSpec::default() };
//! let a = render(&spec, 7);
//! assert_eq!((a.image.width(), a.image.height()), (400, 300));
//! assert_eq!(a.image, render(&spec, 7).image); // same seed, same bytes
//! assert!(a.truth.fibres.len() >= 3);
//! ```
//!
//! Sequences (a drifting scene, for tracking) move the layout and render again:
//!
//! ```
//! use fibregrasp::synth::{generate, render_layout, SceneSpec};
//! let spec = SceneSpec { width: 400, height: 300, ring: false, ..SceneSpec::default() };
//! let layout = generate(&spec, 1);
//! let first = render_layout(&spec, &layout, 1, 100);
//! let later = render_layout(&spec, &layout.moved(5.0, -2.0, 1.5), 1, 101);
//! assert_eq!(first.truth.fibres.len(), later.truth.fibres.len()); // ids are stable
//! ```

use image::GrayImage;

pub mod draw;
pub(crate) mod geom;
pub mod layout;
mod noise;
mod raster;
pub(crate) use raster::{backdrop, overlap, Backdrop};
mod spec;
pub mod truth;
pub mod visible;

pub use layout::generate::generate;
pub use layout::{DrawnKink, FibreKind, FibreShape, Layout, Role, Speck};
pub use spec::SceneSpec;
pub use truth::{
    DimStretch, Exclusion, FibreTruth, GroundTruth, KinkTruth, NearTouchingPair, OpticsTruth,
    Oracle, RingTruth, SpeckTruth, TRUTH_SCHEMA,
};

/// A rendered scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The 8-bit grey image.
    pub image: GrayImage,
    /// What is really in it.
    pub truth: GroundTruth,
}

/// Renders the scene of `seed`: the same spec and seed give the same bytes.
/// `spec` should be valid ([`SceneSpec::validate`]); out-of-range values are
/// clamped rather than refused.
pub fn render(spec: &SceneSpec, seed: u64) -> Scene {
    let spec = spec.for_seed(seed);
    let layout = generate(&spec, seed);
    render_layout(&spec, &layout, seed, seed)
}

/// Renders a given layout with the noise of `noise_seed`; `seed` is only
/// recorded in the ground truth. Use it for sequences: move the layout
/// ([`Layout::moved`], or edit its fibres) and render again.
pub fn render_layout(spec: &SceneSpec, layout: &Layout, seed: u64, noise_seed: u64) -> Scene {
    let optics = raster::Optics {
        blur: spec.blur_sigma_px,
        noise: spec.noise_sigma,
        polarity: spec.polarity,
    };
    Scene {
        image: raster::rasterize(layout, &optics, noise_seed),
        truth: truth::ground_truth(spec, layout, seed),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::Status;

    fn small(ring: bool) -> SceneSpec {
        SceneSpec {
            width: 640,
            height: 480,
            ring,
            ..SceneSpec::default()
        }
    }

    #[test]
    fn a_lone_straight_fibre_has_the_length_and_grasp_points_geometry_gives() {
        let spec = small(false);
        let mut layout = Layout::empty(&spec);
        // 2.2 mm = 200 px along x, 36 µm wide.
        let (a, b) = ([200.0, 240.0], [400.0, 240.0]);
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[a, b],
            36.0 / 11.0,
            150.0,
        ));
        let scene = render_layout(&spec, &layout, 0, 0);
        let f = &scene.truth.fibres[0];
        assert!((f.length_um - 2200.0).abs() < 1e-6, "{}", f.length_um);
        assert!((f.width_um - 36.0).abs() < 0.5, "{}", f.width_um);
        assert!(f.curl.abs() < 1e-3, "{}", f.curl);
        assert_eq!(f.oracle.status, Some(Status::Graspable));
        let g = f.oracle.grasp.as_ref().unwrap();
        // Straight: B and E sit e_min (500 µm = 45.45 px) from each tip.
        let e_min = 500.0 / 11.0;
        let (p, q) = (g.points_px[0], g.points_px[1]);
        let (near, far) = if p[0] < q[0] { (p, q) } else { (q, p) };
        assert!((near[0] - (a[0] + e_min)).abs() < 0.01, "{near:?}");
        assert!((far[0] - (b[0] - e_min)).abs() < 0.01, "{far:?}");
        assert!((near[1] - 240.0).abs() < 1e-9 && (far[1] - 240.0).abs() < 1e-9);
        assert!((g.span_um - (2200.0 - 1000.0)).abs() < 0.1, "{}", g.span_um);
        assert_eq!(g.axis_deg, 0.0);
        assert_eq!(f.clearance_um, spec.params.clearance_search_um);
        // And the image shows it: bright on the centreline, dark beside it.
        assert!(scene.image.get_pixel(300, 240)[0] > 100);
        assert!(scene.image.get_pixel(300, 250)[0] < 40);
    }

    #[test]
    fn a_drawn_fibre_ends_where_its_truth_ends_whatever_its_width() {
        // The truth's length is tip to tip of the centreline: the image's
        // tip (half-way from the fibre's level to the background along the
        // axis) must be there, for a narrow fibre and a hair alike.
        let spec = SceneSpec {
            noise_sigma: 0.0,
            ..small(false)
        };
        for width in [4.0, 8.0, 14.0] {
            let mut layout = Layout::empty(&spec);
            let (a, b) = ([200.0, 240.0], [400.0, 240.0]);
            layout.fibres.push(FibreShape::along(
                FibreKind::Straight,
                &[a, b],
                width,
                150.0,
            ));
            let scene = render_layout(&spec, &layout, 0, 0);
            assert!((scene.truth.fibres[0].length_um - 2200.0).abs() < 1e-6);
            let grey = |x: f64| {
                let (x0, t) = (x.floor(), x - x.floor());
                let g = |x: f64| scene.image.get_pixel(x as u32, 240)[0] as f64;
                g(x0) * (1.0 - t) + g(x0 + 1.0) * t
            };
            let (inside, outside) = (grey(b[0] - width - 10.0), grey(b[0] + 12.0));
            let half = (inside + outside) / 2.0;
            let mut x = b[0] - width;
            while grey(x + 0.05) >= half {
                x += 0.05;
            }
            assert!(
                (x - b[0]).abs() < 0.35,
                "width {width}: tip at {x}, truth's at {}",
                b[0]
            );
        }
    }

    #[test]
    fn two_crossing_fibres_are_one_overlapping_blob() {
        let spec = small(false);
        let mut layout = Layout::empty(&spec);
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[150.0, 240.0], [450.0, 240.0]],
            3.0,
            150.0,
        ));
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[300.0, 100.0], [320.0, 380.0]],
            3.0,
            150.0,
        ));
        let t = render_layout(&spec, &layout, 0, 0).truth;
        assert_eq!(t.fibres[0].overlaps, vec![1]);
        assert_eq!(t.fibres[0].blob, t.fibres[1].blob);
        assert_eq!(t.fibres[0].oracle.status, Some(Status::Overlapping));
        assert_eq!(t.fibres[1].oracle.status, Some(Status::Overlapping));
    }

    #[test]
    fn a_neighbour_within_d_min_makes_a_fibre_too_close() {
        let spec = small(false);
        let mut layout = Layout::empty(&spec);
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[150.0, 200.0], [450.0, 200.0]],
            3.0,
            150.0,
        ));
        // 30 px below: edge at 30 − 1.5 = 28.5 px = 313.5 µm < d_min.
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[150.0, 230.0], [450.0, 230.0]],
            3.0,
            150.0,
        ));
        let t = render_layout(&spec, &layout, 0, 0).truth;
        assert!(t.fibres[0].overlaps.is_empty());
        assert!(
            (t.fibres[0].clearance_um - 28.5 * 11.0).abs() < 0.1,
            "{}",
            t.fibres[0].clearance_um
        );
        assert_eq!(t.fibres[0].oracle.status, Some(Status::TooClose));
    }

    #[test]
    fn fibres_touching_the_ring_and_short_blobs_are_not_objects() {
        let spec = SceneSpec {
            width: 1600,
            height: 1600,
            ..SceneSpec::default()
        };
        let mut layout = Layout::empty(&spec);
        let c = layout.ring.as_ref().unwrap().center;
        let r = layout.ring.as_ref().unwrap().inner_radius;
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[c[0] + r - 150.0, c[1]], [c[0] + r + 2.0, c[1]]],
            3.0,
            150.0,
        ));
        // 0.55 mm: trash.
        layout.fibres.push(FibreShape::along(
            FibreKind::Fine,
            &[[c[0], c[1]], [c[0] + 50.0, c[1]]],
            2.0,
            150.0,
        ));
        let t = render_layout(&spec, &layout, 0, 0).truth;
        assert!(t.fibres[0].touches_ring);
        assert_eq!(t.fibres[0].oracle.excluded, Some(Exclusion::TouchesRing));
        assert_eq!(t.fibres[1].oracle.excluded, Some(Exclusion::Trash));
        assert!(!t.fibres[1].oracle.object);
    }

    #[test]
    fn same_seed_same_bytes_and_truth_round_trips() {
        let spec = small(true);
        let a = render(&spec, 11);
        let b = render(&spec, 11);
        assert_eq!(a.image.as_raw(), b.image.as_raw());
        let json = serde_json::to_string(&a.truth).unwrap();
        let back: GroundTruth = serde_json::from_str(&json).unwrap();
        assert!(back == a.truth);
        assert_ne!(render(&spec, 12).image.as_raw(), a.image.as_raw());
    }

    /// FNV-1a, a hash with no dependency whose value cannot drift.
    fn fnv1a(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        })
    }

    #[test]
    fn the_default_preset_draws_the_same_scene_as_before_the_hard_preset() {
        // Hashes of the pixels and the truth document of this scene, taken
        // before the hard preset's draws were added: the default stream and
        // every default value must stay as they were.
        let spec = SceneSpec {
            width: 400,
            height: 300,
            ring: false,
            ..SceneSpec::default()
        };
        let s = render(&spec, 7);
        // Taken again when the tips became round discs ending at the
        // centreline's end (`layout::round_tip`), which moved every tip.
        assert_eq!(fnv1a(s.image.as_raw()), 0x85f7_c259_fddd_74d4);
        // The truth without the oracle's parameters, which gain a key with
        // every new step of the analysis (checked to be the oracle's own).
        // Its hash was taken when the analysis gained the hysteresis; the
        // truth files of the evaluation set's first scene were then equal,
        // but for those keys, to the ones written before the hard preset.
        let mut truth = serde_json::to_value(&s.truth).unwrap();
        let params = truth.as_object_mut().unwrap().remove("params").unwrap();
        assert_eq!(params, serde_json::to_value(spec.oracle_params()).unwrap());
        // The kinks drawn, the optics and the fibres' signal, added to the
        // truth since: everything else is as it was (the pixels above show
        // the kinks drawn and the signals are the same).
        truth.as_object_mut().unwrap().remove("optics");
        for f in truth["fibres"].as_array_mut().unwrap() {
            f.as_object_mut().unwrap().remove("kinks");
            f.as_object_mut().unwrap().remove("signal");
        }
        let json = serde_json::to_string(&truth).unwrap();
        assert_eq!(fnv1a(json.as_bytes()), 0x5992_35b7_a751_cc22);
    }

    #[test]
    fn a_spec_without_the_hard_preset_fields_reads_as_before() {
        let mut doc = serde_json::to_value(SceneSpec::default()).unwrap();
        let fields = doc.as_object_mut().unwrap();
        for key in [
            "vignetting",
            "background_gradient",
            "thin_share",
            "near_touching_share",
            "local_contrast",
            "faint_share",
        ] {
            assert!(fields.remove(key).is_some(), "{key}");
        }
        let back: SceneSpec = serde_json::from_value(doc).unwrap();
        assert_eq!(back, SceneSpec::default());
        // And a layout's light without a gradient has none.
        let l = Layout::empty(&small(false));
        let mut light = serde_json::to_value(l.background).unwrap();
        light.as_object_mut().unwrap().remove("gradient");
        let back: layout::Background = serde_json::from_value(light).unwrap();
        assert_eq!(back.gradient, [0.0, 0.0]);
    }

    #[test]
    fn hard_preset_values_are_checked() {
        assert!(SceneSpec::hard().validate().is_ok());
        let bad = SceneSpec {
            faint_share: 1.5,
            ..SceneSpec::hard()
        };
        assert_eq!(bad.validate().unwrap_err().key, "faint_share");
        let bad = SceneSpec {
            vignetting: Some(0.95),
            ..SceneSpec::hard()
        };
        assert_eq!(bad.validate().unwrap_err().key, "vignetting");
    }

    #[test]
    fn the_hard_light_falls_to_40_percent_and_its_gradient_spans_plus_minus_15() {
        let spec = SceneSpec {
            width: 1200,
            height: 900,
            ring: false,
            fibres_min: 3,
            fibres_max: 3,
            ..SceneSpec::hard()
        };
        let l = generate(&spec, 5);
        assert_eq!(l.background.vignetting, 0.6);
        let corners = [[0.0, 0.0], [1199.0, 0.0], [0.0, 899.0], [1199.0, 899.0]];
        let g: Vec<f64> = corners
            .iter()
            .map(|&p| layout::gradient_at(&l, p))
            .collect();
        let (lo, hi) = g
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(
            (hi - 15.0).abs() < 1e-9 && (lo + 15.0).abs() < 1e-9,
            "{g:?}"
        );
        // Relative light in the corners: 1 − 0.6·d²/r², about 0.4, never
        // held up by the floor of `illumination`.
        for &p in &corners {
            let i = layout::illumination(&l, p);
            assert!((0.25..0.55).contains(&i), "{p:?}: {i}");
        }
        // The default preset has neither.
        let d = generate(&small(false), 5);
        assert_eq!(d.background.gradient, [0.0, 0.0]);
        assert!(d.background.vignetting <= 0.25);
    }

    #[test]
    fn full_frames_have_the_requested_fibres_and_hard_cases() {
        let spec = SceneSpec::default();
        let s = render(&spec, 3);
        assert_eq!((s.image.width(), s.image.height()), (2452, 2056));
        let long = s
            .truth
            .fibres
            .iter()
            .filter(|f| f.kind != FibreKind::Fine)
            .count();
        assert!((4..=55).contains(&long), "{long}");
        let roles: std::collections::HashSet<Role> =
            s.truth.fibres.iter().map(|f| f.role).collect();
        for r in [
            Role::Entangled,
            Role::Crossing,
            Role::NearPair,
            Role::RingTouch,
            Role::Isolated,
        ] {
            assert!(roles.contains(&r), "no {r:?} in {roles:?}");
        }
        assert!(s
            .truth
            .fibres
            .iter()
            .any(|f| f.oracle.status == Some(Status::Graspable)));
    }
}
