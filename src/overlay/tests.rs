//! The overlay drawn on a small scene: outlines coloured by status with
//! the fibre left visible, grasp points, ring, scale, highlighting, labels
//! clear of each other, legend, clipping.

use image::Rgb;

use super::style::SHADOW;
use super::*;
use crate::contract::{FibreObject, Grasp, Ring, Status, Timing, SCHEMA};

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
        width_reference: None,
    };
    (img, result)
}

fn px(pic: &RgbImage, x: u32, y: u32) -> Rgb<u8> {
    *pic.get_pixel(x, y)
}

const BACKGROUND: Rgb<u8> = Rgb([40, 40, 40]);

#[test]
fn objects_are_outlined_in_their_status_colour_and_the_fibre_left_visible() {
    let (img, result) = scene();
    let pic = draw(&img, &result, &OverlayStyle::default());
    assert_eq!(pic.dimensions(), (400, 300));
    // Fibres 3 px wide (area over length) at scale 1: the band lies 3 px
    // off the skeleton on either side, the skeleton's own pixels are left.
    // Away from the grasp points and the labels.
    for x in [160, 200, 245] {
        for (y, s) in [(150, Status::Graspable), (200, Status::TooClose)] {
            assert_eq!(px(&pic, x, y - 3), status_colour(s), "x={x} y={y}");
            assert_eq!(px(&pic, x, y + 3), status_colour(s), "x={x} y={y}");
            for on in y - 2..=y + 2 {
                assert_eq!(px(&pic, x, on), BACKGROUND, "x={x} y={on}");
            }
        }
    }
    // The diagonal, across it through (280, 90).
    assert_eq!(px(&pic, 280, 90), BACKGROUND);
    assert_eq!(px(&pic, 282, 88), status_colour(Status::Overlapping));
    assert_eq!(px(&pic, 278, 92), status_colour(Status::Overlapping));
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
    // The chord, 18 px off the arc's apex, and the arc outlined there.
    assert_eq!(px(&pic, 200, 248), GRASP_COLOUR);
    assert_eq!(px(&pic, 200, 227), status_colour(Status::Graspable));
    assert_eq!(px(&pic, 200, 230), BACKGROUND);
}

#[test]
fn the_axis_is_not_drawn_over_a_straight_fibre() {
    let (img, result) = scene();
    let pic = draw(&img, &result, &OverlayStyle::default());
    // Object 0's grasp points are (170, 150) and (230, 150), on its
    // skeleton: between their marks the fibre shows, and its outline.
    for x in 176..=224 {
        assert_eq!(px(&pic, x, 150), BACKGROUND, "x={x}");
        assert_eq!(px(&pic, x, 147), status_colour(Status::Graspable), "x={x}");
    }
}

/// Whether column `x` of `pic` shows an outline in `colour` round a
/// skeleton at row `centre` (picture coordinates): the colour within 6 rows
/// above and below, and not on the two rows next to the centre.
fn outlined_at(pic: &RgbImage, x: u32, centre: f64, colour: Rgb<u8>) -> bool {
    let (lo, hi) = (centre.floor() as u32, centre.ceil() as u32);
    let has = |ys: std::ops::RangeInclusive<u32>| ys.into_iter().any(|y| px(pic, x, y) == colour);
    has(lo - 6..=lo - 1)
        && has(hi + 1..=hi + 6)
        && px(pic, x, lo) != colour
        && px(pic, x, hi) != colour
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
    // Image rows 150 and 200 are picture rows 74.75 and 99.75.
    assert!(outlined_at(
        &pic,
        100,
        74.75,
        status_colour(Status::Graspable)
    ));
    assert!(outlined_at(
        &pic,
        100,
        99.75,
        status_colour(Status::TooClose)
    ));
    assert_eq!(px(&pic, 100, 100), BACKGROUND);
    assert_eq!(px(&pic, 170, 75), RING_COLOUR);
    let double = OverlayStyle {
        scale: 2.0,
        ..Default::default()
    };
    let pic = draw(&img, &result, &double);
    assert_eq!(pic.dimensions(), (800, 600));
    // Neighbouring skeleton pixels are joined: no gaps at twice the size.
    // Image row 200 is picture row 400.5; the fibre, 6 px wide, shows.
    for x in 330..480 {
        assert_eq!(px(&pic, x, 396), status_colour(Status::TooClose), "x={x}");
        assert_eq!(px(&pic, x, 405), status_colour(Status::TooClose), "x={x}");
        for y in 398..=403 {
            assert_eq!(px(&pic, x, y), BACKGROUND, "x={x} y={y}");
        }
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
    // Object 1 spans x 150..=250 at y 200; its frame lies outside its
    // outline, which is wider: 3 px instead of 1, 3 to 5 px off the skeleton.
    assert_eq!(px(&pic, 200, 193), HIGHLIGHT_COLOUR);
    assert_eq!(px(&pic, 200, 207), HIGHLIGHT_COLOUR);
    assert_eq!(px(&pic, 143, 200), HIGHLIGHT_COLOUR);
    assert_eq!(px(&plain, 200, 193), BACKGROUND);
    for y in [195, 196, 197, 203, 204, 205] {
        assert_eq!(px(&pic, 200, y), status_colour(Status::TooClose), "y={y}");
    }
    assert_eq!(px(&plain, 200, 195), BACKGROUND);
    assert_eq!(px(&plain, 200, 197), status_colour(Status::TooClose));
    // The fibre itself still shows.
    assert_eq!(px(&pic, 200, 200), BACKGROUND);
    // Nothing else is framed.
    assert_eq!(px(&pic, 200, 143), plain[(200, 143)]);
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
    assert_eq!(px(&by_track, 200, 193), HIGHLIGHT_COLOUR);
    let other = draw(
        &img,
        &result,
        &OverlayStyle {
            highlight_track: Some(1),
            ..Default::default()
        },
    );
    assert_ne!(px(&other, 200, 193), HIGHLIGHT_COLOUR);
    // The label above object 1 is now "T41", three glyphs wide instead
    // of one: status-coloured dots reach well beyond the single "1".
    let plain = draw(&img, &result, &OverlayStyle::default());
    let reach = |p: &RgbImage| {
        (175..196)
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
    // (150, 200), clear of its outline, in its status' colour.
    let label_area = |p: &RgbImage| {
        (175..196)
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
    #![proptest_config(crate::property_cases::config(48))]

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

/// The dark boxes of the labels in `pic`: the bounding boxes `(x0, y0, x1,
/// y1)` of its connected pieces of `SHADOW` (4-neighbours) that lie in no
/// other, largest first.
fn dark_boxes(pic: &RgbImage) -> Vec<(u32, u32, u32, u32)> {
    let (w, h) = pic.dimensions();
    let mut seen = vec![false; (w * h) as usize];
    let mut boxes = Vec::new();
    for start in 0..w * h {
        let (sx, sy) = (start % w, start / w);
        if seen[start as usize] || pic[(sx, sy)] != SHADOW {
            continue;
        }
        seen[start as usize] = true;
        let mut todo = vec![(sx, sy)];
        let mut b = (sx, sy, sx, sy);
        while let Some((x, y)) = todo.pop() {
            b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
            let around = [
                (x.wrapping_sub(1), y),
                (x + 1, y),
                (x, y.wrapping_sub(1)),
                (x, y + 1),
            ];
            for (nx, ny) in around {
                if nx < w && ny < h && !seen[(ny * w + nx) as usize] && pic[(nx, ny)] == SHADOW {
                    seen[(ny * w + nx) as usize] = true;
                    todo.push((nx, ny));
                }
            }
        }
        boxes.push(b);
    }
    // The holes of glyphs ("0", "6") are pieces of their own, inside a box.
    let within = |a: &(u32, u32, u32, u32), b: &(u32, u32, u32, u32)| {
        a != b && b.0 <= a.0 && a.2 <= b.2 && b.1 <= a.1 && a.3 <= b.3
    };
    let all = boxes.clone();
    boxes.retain(|a| !all.iter().any(|b| within(a, b)));
    boxes.sort_by_key(|b| std::cmp::Reverse((b.2 - b.0 + 1) * (b.3 - b.1 + 1)));
    boxes
}

fn intersect(a: (u32, u32, u32, u32), b: (u32, u32, u32, u32)) -> bool {
    a.0 <= b.2 && b.0 <= a.2 && a.1 <= b.3 && b.1 <= a.3
}

/// Tracked fibres side by side, `gap` px apart, all of one status.
fn neighbours(n: u32, gap: u32) -> (GrayImage, AnalysisResult) {
    let (img, mut result) = scene();
    result.ring = None;
    result.objects = (0..n)
        .map(|k| {
            // Their top-most pixels a pixel or two apart: labels centred
            // above them would be printed over each other.
            let mut o = object(
                k,
                Status::TooClose,
                horizontal(100 + k % 3, 200 + k, 150 + gap * k),
            );
            o.track_id = Some(6753 + u64::from(k));
            o
        })
        .collect();
    (img, result)
}

#[test]
fn labels_of_neighbouring_fibres_do_not_overlap() {
    let (img, result) = neighbours(3, 4);
    for scale in [1.0, 0.5, 2.0] {
        let style = OverlayStyle {
            scale,
            legend: false,
            ..Default::default()
        };
        let pic = draw(&img, &result, &style);
        let boxes = dark_boxes(&pic);
        // One box per label (touching boxes would make one piece), all of
        // one size ("T675n"), wider than high, each with its text in it.
        assert_eq!(boxes.len(), 3, "scale {scale}: {boxes:?}");
        let size = |b: &(u32, u32, u32, u32)| (b.2 - b.0 + 1, b.3 - b.1 + 1);
        assert!(
            boxes.iter().all(|b| size(b) == size(&boxes[0])),
            "{boxes:?}"
        );
        assert!(size(&boxes[0]).0 > 3 * size(&boxes[0]).1, "{boxes:?}");
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                assert!(!intersect(*a, *b), "scale {scale}: {a:?} and {b:?}");
            }
            let text = (a.1..=a.3)
                .flat_map(|y| (a.0..=a.2).map(move |x| (x, y)))
                .filter(|&(x, y)| pic[(x, y)] == status_colour(Status::TooClose))
                .count();
            assert!(text > 20, "scale {scale}: {a:?} holds {text} dots of text");
        }
    }
}

#[test]
fn crowded_labels_keep_apart_and_the_far_ones_have_a_leader_line() {
    let (img, result) = neighbours(8, 3);
    let bare = OverlayStyle {
        legend: false,
        labels: false,
        ..Default::default()
    };
    let style = OverlayStyle {
        labels: true,
        ..bare.clone()
    };
    let without = draw(&img, &result, &bare);
    let pic = draw(&img, &result, &style);
    let boxes = dark_boxes(&pic);
    assert_eq!(boxes.len(), 8, "{boxes:?}");
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            assert!(!intersect(*a, *b), "{a:?} and {b:?}");
        }
    }
    // Eight labels round fibres 3 px apart: some must go farther out, and
    // what the labels add outside their boxes is the leaders' lines.
    let inside = |x: u32, y: u32| boxes.iter().any(|b| intersect(*b, (x, y, x, y)));
    let leader: Vec<(u32, u32)> = pic
        .enumerate_pixels()
        .filter(|&(x, y, p)| *p != without[(x, y)] && !inside(x, y))
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(leader.len() >= 3, "{leader:?}");
    assert!(leader
        .iter()
        .all(|&(x, y)| pic[(x, y)] == status_colour(Status::TooClose)));
}

#[test]
fn the_fibre_stays_visible_along_its_centreline() {
    // Bright fibres 3 px wide (33 µm at 11 µm/px) on a dark plate, away
    // from the legend: straight, diagonal and curved, graspable or not.
    let mut img = GrayImage::from_pixel(700, 500, image::Luma([40]));
    let lines: Vec<Vec<[u32; 2]>> = vec![
        horizontal(300, 600, 150),
        (0..200).map(|i| [150 + i, 220 + i]).collect(),
        (0..=250)
            .map(|i| {
                let dy = ((f64::from(i) - 125.0) / 125.0).powi(2) * 60.0;
                [400 + i, (450.0 - dy).round() as u32]
            })
            .collect(),
    ];
    for line in &lines {
        for &[x, y] in line {
            for dy in -1..=1i32 {
                for dx in -1..=1i32 {
                    img.put_pixel(
                        (x as i32 + dx) as u32,
                        (y as i32 + dy) as u32,
                        image::Luma([200]),
                    );
                }
            }
        }
    }
    let (_, mut result) = scene();
    result.ring = None;
    result.objects = lines
        .iter()
        .enumerate()
        .map(|(k, line)| {
            let status = [Status::Graspable, Status::TooShort, Status::Graspable][k];
            let mut o = object(k as u32, status, line.clone());
            o.width_um = Some(33.0);
            o.track_id = Some(100 + k as u64);
            if status == Status::Graspable {
                let (b, e) = (line[line.len() / 6], line[line.len() * 5 / 6]);
                o.grasp = Some(Grasp {
                    points_px: [b, e].map(|p| [f64::from(p[0]), f64::from(p[1])]),
                    span_um: 2000.0,
                    axis_deg: 0.0,
                    points_stage_um: None,
                    table_rotation_deg: None,
                });
            }
            o
        })
        .collect();
    for scale in [0.5, 1.0, 2.0] {
        for highlight in [None, Some(0), Some(2)] {
            let style = OverlayStyle {
                scale,
                highlight,
                ..Default::default()
            };
            let pic = draw(&img, &result, &style);
            let (w, h) = pic.dimensions();
            let plate =
                canvas::background(&img, w, h, PictureWindow::whole(img.dimensions(), scale));
            for (obj, line) in result.objects.iter().zip(&lines) {
                let at = |p: &[u32; 2]| {
                    let c = |v: u32| ((f64::from(v) + 0.5) * scale - 0.5).round() as u32;
                    (c(p[0]), c(p[1]))
                };
                // The fibre is there to be seen in the picture's background...
                if scale >= 1.0 {
                    assert!(line.iter().all(|p| plate[at(p)].0[0] == 200));
                }
                // ...and the overlay leaves most of it so: the grasp marks
                // alone cover some.
                let kept = line.iter().filter(|p| pic[at(p)] == plate[at(p)]).count();
                let least = if obj.grasp.is_some() { 80 } else { 95 };
                assert!(
                    kept * 100 >= line.len() * least,
                    "scale {scale}, highlight {highlight:?}, object {}: {kept} of {} kept",
                    obj.id,
                    line.len()
                );
            }
        }
    }
}
