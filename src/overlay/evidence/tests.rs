//! The evidence drawn on tiny scenes: where `where_px` says, in the
//! evidence's colour, for the objects the style names and no others.

use image::{GrayImage, Luma, Rgb, RgbImage};

use super::super::style::SHADOW;
use super::super::{draw, draw_window, Evidence, OverlayStyle, PictureWindow, EVIDENCE_COLOUR};
use crate::contract::{
    AnalysisResult, FibreObject, Neighbour, Note, NoteRule, Reason, Rule, Timing, SCHEMA,
};

/// An object decided by `rule` with evidence `at`, along `skeleton`.
fn decided(id: u32, rule: Rule, at: Vec<[f64; 2]>, skeleton: Vec<[u32; 2]>) -> FibreObject {
    let xs = skeleton.iter().map(|p| p[0]);
    let ys = skeleton.iter().map(|p| p[1]);
    let bbox = [
        xs.clone().min().unwrap(),
        ys.clone().min().unwrap(),
        xs.max().unwrap(),
        ys.max().unwrap(),
    ];
    let area = skeleton.len() as u32 * 3;
    let why = Reason::new(rule, format!("{rule} here"), None, None, at);
    FibreObject::decided(id, why, bbox, area, skeleton)
}

fn horizontal(x0: u32, x1: u32, y: u32) -> Vec<[u32; 2]> {
    (x0..=x1).map(|x| [x, y]).collect()
}

/// A 120x80 grey image and a result of `objects`.
fn scene(objects: Vec<FibreObject>) -> (GrayImage, AnalysisResult) {
    let img = GrayImage::from_pixel(120, 80, Luma([90]));
    let result = AnalysisResult {
        schema: SCHEMA.to_string(),
        width: 120,
        height: 80,
        um_per_px: 11.0,
        params: serde_json::json!({}),
        ring: None,
        objects,
        timing_ms: Timing::default(),
        width_reference: None,
    };
    (img, result)
}

/// Full size, no legend nor labels, the evidence as asked.
fn style(evidence: Evidence, highlight: Option<u32>) -> OverlayStyle {
    OverlayStyle {
        legend: false,
        labels: false,
        evidence,
        highlight,
        ..OverlayStyle::default()
    }
}

fn evidence_at(pic: &RgbImage, x: u32, y: u32) -> bool {
    pic[(x, y)] == EVIDENCE_COLOUR
}

/// The pixels in the evidence's colour.
fn evidence_pixels(pic: &RgbImage) -> Vec<(u32, u32)> {
    pic.enumerate_pixels()
        .filter(|(_, _, p)| **p == EVIDENCE_COLOUR)
        .map(|(x, y, _)| (x, y))
        .collect()
}

/// Two parallel fibres 20 px apart, the first `too_close` to the second:
/// its evidence is its skeleton point (60, 30) and the second's nearest
/// pixel (60, 50).
fn too_close_pair() -> (GrayImage, AnalysisResult) {
    let mut a = decided(
        0,
        Rule::ClearanceUnderDMin,
        vec![[60.0, 30.0], [60.0, 50.0]],
        horizontal(20, 100, 30),
    );
    a.reason.as_mut().unwrap().neighbour = Some(Neighbour::Object(1));
    let b = decided(
        1,
        Rule::ClearanceUnderDMin,
        vec![[30.0, 50.0], [30.0, 30.0]],
        horizontal(20, 100, 50),
    );
    scene(vec![a, b])
}

#[test]
fn a_too_close_fibre_is_joined_to_its_neighbours_nearest_pixel() {
    let (img, result) = too_close_pair();
    let pic = draw(&img, &result, &style(Evidence::Every, None));
    // The line between the outlines (at y 27..=33 and 47..=53), and a dot
    // on the neighbour's pixel.
    for y in 35..=45 {
        assert!(evidence_at(&pic, 60, y), "(60, {y}): {:?}", pic[(60, y)]);
        assert!(evidence_at(&pic, 30, y), "(30, {y})");
    }
    assert!(evidence_at(&pic, 60, 50) && evidence_at(&pic, 62, 50));
    assert!(evidence_at(&pic, 30, 30));
    // Nowhere else: the lines and dots only.
    for (x, y) in evidence_pixels(&pic) {
        let near = |cx: u32| x.abs_diff(cx) <= 4;
        assert!(near(60) || near(30), "evidence at ({x}, {y})");
    }
    // Edged in black beside the line.
    assert_eq!((pic[(59, 40)], pic[(62, 40)]), (SHADOW, SHADOW));
}

#[test]
fn without_evidence_the_picture_is_as_before() {
    let (img, result) = too_close_pair();
    let off = draw(&img, &result, &style(Evidence::Off, None));
    assert!(evidence_pixels(&off).is_empty());
    // By default, only a highlighted object's evidence is drawn.
    let plain = draw(&img, &result, &style(Evidence::Highlighted, None));
    assert_eq!(plain, off);
    let mut bare = result.clone();
    for o in &mut bare.objects {
        o.reason = None;
    }
    assert_eq!(draw(&img, &bare, &style(Evidence::Every, None)), off);
}

#[test]
fn the_highlighted_objects_evidence_only() {
    let (img, result) = too_close_pair();
    let pic = draw(&img, &result, &style(Evidence::Highlighted, Some(1)));
    assert!(evidence_at(&pic, 30, 40) && evidence_at(&pic, 30, 30));
    assert!(!evidence_at(&pic, 60, 40), "object 0's evidence drawn");
    let by_track = {
        let mut r = result.clone();
        r.objects[0].track_id = Some(7);
        let s = OverlayStyle {
            highlight_track: Some(7),
            ..style(Evidence::Highlighted, None)
        };
        draw(&img, &r, &s)
    };
    assert!(evidence_at(&by_track, 60, 40) && !evidence_at(&by_track, 30, 40));
}

#[test]
fn a_branch_point_is_ringed() {
    let mut cross = horizontal(20, 100, 40);
    cross.extend((10..=70).filter(|&y| y != 40).map(|y| [60, y]));
    let (img, result) = scene(vec![decided(
        0,
        Rule::BranchPoint,
        vec![[60.0, 40.0]],
        cross,
    )]);
    let pic = draw(&img, &result, &style(Evidence::Every, None));
    let found = evidence_pixels(&pic);
    assert!(found.len() > 30, "{}", found.len());
    // A ring round (60, 40), outside the outline (radius 3.5 px), within 9 px.
    for &(x, y) in &found {
        let r = (f64::from(x) - 60.0).hypot(f64::from(y) - 40.0);
        assert!((4.5..=9.0).contains(&r), "({x}, {y}) at {r:.1} px");
    }
    // All the way round.
    for k in 0..8 {
        let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
        let (ex, ey) = (60.0 + 7.0 * a.cos(), 40.0 + 7.0 * a.sin());
        assert!(
            found
                .iter()
                .any(|&(x, y)| (f64::from(x) - ex).hypot(f64::from(y) - ey) <= 1.5),
            "nothing near ({ex:.1}, {ey:.1})"
        );
    }
}

#[test]
fn the_stretch_that_failed_a_width_test_is_thickened() {
    let (img, result) = scene(vec![decided(
        0,
        Rule::WidthOverMax,
        vec![[40.2, 40.1], [80.4, 39.8]],
        horizontal(10, 110, 40),
    )]);
    let pic = draw(&img, &result, &style(Evidence::Every, None));
    for x in 40..=80 {
        for y in 39..=41 {
            assert!(evidence_at(&pic, x, y), "({x}, {y})");
        }
        assert_eq!(pic[(x, 42)], SHADOW, "({x}, 42)");
    }
    // The rest of the fibre stays as it was: its centreline visible.
    for x in [15, 30, 90, 105] {
        assert_eq!(pic[(x, 40)], Rgb([90, 90, 90]), "({x}, 40)");
    }
    assert!(evidence_pixels(&pic)
        .iter()
        .all(|&(x, y)| (39..=81).contains(&x) && (38..=42).contains(&y)));
}

#[test]
fn a_clusters_feret_diameter_and_a_bridged_gap_are_drawn() {
    let mut cluster = decided(
        0,
        Rule::FeretOverLMax,
        vec![[10.0, 10.0], [110.0, 10.0]],
        horizontal(10, 110, 10),
    );
    cluster.bbox_px = [10, 5, 110, 15];
    let mut bridged = decided(
        1,
        Rule::Graspable,
        vec![[20.0, 60.0], [90.0, 60.0]],
        horizontal(15, 100, 60),
    );
    bridged.reason.as_mut().unwrap().notes.push(Note {
        rule: NoteRule::TipBridged,
        message: "bridged".into(),
        where_px: vec![[100.0, 60.0], [110.0, 70.0]],
    });
    let (img, result) = scene(vec![cluster, bridged]);
    let pic = draw(&img, &result, &style(Evidence::Every, None));
    for x in 10..=110 {
        assert!(evidence_at(&pic, x, 10), "({x}, 10)");
    }
    assert!(evidence_at(&pic, 105, 65));
    // A graspable fibre's grasp points are its evidence, drawn as such.
    assert!(!evidence_at(&pic, 20, 60) && !evidence_at(&pic, 50, 60));
}

#[test]
fn a_window_draws_the_evidence_the_whole_picture_has() {
    let (img, result) = too_close_pair();
    for scale in [0.5, 1.0, 2.5] {
        let s = OverlayStyle {
            scale,
            ..style(Evidence::Every, None)
        };
        let whole = draw(&img, &result, &s);
        let window = PictureWindow::of_crop(img.dimensions(), scale, Some([50, 28, 30, 25]));
        let part = draw_window(&img, &result, &s, window);
        let crop =
            image::imageops::crop_imm(&whole, window.x, window.y, window.width, window.height)
                .to_image();
        assert!(part == crop, "at {scale}");
        assert!(!evidence_pixels(&part).is_empty(), "at {scale}");
    }
}
