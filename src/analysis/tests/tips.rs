//! A fibre's length is measured to its round tips' apexes
//! (`tip_shift.rs`), whether it is narrow beside the blur or a hair.

use super::*;
use crate::synth::{render_layout, FibreKind, FibreShape, Layout, SceneSpec};

#[test]
fn a_round_tipped_fibre_measures_its_truths_length_whatever_its_width() {
    let spec = SceneSpec {
        width: 640,
        height: 480,
        ring: false,
        noise_sigma: 0.0,
        ..SceneSpec::default()
    };
    // Within a quarter pixel per fibre; a fibre not much wider than the
    // blur (σ 0.9 px) within 0.4 px.
    for (width, within) in [(2.5, 0.4), (4.0, 0.25), (8.0, 0.25), (12.0, 0.25)] {
        // The frame's single fibre is this one: no width rule holds it.
        let p = AnalysisParams {
            ring: false,
            fibre_width_um: width * UM,
            ..params()
        };
        let mut layout = Layout::empty(&spec);
        let (a, b) = ([170.3, 230.6], [430.1, 262.2]);
        layout.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[a, b],
            width,
            150.0,
        ));
        let scene = render_layout(&spec, &layout, 0, 0);
        let r = analyze(&scene.image, &p);
        let truth = scene.truth.fibres[0].length_um / UM;
        let got = r.objects[0].length_um.expect("a single fibre") / UM;
        assert!(
            (got - truth).abs() < within,
            "width {width} px: length {got:.2} px, truth {truth:.2} px"
        );
    }
}
