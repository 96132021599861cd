//! What a user relies on from the d_min test and the evaluation's counting
//! of what the image can show: a fibre whose true clearance lies just
//! under d_min is never graspable, one just over it is; two fibres one
//! inside the other are a pair the image shows only when it shows them;
//! fibres fused beside a neighbour count as fused only when the image
//! could divide them.

use fibregrasp::analysis::analyze;
use fibregrasp::contract::Status;
use fibregrasp::eval::separable::{pair_separable, pair_valley_depth};
use fibregrasp::synth::visible::pair_visible;
use fibregrasp::synth::{render_layout, FibreKind, FibreShape, Layout, SceneSpec};

/// A frame without a ring at 11 µm/px (d_min 500 µm = 45.45 px), the
/// evaluation set's blur and noise.
fn spec() -> SceneSpec {
    SceneSpec {
        width: 700,
        height: 400,
        ring: false,
        ..SceneSpec::default()
    }
}

/// A straight fibre 36 µm wide along y = 150 (2.2 mm long) and a
/// neighbour below it whose edge lies `clear_px` from its centreline.
fn pair_apart(clear_px: f64) -> Layout {
    let spec = spec();
    let mut layout = Layout::empty(&spec);
    let w = 36.0 / 11.0;
    layout.fibres.push(FibreShape::along(
        FibreKind::Straight,
        &[[200.0, 150.0], [400.0, 150.0]],
        w,
        150.0,
    ));
    let y = 150.0 + clear_px + w / 2.0;
    layout.fibres.push(FibreShape::along(
        FibreKind::Straight,
        &[[150.0, y], [450.0, y]],
        w,
        150.0,
    ));
    layout
}

/// The status of the object on the first fibre, with the truth's
/// clearance (µm) and the measured one.
fn judged(clear_px: f64, noise_seed: u64) -> (Status, f64, f64) {
    let spec = spec();
    let scene = render_layout(&spec, &pair_apart(clear_px), 0, noise_seed);
    let truth = &scene.truth.fibres[0];
    let r = analyze(&scene.image, &scene.truth.params);
    let o = r
        .objects
        .iter()
        .find(|o| o.bbox_px[1] <= 150 && o.bbox_px[3] >= 150 && o.bbox_px[0] > 150)
        .expect("the fibre is found");
    (
        o.status,
        truth.clearance_um,
        o.clearance_um.expect("a single fibre"),
    )
}

#[test]
fn a_fibre_just_under_d_min_is_never_graspable_and_one_just_over_is() {
    // 44.85 px = 493 µm and 46.36 px = 510 µm from the neighbour's edge:
    // 0.6 and 0.9 px either side of d_min, less than the pixel the
    // clearance was once measured to.
    for seed in 0..4 {
        let (status, truth, measured) = judged(44.85, seed);
        assert!(truth < 500.0, "{truth}");
        assert_eq!(
            status,
            Status::TooClose,
            "true {truth:.1} µm, measured {measured:.1} µm"
        );
        let (status, truth, measured) = judged(46.36, seed);
        assert!(truth > 500.0, "{truth}");
        assert_eq!(
            status,
            Status::Graspable,
            "true {truth:.1} µm, measured {measured:.1} µm"
        );
        // Sub-pixel: within a third of a pixel of the truth.
        assert!(
            (measured - truth).abs() < 11.0 / 3.0,
            "true {truth:.1} µm, measured {measured:.1} µm"
        );
    }
}

/// A host fibre 3.1 px wide and a 1.6 px partner along it, `offset_px`
/// from its centreline, of signal `partner_signal`.
fn inside(offset_px: f64, partner_signal: f64) -> fibregrasp::synth::GroundTruth {
    let spec = spec();
    let mut layout = Layout::empty(&spec);
    layout.fibres.push(FibreShape::along(
        FibreKind::Straight,
        &[[150.0, 200.0], [550.0, 200.0]],
        3.1,
        150.0,
    ));
    layout.fibres.push(FibreShape::along(
        FibreKind::Straight,
        &[[250.0, 200.0 + offset_px], [450.0, 200.0 + offset_px]],
        1.6,
        partner_signal,
    ));
    render_layout(&spec, &layout, 0, 0).truth
}

#[test]
fn a_thin_fibre_inside_a_wider_one_is_shown_by_the_brightness_it_adds() {
    // 0.3 px from the centreline its edge stays inside the host's (0.3 +
    // 0.8 < 1.55 + 0.5): the edges show nothing, but the overlap adds a
    // quarter of its signal, far above the noise.
    let t = inside(0.3, 150.0);
    assert!(t.optics.is_some() && !t.fibres[1].signal.is_empty());
    assert!(pair_visible(&t, 0, 1));
    // The same pair judged by its edges alone (a document without the
    // optics) is one the image cannot show.
    let mut edges_only = t.clone();
    edges_only.optics = None;
    assert!(!pair_visible(&edges_only, 0, 1));
    // A partner so faint that a quarter of it is within the noise (read
    // noise σ 2.5): nothing shows it.
    let faint = inside(0.3, 8.0);
    assert!(!pair_visible(&faint, 0, 1));
    // Its edge 1 px beyond the host's: shown by the edges, however faint.
    let out = inside(1.75, 8.0);
    assert!(pair_visible(&out, 0, 1));
}

#[test]
fn fibres_fused_only_count_where_the_image_could_divide_them() {
    let spec = spec();
    let pair = |gap: f64, w2: f64| {
        let mut layout = Layout::empty(&spec);
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[150.0, 200.0], [550.0, 200.0]],
            3.5,
            150.0,
        ));
        let y = 200.0 + 1.75 + gap + w2 / 2.0;
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[150.0, y], [550.0, y]],
            w2,
            150.0,
        ));
        render_layout(&spec, &layout, 0, 0).truth
    };
    // Two 3.5 px fibres 3 px apart under σ 0.9: a deep valley.
    let wide = pair(3.0, 3.5);
    let d = pair_valley_depth(&wide, 0, 1).unwrap();
    assert!(d > 0.5, "{d}");
    assert!(pair_separable(&wide, 0, 1));
    // A 1.3 px fibre 0.6 px beside a 3.5 px one: the blur leaves it a
    // shoulder of the other, no valley to divide them by.
    let shallow = pair(0.6, 1.3);
    let d = pair_valley_depth(&shallow, 0, 1).unwrap();
    assert!(d < 0.1, "{d}");
    assert!(!pair_separable(&shallow, 0, 1));
}
