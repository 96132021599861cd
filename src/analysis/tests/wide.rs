//! Wide fibres (hair, softwood: 60–110 µm at 7.6 µm/px): what tells a
//! twist or a fibre's own wandering width from a pair, and the reference a
//! frame of clusters gives a lone fibre.

use image::GrayImage;

use crate::analysis::params::AnalysisParams;
use crate::analysis::*;
use crate::contract::{AnalysisResult, FibreObject, ReferenceSource, Rule, Status};
use crate::synth::draw::draw_fibre;

fn params() -> AnalysisParams {
    AnalysisParams {
        um_per_px: 7.6,
        ring: false,
        ..AnalysisParams::default()
    }
}

fn dark(w: u32, h: u32) -> GrayImage {
    GrayImage::from_pixel(w, h, image::Luma([12]))
}

/// A horizontal fibre along y = `y` from x = `x0` to `x1`, `width(x)` px
/// wide (edges anti-aliased over a pixel), of grey level `value` (the
/// brighter of it and what is there).
fn draw_band(img: &mut GrayImage, y: f64, x0: u32, x1: u32, width: impl Fn(f64) -> f64, value: u8) {
    for x in x0..=x1 {
        let hw = width(x as f64) / 2.0;
        let (y0, y1) = ((y - hw - 1.0).floor() as u32, (y + hw + 1.0).ceil() as u32);
        for yy in y0..=y1.min(img.height() - 1) {
            let c = (hw + 0.5 - (yy as f64 - y).abs()).clamp(0.0, 1.0);
            let v = 12.0 + c * (value as f64 - 12.0);
            let p = img.get_pixel_mut(x, yy);
            p.0[0] = p.0[0].max(v.round() as u8);
        }
    }
}

/// Three single fibres 12 px (91 µm) wide, apart, for the frame's reference.
fn with_references(w: u32, h: u32) -> GrayImage {
    let mut img = dark(w, h);
    for y in [60.3, 160.3, 260.3] {
        draw_band(&mut img, y, 100, 400, |_| 12.0, 200);
    }
    img
}

/// The status and rule of the object whose box holds row `y`.
fn at_row(r: &AnalysisResult, y: u32) -> (Status, Rule, String) {
    let o = r
        .objects
        .iter()
        .find(|o| o.bbox_px[1] <= y && y <= o.bbox_px[3])
        .expect("an object there");
    let why = o.reason.clone().expect("a reason");
    (o.status, why.rule, why.message)
}

#[test]
fn a_twisted_wide_fibre_is_graspable() {
    // 12 px wide, narrowed to 0.6 of that over 25 px in the middle and as
    // wide again beyond: a ribbon twisted edge-on, as bright as the rest.
    let mut img = with_references(600, 500);
    let twist = |x: f64| {
        let d = (x - 250.0).abs();
        12.0 * if d < 12.5 {
            0.6
        } else if d < 16.5 {
            0.6 + 0.4 * (d - 12.5) / 4.0
        } else {
            1.0
        }
    };
    draw_band(&mut img, 400.3, 100, 400, twist, 200);
    let r = analyze(&img, &params());
    let (status, rule, why) = at_row(&r, 400);
    assert_eq!(
        (status, rule),
        (Status::Graspable, Rule::Graspable),
        "{why}"
    );
    let used = r.width_reference.unwrap();
    assert_eq!(used.reference_source, Some(ReferenceSource::SingleFibres));
}

#[test]
fn a_wide_fibre_whose_width_wanders_slowly_is_graspable() {
    // From 18 px to 8 px wide over 300 px (2.3 mm): its own width, not a
    // pair's end (which changes within about a fibre's width).
    let mut img = with_references(600, 500);
    let wander = |x: f64| 13.0 + 5.0 * (std::f64::consts::PI * (x - 100.0) / 300.0).cos();
    draw_band(&mut img, 400.3, 100, 400, wander, 200);
    let (status, rule, why) = at_row(&analyze(&img, &params()), 400);
    assert_eq!(
        (status, rule),
        (Status::Graspable, Rule::Graspable),
        "{why}"
    );
}

#[test]
fn where_one_wide_fibre_of_a_pair_ends_is_still_overlapping() {
    // 12 px wide, and beside it, edges overlapping by 1.5 px (no valley
    // between them), a second 11 px wide along its first half: the width
    // steps from 21.5 to 12 px.
    let mut img = with_references(600, 500);
    draw_band(&mut img, 400.3, 100, 400, |_| 12.0, 200);
    draw_band(&mut img, 410.3, 100, 250, |_| 11.0, 200);
    let (status, rule, why) = at_row(&analyze(&img, &params()), 400);
    assert_eq!(status, Status::Overlapping, "{why}");
    assert!(
        matches!(
            rule,
            Rule::NarrowWidth | Rule::WidthStep | Rule::DoubleWidth
        ),
        "{rule:?}: {why}"
    );
}

#[test]
fn a_lone_wide_fibre_beside_clusters_is_judged_against_their_stretches() {
    // One fibre 12 px (91 µm) wide alone, and a cross of two more: no
    // three single fibres to measure the reference on, so it comes from
    // the cross's arms, and the lone fibre is not "too wide" against the
    // configured 35 µm.
    let mut img = dark(700, 600);
    draw_band(&mut img, 80.3, 100, 400, |_| 12.0, 200);
    draw_fibre(&mut img, &[[220.3, 305.2], [480.3, 455.2]], 12.0, 200);
    draw_fibre(&mut img, &[[220.3, 455.2], [480.3, 305.2]], 12.0, 200);
    let r = analyze(&img, &params());
    let (status, rule, why) = at_row(&r, 80);
    assert_eq!(
        (status, rule),
        (Status::Graspable, Rule::Graspable),
        "{why}"
    );
    let used = r.width_reference.unwrap();
    assert_eq!(
        used.reference_source,
        Some(ReferenceSource::ClusterStretches),
        "{used:?}"
    );
    assert!((used.reference_width_um - 91.0).abs() < 12.0, "{used:?}");
    // Alone, with nothing to measure on, the configured value holds.
    let mut alone = dark(700, 600);
    draw_band(&mut alone, 80.3, 100, 400, |_| 12.0, 200);
    let r = analyze(&alone, &params());
    assert_eq!(at_row(&r, 80).1, Rule::WidthOverMax);
    let used = r.width_reference.unwrap();
    assert_eq!(used.reference_source, Some(ReferenceSource::Configured));
}

#[test]
fn a_thin_pair_widening_slowly_is_not_one_graspable_fibre() {
    // The small open set's scene of seed 407: a fibre 25 µm wide with a
    // second, 22 µm, lying along it and drifting apart and back twice; the
    // width swings slowly between one fibre (2.7 σ of the blur) and 1.8
    // times that, as slowly as a wide fibre's own wandering width. Too
    // thin for the exemptions: it stays a pair.
    let spec = crate::synth::SceneSpec {
        width: 1100,
        height: 900,
        ring: false,
        fibres_min: 4,
        fibres_max: 12,
        ..crate::synth::SceneSpec::default()
    };
    let scene = crate::synth::render(&spec, 407);
    let pair: Vec<_> = scene
        .truth
        .fibres
        .iter()
        .filter(|f| f.blob_fibres == 2 && f.length_um > 2000.0)
        .collect();
    assert_eq!(pair.len(), 2, "the scene's entangled pair");
    let r = analyze(&scene.image, &scene.truth.params);
    let o = object_over(&r, pair[1]);
    let why = o.reason.clone().expect("a reason");
    assert_eq!(
        o.status,
        Status::Overlapping,
        "{:?}: {}",
        why.rule,
        why.message
    );
}

/// The object of `r` whose box holds the middle of `f`'s centreline.
fn object_over<'a>(r: &'a AnalysisResult, f: &crate::synth::FibreTruth) -> &'a FibreObject {
    let mid = f.centreline_px[f.centreline_px.len() / 2];
    r.objects
        .iter()
        .find(|o| {
            let b = o.bbox_px;
            (b[0] as f64) <= mid[0]
                && mid[0] <= b[2] as f64
                && (b[1] as f64) <= mid[1]
                && mid[1] <= b[3] as f64
        })
        .expect("an object over the fibre")
}

#[test]
fn a_thin_partner_brightening_its_host_is_not_one_graspable_fibre() {
    // The hard set's scene 26 (seed 2026): a fibre 17 µm wide with a
    // second, 28 µm, lying on it a pixel off its axis along 1 mm, under a
    // blur of σ 1.3 px. Their width steps only 1.15 times where the second
    // ends, below double_width_step_ratio; the peak grey level doubles
    // there. It came out one graspable fibre.
    let scene = crate::synth::render(&crate::synth::SceneSpec::hard(), 2026);
    let t = &scene.truth;
    let partner = &t.fibres[12];
    assert_eq!(t.fibres[7].overlaps, vec![12], "the scene's pair");
    assert!(crate::synth::visible::pair_visible(t, 7, 12));
    let r = analyze(&scene.image, &t.params);
    let o = object_over(&r, partner);
    let why = o.reason.clone().expect("a reason");
    assert_eq!(
        o.status,
        Status::Overlapping,
        "{:?}: {}",
        why.rule,
        why.message
    );
    assert_eq!(why.rule, Rule::WidthStep, "{}", why.message);
    assert!(why.message.contains("brightness"), "{}", why.message);
}
