//! Properties of the analysis that must hold for every scene, not only for the
//! drawn examples: checked by proptest on random scenes.
//!
//! - Random small scenes (any size from 1×1, any parameters) never panic and
//!   always give a well-formed result.
//! - The statuses do not depend on the scene's orientation: the eight
//!   rotations by 90° and mirror images of a scene give the same statuses.
//! - A fibre drawn alone and straight is graspable, at the geometric grasp
//!   points: e_min in from each tip.
//! - A straight fibre cut by a dim stretch into a piece shorter than L_min
//!   and the rest is still one fibre, of its whole length, even where the
//!   rest is shorter than L_min too.
//! - Pruning never removes a branch longer than λ, nor disconnects a skeleton.
//! - Every object's skeleton lies inside its (closed) blob.

use fibregrasp::analysis::analyze;
use fibregrasp::analysis::label::{label, Connectivity};
use fibregrasp::analysis::params::{AnalysisParams, Polarity, Threshold};
use fibregrasp::analysis::prune::prune;
use fibregrasp::analysis::skeleton::{skeletonize, thin_padded};
use fibregrasp::contract::{fold_axis_deg, AnalysisResult, Status};
use fibregrasp::synth::draw::{arc, draw_fibre, draw_ring};
use image::{imageops, GrayImage, Luma};
use proptest::prelude::*;

const BACKGROUND: u8 = 12;

/// A deterministic ±3 grey-level texture, so scenes are not perfectly flat.
fn texture(img: &mut GrayImage, seed: u64) {
    for (x, y, p) in img.enumerate_pixels_mut() {
        let mut h = seed ^ ((x as u64) << 32 | y as u64);
        h = h.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 29;
        let d = (h % 7) as i16 - 3;
        p[0] = (p[0] as i16 + d).clamp(0, 255) as u8;
    }
}

/// The invariants every result must keep, whatever the image.
fn check_well_formed(img: &GrayImage, p: &AnalysisParams, r: &AnalysisResult) {
    let (w, h) = (img.width(), img.height());
    assert_eq!((r.width, r.height), (w, h));
    for (k, o) in r.objects.iter().enumerate() {
        assert_eq!(o.id as usize, k, "ids are indices");
        let [x0, y0, x1, y1] = o.bbox_px;
        assert!(
            x0 <= x1 && y0 <= y1 && x1 < w && y1 < h,
            "bbox {:?}",
            o.bbox_px
        );
        assert!(o.area_px >= 1);
        assert_eq!(
            o.status == Status::Graspable,
            o.grasp.is_some(),
            "grasp only when graspable: {o:?}"
        );
        if !o.status.is_single_fibre() {
            assert!(o.length_um.is_none() && o.grasp.is_none(), "{o:?}");
        }
        for q in &o.skeleton_px {
            assert!(
                q[0] < w && q[1] < h,
                "skeleton pixel {q:?} outside the image"
            );
        }
        let why = o.reason.as_ref().expect("every object says why");
        assert_eq!(why.rule.status(), o.status, "{why:?}");
        assert!(
            why.where_px.iter().flatten().all(|v| v.is_finite()),
            "{why:?}"
        );
        if let Some(g) = &o.grasp {
            for q in g.points_px {
                assert!(q[0].is_finite() && q[1].is_finite());
                assert!(q[0] > -1.0 && q[1] > -1.0 && q[0] < w as f64 && q[1] < h as f64);
            }
            assert!(g.axis_deg > -90.0 && g.axis_deg <= 90.0);
            let l_min = p.grasp_l_min_um;
            assert!(g.span_um >= l_min * 0.99, "span {} < l_min", g.span_um);
        }
    }
    let json = serde_json::to_string(r).expect("serialises");
    let back: AnalysisResult = serde_json::from_str(&json).expect("reads back");
    assert_eq!(back.objects.len(), r.objects.len());
}

/// Every skeleton pixel lies in the closed blob, hence within the closing
/// radius of a foreground pixel of the binarised image: at T, or at the
/// hysteresis level (`hysteresis_low` of the way from the background, the
/// histogram's mode, to T; one level lower for the analysis' sampled
/// histogram).
fn check_skeleton_inside(img: &GrayImage, p: &AnalysisParams, r: &AnalysisResult) {
    let t = match r.params["threshold"].as_u64() {
        Some(t) => t as u8,
        None => return,
    };
    let mut hist = [0u32; 256];
    for &v in img.as_raw() {
        hist[if p.polarity == Polarity::Dark {
            255 - v
        } else {
            v
        } as usize] += 1;
    }
    let mode = (0..256)
        .max_by_key(|&i| (hist[i], std::cmp::Reverse(i)))
        .unwrap() as f64;
    let low = mode + p.hysteresis_low * (t as f64 - mode);
    let t = (low.floor() - 1.0).clamp(0.0, t as f64) as u8;
    let fg = |x: i64, y: i64| -> bool {
        if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
            return false;
        }
        let v = img.get_pixel(x as u32, y as u32)[0];
        let v = if p.polarity == Polarity::Dark {
            255 - v
        } else {
            v
        };
        v >= t
    };
    let reach = p.to_pixels().closing_radius as i64 + 1;
    for o in &r.objects {
        for q in &o.skeleton_px {
            let (x, y) = (q[0] as i64, q[1] as i64);
            let [x0, y0, x1, y1] = o.bbox_px.map(|v| v as i64);
            assert!(
                x >= x0 - reach && x <= x1 + reach && y >= y0 - reach && y <= y1 + reach,
                "skeleton pixel {q:?} outside the blob's box {:?}",
                o.bbox_px
            );
            let near = (-reach..=reach).any(|dy| (-reach..=reach).any(|dx| fg(x + dx, y + dy)));
            assert!(near, "skeleton pixel {q:?} is not in the blob");
        }
    }
}

/// A fibre of a random scene: any polyline, possibly leaving the image.
#[derive(Debug, Clone)]
struct Stroke {
    points: Vec<(f64, f64)>,
    width: f64,
    value: u8,
}

fn stroke(w: u32, h: u32) -> impl Strategy<Value = Stroke> {
    let (fw, fh) = (w as f64, h as f64);
    (
        prop::collection::vec((-10.0..fw + 10.0, -10.0..fh + 10.0), 2..6),
        0.5f64..8.0,
        1u8..=255,
    )
        .prop_map(|(points, width, value)| Stroke {
            points,
            width,
            value,
        })
}

#[derive(Debug, Clone)]
struct RandomScene {
    width: u32,
    height: u32,
    strokes: Vec<Stroke>,
    ring: Option<(f64, f64, f64)>,
    seed: u64,
    threshold: Option<u8>,
    dark: bool,
    detect_ring: bool,
    um_per_px: f64,
}

fn random_scene() -> impl Strategy<Value = RandomScene> {
    (1u32..=240, 1u32..=240).prop_flat_map(|(w, h)| {
        (
            prop::collection::vec(stroke(w, h), 0..7),
            prop::option::weighted(0.2, (0.0..w as f64, 0.0..h as f64, 20.0f64..200.0)),
            any::<u64>(),
            prop::option::of(1u8..=255),
            any::<bool>(),
            any::<bool>(),
            prop::sample::select(vec![5.5, 11.0, 22.0]),
        )
            .prop_map(
                move |(strokes, ring, seed, threshold, dark, detect_ring, um_per_px)| RandomScene {
                    width: w,
                    height: h,
                    strokes,
                    ring,
                    seed,
                    threshold,
                    dark,
                    detect_ring,
                    um_per_px,
                },
            )
    })
}

impl RandomScene {
    fn image(&self) -> GrayImage {
        let mut img = GrayImage::from_pixel(self.width, self.height, Luma([BACKGROUND]));
        if let Some((cx, cy, r)) = self.ring {
            draw_ring(&mut img, [cx, cy], r, r + 15.0, 220);
        }
        for s in &self.strokes {
            let pts: Vec<[f64; 2]> = s.points.iter().map(|&(x, y)| [x, y]).collect();
            draw_fibre(&mut img, &pts, s.width, s.value);
        }
        texture(&mut img, self.seed);
        if self.dark {
            imageops::invert(&mut img);
        }
        img
    }

    fn params(&self) -> AnalysisParams {
        AnalysisParams {
            threshold: self.threshold.map_or(Threshold::Auto, Threshold::Fixed),
            polarity: if self.dark {
                Polarity::Dark
            } else {
                Polarity::Bright
            },
            ring: self.detect_ring,
            um_per_px: self.um_per_px,
            ..AnalysisParams::default()
        }
    }
}

proptest! {
    #![proptest_config(crate::property_cases::config(160))]

    #[test]
    fn random_small_scenes_give_well_formed_results(scene in random_scene()) {
        let img = scene.image();
        let p = scene.params();
        prop_assert!(p.validate().is_ok());
        let r = analyze(&img, &p);
        check_well_formed(&img, &p, &r);
        check_skeleton_inside(&img, &p, &r);
    }
}

/// One cell of an orientation test scene: something whose status is clear,
/// drawn around the cell's centre.
#[derive(Debug, Clone)]
enum Thing {
    Empty,
    /// A single, gently bent fibre of a length well away from the
    /// too_short boundary (l_min + 2·e_min = 159 px at 11 µm/px).
    Single {
        angle: f64,
        bend: f64,
        len: f64,
        width: f64,
        value: u8,
    },
    /// Two parallel fibres 20 px apart (d_min is 45 px): too close.
    Pair {
        angle: f64,
        len: f64,
        width: f64,
    },
    /// Two fibres crossing: overlapping.
    Cross {
        angle: f64,
        turn: f64,
        len: f64,
    },
    /// A hairpin: long enough, but no section straight enough.
    Hairpin {
        angle: f64,
    },
}

const CELL: f64 = 280.0;

fn thing() -> impl Strategy<Value = Thing> {
    let angle = 0.0f64..180.0;
    prop_oneof![
        1 => Just(Thing::Empty),
        4 => (angle.clone(), -15.0f64..15.0, prop_oneof![100.0f64..140.0, 178.0f64..215.0],
              2.5f64..5.0, 120u8..=250)
            .prop_map(|(angle, bend, len, width, value)| Thing::Single { angle, bend, len, width, value }),
        1 => (angle.clone(), 178.0f64..200.0, 2.5f64..5.0)
            .prop_map(|(angle, len, width)| Thing::Pair { angle, len, width }),
        1 => (angle.clone(), 35.0f64..90.0, 120.0f64..200.0)
            .prop_map(|(angle, turn, len)| Thing::Cross { angle, turn, len }),
        1 => angle.prop_map(|angle| Thing::Hairpin { angle }),
    ]
}

/// A straight or bent fibre of length `len` centred on `c`.
fn centred(c: [f64; 2], angle: f64, bend: f64, len: f64) -> Vec<[f64; 2]> {
    let pts = arc([0.0, 0.0], angle - bend / 2.0, bend, len);
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
    pts.iter()
        .map(|p| [p[0] - mx + c[0], p[1] - my + c[1]])
        .collect()
}

fn draw_thing(img: &mut GrayImage, c: [f64; 2], t: &Thing) {
    match *t {
        Thing::Empty => {}
        Thing::Single {
            angle,
            bend,
            len,
            width,
            value,
        } => draw_fibre(img, &centred(c, angle, bend, len), width, value),
        Thing::Pair { angle, len, width } => {
            let a = angle.to_radians();
            let n = [-a.sin() * 10.0, a.cos() * 10.0];
            for s in [-1.0, 1.0] {
                let cc = [c[0] + s * n[0], c[1] + s * n[1]];
                draw_fibre(img, &centred(cc, angle, 0.0, len), width, 200);
            }
        }
        Thing::Cross { angle, turn, len } => {
            draw_fibre(img, &centred(c, angle, 0.0, len), 4.0, 200);
            draw_fibre(img, &centred(c, angle + turn, 0.0, len * 0.8), 4.0, 200);
        }
        Thing::Hairpin { angle } => draw_fibre(img, &centred(c, angle, 300.0, 300.0), 4.0, 200),
    }
}

fn sorted_statuses(r: &AnalysisResult) -> Vec<Status> {
    let mut s: Vec<Status> = r.objects.iter().map(|o| o.status).collect();
    s.sort();
    s
}

/// The eight symmetries of the square: rotations by 0°, 90°, 180°, 270°,
/// each with and without a mirror.
fn symmetries(img: &GrayImage) -> Vec<(&'static str, GrayImage)> {
    let mirrored = imageops::flip_horizontal(img);
    vec![
        ("identity", img.clone()),
        ("rotate90", imageops::rotate90(img)),
        ("rotate180", imageops::rotate180(img)),
        ("rotate270", imageops::rotate270(img)),
        ("mirror", mirrored.clone()),
        ("mirror+rotate90", imageops::rotate90(&mirrored)),
        ("mirror+rotate180", imageops::rotate180(&mirrored)),
        ("mirror+rotate270", imageops::rotate270(&mirrored)),
    ]
}

proptest! {
    #![proptest_config(crate::property_cases::config(24))]

    #[test]
    fn statuses_do_not_depend_on_orientation(
        things in prop::collection::vec(thing(), 4),
        seed in any::<u64>(),
        tall in any::<bool>(),
    ) {
        // Four cells 280 px wide, things kept 30 px inside theirs, so
        // neighbours are more than d_min (45 px) apart.
        let (cols, rows) = if tall { (1u32, 4u32) } else { (2, 2) };
        let mut img = GrayImage::from_pixel(cols * CELL as u32, rows * CELL as u32, Luma([BACKGROUND]));
        for (k, t) in things.iter().enumerate() {
            let (cx, cy) = ((k as u32 % cols) as f64, (k as u32 / cols) as f64);
            draw_thing(&mut img, [(cx + 0.5) * CELL, (cy + 0.5) * CELL], t);
        }
        texture(&mut img, seed);
        let p = AnalysisParams { ring: false, ..AnalysisParams::default() };
        let want = sorted_statuses(&analyze(&img, &p));
        for (name, view) in symmetries(&img).into_iter().skip(1) {
            let got = sorted_statuses(&analyze(&view, &p));
            prop_assert_eq!(&got, &want, "{} changes the statuses", name);
        }
    }
}

/// A fibre drawn alone and straight (width in px) is graspable, at the
/// geometric grasp points: e_min in from each tip, the longest span.
fn check_lone_straight_fibre(
    angle: f64,
    len: f64,
    width: f64,
    value: u8,
    offset: (f64, f64),
    seed: u64,
) -> Result<(), TestCaseError> {
    let p = AnalysisParams::default();
    let px = p.to_pixels();
    let mut img = GrayImage::from_pixel(480, 480, Luma([BACKGROUND]));
    let pts = centred([240.0 + offset.0, 240.0 + offset.1], angle, 0.0, len);
    draw_fibre(&mut img, &pts, width, value);
    texture(&mut img, seed);
    let r = analyze(&img, &p);
    prop_assert_eq!(sorted_statuses(&r), vec![Status::Graspable]);
    let g = r.objects[0].grasp.as_ref().unwrap();
    // The geometric answer: e_min in from each tip, the longest span.
    let (a, b) = (pts[0], pts[pts.len() - 1]);
    let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    let want = [
        [a[0] + u[0] * px.e_min, a[1] + u[1] * px.e_min],
        [b[0] - u[0] * px.e_min, b[1] - u[1] * px.e_min],
    ];
    let d = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
    let got = g.points_px;
    let err = (d(got[0], want[0]).max(d(got[1], want[1])))
        .min(d(got[0], want[1]).max(d(got[1], want[0])));
    prop_assert!(
        err < 2.0,
        "grasp points {:?}, expected {:?} (error {:.2} px)",
        got,
        want,
        err
    );
    let span_px = g.span_um / p.um_per_px;
    prop_assert!(
        (span_px - (len - 2.0 * px.e_min)).abs() < 2.5,
        "span {} px",
        span_px
    );
    let axis_err = (g.axis_deg - fold_axis_deg(angle)).abs();
    prop_assert!(
        axis_err.min(180.0 - axis_err) < 1.0,
        "axis {} vs {}",
        g.axis_deg,
        angle
    );
    Ok(())
}

proptest! {
    #![proptest_config(crate::property_cases::config(96))]

    #[test]
    fn a_lone_straight_fibre_is_graspable_e_min_from_its_tips(
        angle in 0.0f64..180.0,
        len in 175.0f64..330.0,
        // Up to `fibre_width_max_ratio` × `fibre_width_um` (80.5 µm) for a
        // fibre alone in its frame: anything wider is two fibres.
        width in 4.5f64..7.2,
        value in 110u8..=250,
        offset in (-40.0f64..40.0, -40.0f64..40.0),
        seed in any::<u64>(),
    ) {
        check_lone_straight_fibre(angle, len, width, value, offset, seed)?;
    }

    /// The same for fibres 2.5-4.5 px wide (27-50 µm, most of the paper's).
    /// Their distance-transform width near a pixel axis alternates between
    /// n and n + 2 px, which the double-width test once took for two fibres
    /// side by side; the half-maximum width does not (the shrunk case is
    /// kept in tests/proptest-regressions/analysis/properties.txt).
    #[test]
    fn a_lone_thin_straight_fibre_is_graspable_e_min_from_its_tips(
        angle in 0.0f64..180.0,
        len in 175.0f64..330.0,
        width in 2.5f64..4.5,
        value in 110u8..=250,
        offset in (-40.0f64..40.0, -40.0f64..40.0),
        seed in any::<u64>(),
    ) {
        check_lone_straight_fibre(angle, len, width, value, offset, seed)?;
    }
}

/// A branch of a test skeleton, leaving the main line.
#[derive(Debug, Clone, Copy)]
enum Direction {
    Up,
    Down,
    UpRight,
    DownRight,
}

/// A straight fibre `len` px long, dim (below T, above the bridging level)
/// over `gap` px beginning `at` px from one end: one object of the whole
/// length, graspable when long enough and alone. (Two pieces each of L_min
/// or more stay two objects, as in the paper: each is the other's
/// neighbour, too close.)
fn check_dim_cut_fibre(
    angle: f64,
    len: f64,
    at: f64,
    gap: f64,
    dim: u8,
    seed: u64,
) -> Result<(), TestCaseError> {
    let p = AnalysisParams::default();
    let px = p.to_pixels();
    let mut img = GrayImage::from_pixel(480, 480, Luma([BACKGROUND]));
    let pts = centred([240.0, 240.0], angle, 0.0, len);
    let (a, b) = (pts[0], pts[pts.len() - 1]);
    let point = |s: f64| {
        [
            a[0] + (b[0] - a[0]) * s / len,
            a[1] + (b[1] - a[1]) * s / len,
        ]
    };
    let (c0, c1) = (at, at + gap);
    draw_fibre(&mut img, &[point(0.0), point(c0)], 4.0, 190);
    draw_fibre(&mut img, &[point(c0), point(c1)], 3.0, dim);
    draw_fibre(&mut img, &[point(c1), point(len)], 4.0, 190);
    texture(&mut img, seed);
    let r = analyze(&img, &p);
    prop_assert_eq!(r.objects.len(), 1, "{:?}", r.objects);
    let o = &r.objects[0];
    let length = o.length_um.unwrap_or(0.0) / p.um_per_px;
    prop_assert!(
        (length - len).abs() < 2.5,
        "length {} px of {}: {:?} {:?}",
        length,
        len,
        o.status,
        o.reason
    );
    let needed = px.grasp_l_min + 2.0 * px.e_min;
    if len > needed + 5.0 {
        prop_assert_eq!(o.status, Status::Graspable);
    } else if len < needed - 5.0 {
        prop_assert_eq!(o.status, Status::TooShort);
    }
    Ok(())
}

proptest! {
    #![proptest_config(crate::property_cases::config(128))]

    /// A piece of 30-85 px (below L_min, 91 px) on one side of the
    /// stretch; the rest, 30-180 px, is often below L_min too, when both
    /// pieces were trash before bridging.
    #[test]
    fn a_fibre_cut_by_a_dim_stretch_is_one_fibre_of_its_whole_length(
        angle in 0.0f64..180.0,
        len in 100.0f64..220.0,
        short in 30.0f64..85.0,
        gap in 6.0f64..20.0,
        dim in 36u8..=52,
        from_start in any::<bool>(),
        seed in any::<u64>(),
    ) {
        prop_assume!(len - short - gap >= 30.0);
        let at = if from_start { short } else { len - short - gap };
        check_dim_cut_fibre(angle, len, at, gap, dim, seed)?;
    }
}

proptest! {
    #![proptest_config(crate::property_cases::config(512))]

    #[test]
    fn pruning_never_removes_a_branch_longer_than_lambda(
        branches in prop::collection::vec(
            prop::option::of((
                prop_oneof![Just(Direction::Up), Just(Direction::Down),
                            Just(Direction::UpRight), Just(Direction::DownRight)],
                1usize..=24,
            )),
            1..6,
        ),
        lambda in 2.0f64..16.0,
    ) {
        // A horizontal main line with branches 30 px apart (diagonals lean
        // right, so branches never meet), in a buffer with a one-pixel pad.
        let slots = branches.len();
        let (w, h) = (30 * slots + 60, 60usize);
        let y0 = 30usize;
        let mut buf = vec![0u8; w * h];
        for x in 2..w - 2 {
            buf[y0 * w + x] = 1;
        }
        let mut ends = Vec::new();
        for (k, b) in branches.iter().enumerate() {
            let Some((dir, n)) = *b else { continue };
            let x0 = 30 + 30 * k;
            let (dx, dy, step): (isize, isize, f64) = match dir {
                Direction::Up => (0, -1, 1.0),
                Direction::Down => (0, 1, 1.0),
                Direction::UpRight => (1, -1, std::f64::consts::SQRT_2),
                Direction::DownRight => (1, 1, std::f64::consts::SQRT_2),
            };
            let mut end = 0;
            for i in 1..=n as isize {
                let (x, y) = ((x0 as isize + dx * i) as usize, (y0 as isize + dy * i) as usize);
                end = y * w + x;
                buf[end] = 1;
            }
            ends.push((end, n as f64 * step, dir, n));
        }
        // Thinned first, as the analysis does: pruning works on skeletons.
        // (Thinning never removes an end point, so every branch keeps its end.)
        thin_padded(&mut buf, w, h);
        for &(end, .., n) in &ends {
            prop_assert!(n == 1 || buf[end] == 1);
        }
        let before = buf.clone();
        prune(&mut buf, w, h, lambda);
        // Nothing appears.
        for i in 0..buf.len() {
            prop_assert!(buf[i] == 0 || before[i] != 0, "pixel {} appeared", i);
        }
        // The main line's ends stay (they are 28 px or more from any branch).
        prop_assert_eq!(buf[y0 * w + 2], 1);
        prop_assert_eq!(buf[y0 * w + w - 3], 1);
        for &(end, length, dir, n) in &ends {
            if n == 1 {
                continue; // a one-pixel bump is no branch: thinning removed it
            }
            // One step of slack: the branch's first pixel touches the main
            // line's and counts as the branch point.
            let slack = if matches!(dir, Direction::Up | Direction::Down) { 1.0 } else { std::f64::consts::SQRT_2 };
            if length > lambda + slack {
                prop_assert_eq!(buf[end], 1, "{:?} branch of {} px ({:.1} > λ = {:.1}) removed", dir, n, length, lambda);
            }
            if length < lambda {
                prop_assert_eq!(buf[end], 0, "{:?} spur of {} px ({:.1} < λ = {:.1}) kept", dir, n, length, lambda);
            }
        }
        // Pruning never disconnects.
        let to_img = |b: &[u8]| GrayImage::from_fn(w as u32, h as u32, |x, y| Luma([b[y as usize * w + x as usize] * 255]));
        prop_assert_eq!(label(&to_img(&buf), Connectivity::Eight).blobs.len(), 1);
    }

    #[test]
    fn pruning_a_thinned_blob_keeps_its_components(
        strokes in prop::collection::vec(stroke(90, 90), 1..5),
        lambda in 2.0f64..20.0,
    ) {
        let mut img = GrayImage::new(90, 90);
        for s in &strokes {
            let pts: Vec<[f64; 2]> = s.points.iter().map(|&(x, y)| [x, y]).collect();
            draw_fibre(&mut img, &pts, s.width.max(1.5), 255);
        }
        let mask = GrayImage::from_fn(90, 90, |x, y| Luma([if img.get_pixel(x, y)[0] >= 128 { 255 } else { 0 }]));
        let skel = skeletonize(&mask);
        for (x, y, v) in skel.enumerate_pixels() {
            prop_assert!(v[0] == 0 || mask.get_pixel(x, y)[0] != 0, "skeleton outside the blob at ({}, {})", x, y);
        }
        let (w, h) = (92usize, 92usize);
        let mut buf = vec![0u8; w * h];
        for (x, y, v) in skel.enumerate_pixels() {
            buf[(y as usize + 1) * w + x as usize + 1] = (v[0] != 0) as u8;
        }
        prune(&mut buf, w, h, lambda);
        let pruned = GrayImage::from_fn(w as u32, h as u32, |x, y| Luma([buf[y as usize * w + x as usize] * 255]));
        prop_assert_eq!(
            label(&pruned, Connectivity::Eight).blobs.len(),
            label(&mask, Connectivity::Eight).blobs.len(),
            "pruning changed the number of skeletons"
        );
    }
}

/// A case the property above found: the hysteresis grows the short piece
/// (81 px at T) through most of the 12 px dim stretch to 93 px, past L_min
/// (91 px), leaving a hair's gap to the long piece. It is still the long
/// piece's tip: a piece is judged by its extent at T, so the fibre is one
/// object of its whole length, not two `too_close` ones.
#[test]
fn a_short_piece_the_hysteresis_grows_past_l_min_is_still_a_tip() {
    let (angle, len, short, gap) = (
        130.755626848944,
        218.61443474027692,
        80.94277209331032,
        12.399118280636658,
    );
    check_dim_cut_fibre(angle, len, short, gap, 40, 6861404855005038553).unwrap();
}

/// Issue 34's case: a fibre 163.5 px long cut 49.7 px from one end by a
/// dim stretch of 17.7 px at grey 36 (the bottom of the property's range).
/// What the hysteresis kept of the stretch beside the long piece was
/// counted as trash next to it (`too_close`, 189 µm from the skeleton to
/// trash), and the short piece was lost with it.
#[test]
fn the_remains_of_a_dim_stretch_beside_its_own_fibre_are_no_neighbour() {
    let (angle, len, short, gap, dim, seed) = (20.07, 163.5, 49.7, 17.7, 36, 937259521139055424);
    for from_start in [true, false] {
        let at = if from_start { short } else { len - short - gap };
        if let Err(e) = check_dim_cut_fibre(angle, len, at, gap, dim, seed) {
            panic!("from_start = {from_start}: {e}");
        }
    }
}

/// The case `make explore` found (issue 34): a fibre 183.9 px long cut
/// 82.3 px from one end by a dim stretch of 17 px at grey 47. The
/// hysteresis grew the 82 px piece past L_min, an object of its own; the
/// 85 px piece was joined to it as one fibre, and the 82 px piece stayed
/// beside it, `too_close` to its own fibre. It is now part of that fibre.
#[test]
fn a_piece_the_hysteresis_grew_past_l_min_is_part_of_the_fibre_rescued_through_it() {
    check_dim_cut_fibre(
        178.59712396823977,
        183.87946213036093,
        183.87946213036093 - 84.62269158302611 - 16.957507434336208,
        16.957507434336208,
        47,
        288078572141857687,
    )
    .unwrap();
}

/// The case `make explore` found with seeds 2 and 3 (issue 34): a fibre
/// 100.6 px long cut 41 px from one end by a dim stretch of 12.2 px at
/// grey 36, the hysteresis level exactly, into two pieces each below
/// L_min: they must be joined into one fibre of the whole length.
#[test]
fn two_pieces_cut_by_a_stretch_at_the_hysteresis_level_are_one_fibre() {
    let (angle, len, short, gap, dim, seed) =
        (135.93, 100.58, 41.00, 12.19, 36, 759346959360134479);
    if let Err(e) = check_dim_cut_fibre(angle, len, short, gap, dim, seed) {
        panic!("{e}");
    }
}
