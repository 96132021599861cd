//! The overlay drawn on a small scene: colours by status, grasp points,
//! ring, scale, highlighting, labels and legend, clipping.

use super::*;
use crate::contract::{Grasp, Ring, Timing, SCHEMA};

fn object(id: u32, status: Status, skeleton: Vec<[u32; 2]>) -> FibreObject {
    let xs = skeleton.iter().map(|p| p[0]);
    let ys = skeleton.iter().map(|p| p[1]);
    let bbox = [
        xs.clone().min().unwrap(),
        ys.clone().min().unwrap(),
        xs.max().unwrap(),
        ys.max().unwrap(),
    ];
    let area = skeleton.len() as u32 * 3;
    FibreObject::new(id, status, bbox, area, skeleton)
}

fn horizontal(x0: u32, x1: u32, y: u32) -> Vec<[u32; 2]> {
    (x0..=x1).map(|x| [x, y]).collect()
}

/// A 400x300 scene: a ring, a graspable fibre with grasp points, a
/// too-close fibre and an overlapping one.
fn scene() -> (GrayImage, AnalysisResult) {
    let img = GrayImage::from_pixel(400, 300, image::Luma([40]));
    let mut graspable = object(0, Status::Graspable, horizontal(150, 250, 150));
    graspable.grasp = Some(Grasp {
        points_px: [[170.0, 150.0], [230.0, 150.0]],
        span_um: 660.0,
        axis_deg: 0.0,
        points_stage_um: None,
        table_rotation_deg: None,
    });
    let close = object(1, Status::TooClose, horizontal(150, 250, 200));
    let diagonal: Vec<[u32; 2]> = (0..60).map(|i| [250 + i, 60 + i]).collect();
    let overlapping = object(2, Status::Overlapping, diagonal);
    let result = AnalysisResult {
        schema: SCHEMA.to_string(),
        width: 400,
        height: 300,
        um_per_px: 11.0,
        params: serde_json::json!({}),
        ring: Some(Ring {
            center_px: [200.0, 150.0],
            inner_radius_px: 140.0,
        }),
        objects: vec![graspable, close, overlapping],
        timing_ms: Timing::default(),
    };
    (img, result)
}

fn px(pic: &RgbImage, x: u32, y: u32) -> Rgb<u8> {
    *pic.get_pixel(x, y)
}

#[test]
fn skeletons_are_coloured_by_status() {
    let (img, result) = scene();
    let pic = draw(&img, &result, &OverlayStyle::default());
    assert_eq!(pic.dimensions(), (400, 300));
    // Away from the grasp points and the labels.
    for x in [160, 200, 245] {
        assert_eq!(px(&pic, x, 150), status_colour(Status::Graspable), "x={x}");
        assert_eq!(px(&pic, x, 200), status_colour(Status::TooClose), "x={x}");
    }
    assert_eq!(px(&pic, 280, 90), status_colour(Status::Overlapping));
    // The statuses' colours are distinct, so the picture can be read.
    let mut colours: Vec<_> = Status::ALL.iter().map(|&s| status_colour(s).0).collect();
    colours.extend([RING_COLOUR.0, GRASP_COLOUR.0]);
    let n = colours.len();
    colours.sort();
    colours.dedup();
    assert_eq!(colours.len(), n);
}

#[test]
fn grasp_points_and_ring_are_drawn_background_kept() {
    let (img, result) = scene();
    let pic = draw(&img, &result, &OverlayStyle::default());
    for (x, y) in [(170, 150), (230, 150)] {
        assert_eq!(px(&pic, x, y), GRASP_COLOUR);
        // A mark, wider than the skeleton.
        assert_eq!(px(&pic, x, y - 2), GRASP_COLOUR);
    }
    // The ring's inner border: centre (200, 150), radius 140.
    for (x, y) in [(340, 150), (60, 150), (200, 10), (200, 290)] {
        assert_eq!(px(&pic, x, y), RING_COLOUR, "({x}, {y})");
    }
    // Inside the ring, away from everything: the image itself.
    assert_eq!(px(&pic, 200, 100).0, [40, 40, 40]);
    assert_eq!(px(&pic, 100, 250).0, [40, 40, 40]);
}

#[test]
fn the_axis_joins_the_grasp_points_of_a_curved_fibre() {
    let (img, mut result) = scene();
    // An arc whose chord lies off the skeleton.
    let arc: Vec<[u32; 2]> = (0..=80)
        .map(|i| {
            let x = 160 + i;
            let dy = ((i as f64 - 40.0) / 40.0).powi(2) * 20.0;
            [x, (230.0 + dy) as u32]
        })
        .collect();
    let mut curved = object(0, Status::Graspable, arc);
    curved.grasp = Some(Grasp {
        points_px: [[165.0, 248.0], [235.0, 248.0]],
        span_um: 900.0,
        axis_deg: 0.0,
        points_stage_um: None,
        table_rotation_deg: None,
    });
    result.objects = vec![curved];
    let pic = draw(&img, &result, &OverlayStyle::default());
    assert_eq!(px(&pic, 200, 248), GRASP_COLOUR);
    assert_eq!(px(&pic, 200, 230), status_colour(Status::Graspable));
}

#[test]
fn scale_is_respected() {
    let (img, result) = scene();
    // Without the legend, which would cover much of so small a picture.
    let half = OverlayStyle {
        scale: 0.5,
        legend: false,
        ..Default::default()
    };
    let pic = draw(&img, &result, &half);
    assert_eq!(pic.dimensions(), (200, 150));
    assert_eq!(px(&pic, 100, 75), status_colour(Status::Graspable));
    assert_eq!(px(&pic, 100, 100), status_colour(Status::TooClose));
    assert_eq!(px(&pic, 170, 75), RING_COLOUR);
    let double = OverlayStyle {
        scale: 2.0,
        ..Default::default()
    };
    let pic = draw(&img, &result, &double);
    assert_eq!(pic.dimensions(), (800, 600));
    // Neighbouring skeleton pixels are joined: no gaps at twice the size.
    for x in 330..480 {
        assert_eq!(px(&pic, x, 401), status_colour(Status::TooClose), "x={x}");
    }
}

#[test]
fn the_highlighted_object_is_framed() {
    let (img, result) = scene();
    let plain = draw(&img, &result, &OverlayStyle::default());
    let style = OverlayStyle {
        highlight: Some(1),
        ..Default::default()
    };
    let pic = draw(&img, &result, &style);
    // Object 1 spans x 150..=250 at y 200; its frame lies 3 px outside.
    assert_eq!(px(&pic, 200, 197), HIGHLIGHT_COLOUR);
    assert_eq!(px(&pic, 200, 203), HIGHLIGHT_COLOUR);
    assert_eq!(px(&plain, 200, 197).0, [40, 40, 40]);
    // And drawn thicker.
    assert_eq!(px(&pic, 200, 201), status_colour(Status::TooClose));
    assert_eq!(px(&plain, 200, 201).0, [40, 40, 40]);
    // Nothing else is framed.
    assert_eq!(px(&pic, 200, 147), plain[(200, 147)]);
}

#[test]
fn tracked_objects_are_labelled_and_highlighted_by_track() {
    let (img, mut result) = scene();
    let untracked = draw(&img, &result, &OverlayStyle::default());
    for (k, o) in result.objects.iter_mut().enumerate() {
        o.track_id = Some(40 + k as u64);
    }
    // Object 1 is track 41: highlighting that track frames it, as
    // highlighting its id does; another track frames nothing there.
    let by_id = draw(
        &img,
        &result,
        &OverlayStyle {
            highlight: Some(1),
            ..Default::default()
        },
    );
    let by_track = draw(
        &img,
        &result,
        &OverlayStyle {
            highlight_track: Some(41),
            ..Default::default()
        },
    );
    assert_eq!(by_track, by_id);
    assert_eq!(px(&by_track, 200, 197), HIGHLIGHT_COLOUR);
    let other = draw(
        &img,
        &result,
        &OverlayStyle {
            highlight_track: Some(1),
            ..Default::default()
        },
    );
    assert_ne!(px(&other, 200, 197), HIGHLIGHT_COLOUR);
    // The label above object 1 is now "T41", three glyphs wide instead
    // of one: status-coloured dots reach well beyond the single "1".
    let plain = draw(&img, &result, &OverlayStyle::default());
    let reach = |p: &RgbImage| {
        (185..200)
            .flat_map(|y| (120..180).map(move |x| (x, y)))
            .filter(|&(x, y)| p[(x, y)] == status_colour(Status::TooClose))
            .map(|(x, _)| x)
            .fold((u32::MAX, 0), |(lo, hi), x| (lo.min(x), hi.max(x)))
    };
    let (lo1, hi1) = reach(&untracked);
    let (lo, hi) = reach(&plain);
    assert!(hi - lo > 2 * (hi1 - lo1), "{lo}..{hi} vs {lo1}..{hi1}");
}

#[test]
fn labels_and_legend_can_be_switched_off() {
    let (img, result) = scene();
    let bare = OverlayStyle {
        legend: false,
        labels: false,
        ..Default::default()
    };
    let full = draw(&img, &result, &OverlayStyle::default());
    let pic = draw(&img, &result, &bare);
    // The legend sits top left, outside the ring.
    assert_eq!(px(&pic, 5, 5).0, [40, 40, 40]);
    assert_ne!(full[(5, 5)].0, [40, 40, 40]);
    let legend_has = |c: Rgb<u8>| (0..100).any(|y| (0..100).any(|x| full[(x, y)] == c));
    for s in Status::ALL {
        assert!(legend_has(status_colour(s)), "{s}");
    }
    // Object 1's id, "1", is drawn above its top-most skeleton pixel
    // (150, 200) in its status' colour.
    let label_area = |p: &RgbImage| {
        (185..200)
            .flat_map(|y| (140..160).map(move |x| (x, y)))
            .filter(|&(x, y)| p[(x, y)] == status_colour(Status::TooClose))
            .count()
    };
    assert!(label_area(&full) >= 7, "{}", label_area(&full));
    assert_eq!(label_area(&pic), 0);
}

#[test]
fn results_that_do_not_fit_the_image_are_clipped() {
    let (_, mut result) = scene();
    result
        .objects
        .push(object(9, Status::TooLong, vec![[5000, 5000], [0, 0]]));
    result.ring = Some(Ring {
        center_px: [-1e9, f64::NAN],
        inner_radius_px: f64::INFINITY,
    });
    let tiny = GrayImage::new(3, 2);
    let pic = draw(&tiny, &result, &OverlayStyle::default());
    assert_eq!(pic.dimensions(), (3, 2));
    let odd = OverlayStyle {
        scale: f64::NAN,
        ..Default::default()
    };
    assert_eq!(draw(&tiny, &result, &odd).dimensions(), (3, 2));
    let min = OverlayStyle {
        scale: 0.0,
        ..Default::default()
    };
    assert_eq!(draw(&tiny, &result, &min).dimensions(), (1, 1));
}

/// The scene with track ids, so that highlighting by track is drawn too.
fn tracked_scene() -> (GrayImage, AnalysisResult) {
    let (_, mut result) = scene();
    for (k, o) in result.objects.iter_mut().enumerate() {
        o.track_id = Some(40 + k as u64);
    }
    // A textured background, so that a shifted window would show.
    let img = GrayImage::from_fn(400, 300, |x, y| {
        image::Luma([((x * 7 + y * 13) % 251) as u8])
    });
    (img, result)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

    /// A window of the picture is the whole picture cropped, pixel for
    /// pixel, at any scale and crop: what the pictures' crops rely on.
    #[test]
    fn a_window_is_the_whole_picture_cropped(
        scale_64ths in 1u32..=256,
        x in 0u32..400,
        y in 0u32..300,
        w in 1u32..=400,
        h in 1u32..=300,
        highlight in proptest::option::of(0u32..4),
        by_track in proptest::bool::ANY,
    ) {
        let (img, result) = tracked_scene();
        let crop = [x, y, w.min(400 - x), h.min(300 - y)];
        let style = OverlayStyle {
            scale: f64::from(scale_64ths) / 64.0,
            highlight: highlight.filter(|_| !by_track),
            highlight_track: highlight.filter(|_| by_track).map(|h| 40 + u64::from(h)),
            ..OverlayStyle::default()
        };
        let window = PictureWindow::of_crop(img.dimensions(), style.scale, Some(crop));
        let whole = draw(&img, &result, &style);
        proptest::prop_assert!(window.x + window.width <= whole.width());
        proptest::prop_assert!(window.y + window.height <= whole.height());
        let expected = image::imageops::crop_imm(
            &whole, window.x, window.y, window.width, window.height,
        )
        .to_image();
        let part = draw_window(&img, &result, &style, window);
        proptest::prop_assert!(part == expected, "{:?} of {:?} at {}", window, whole.dimensions(), style.scale);
    }
}
