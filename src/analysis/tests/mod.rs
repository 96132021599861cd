//! Whole-pipeline tests on drawn scenes whose right answer is known; [`why`]:
//! every object says why, one drawn scene per rule code.

use image::GrayImage;

use super::image_passes::sampled_histogram_on;
use super::polyline::Polyline;
use super::*;
use crate::analysis::params::{AnalysisParams, Polarity};
use crate::contract::{FibreObject, Rule, Status};
use crate::geom;
use crate::synth::draw::{arc, draw_fibre, draw_ring};

const UM: f64 = 11.0;

fn params() -> AnalysisParams {
    AnalysisParams::default()
}

fn dark(w: u32, h: u32) -> GrayImage {
    GrayImage::from_pixel(w, h, image::Luma([12]))
}

fn near(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    geom::dist(a, b) <= tol
}

/// The point `t` px along, and `off` px to the left of, the straight line
/// from (100.3, 150.2) at 12° that the cut and pair tests draw on.
fn along(t: f64, off: f64) -> [f64; 2] {
    let (start, dir) = ([100.3, 150.2], 12f64.to_radians());
    let (c, s) = (dir.cos(), dir.sin());
    [start[0] + t * c - off * s, start[1] + t * s + off * c]
}

fn statuses(r: &AnalysisResult) -> Vec<Status> {
    r.objects.iter().map(|o| o.status).collect()
}

#[test]
fn degenerate_images_give_valid_empty_documents() {
    let p = params();
    let cases = [
        GrayImage::new(0, 0),
        GrayImage::new(1, 1),
        GrayImage::from_pixel(1, 1, image::Luma([255])),
        GrayImage::new(300, 200),
        GrayImage::from_pixel(300, 200, image::Luma([255])),
        GrayImage::from_pixel(900, 900, image::Luma([255])),
        GrayImage::from_fn(200, 100, |x, y| {
            image::Luma([((x * 7 + y * 13) % 256) as u8])
        }),
    ];
    for img in &cases {
        for threshold in [
            crate::analysis::params::Threshold::Fixed(60),
            crate::analysis::params::Threshold::Auto,
        ] {
            let mut p = p.clone();
            p.threshold = threshold;
            let r = analyze(img, &p);
            assert_eq!((r.width, r.height), (img.width(), img.height()));
            assert!(r.objects.is_empty(), "{:?}", statuses(&r));
            let json = serde_json::to_string(&r).unwrap();
            let back: AnalysisResult = serde_json::from_str(&json).unwrap();
            assert_eq!(back.schema, SCHEMA);
        }
    }
}

#[test]
fn trash_only_image_has_no_objects() {
    let mut img = dark(400, 300);
    // Specks and a short fibre fragment below L_min (1 mm = 91 px).
    for i in 0..30 {
        let (x, y) = (20 + (i * 37) % 350, 20 + (i * 53) % 250);
        draw_fibre(
            &mut img,
            &[[x as f64, y as f64], [x as f64 + 3.0, y as f64 + 1.0]],
            3.0,
            200,
        );
    }
    draw_fibre(&mut img, &arc([100.0, 150.0], 20.0, 0.0, 80.0), 4.0, 200);
    let r = analyze(&img, &params());
    assert!(r.objects.is_empty(), "{:?}", r.objects);
    assert!(r.ring.is_none());
}

#[test]
fn lone_straight_fibre_is_graspable_e_min_from_its_tips() {
    let p = params();
    let px = p.to_pixels();
    for (angle, width) in [
        (0.0, 4.0),
        (17.0, 3.0),
        (45.0, 5.0),
        (72.5, 2.5),
        (90.0, 3.5),
    ] {
        let len = 2200.0 / UM; // 200 px
        let mut img = dark(500, 500);
        let a = f64::to_radians(angle);
        let start = [
            250.0 - len / 2.0 * a.cos() + 0.3,
            250.0 - len / 2.0 * a.sin() + 0.2,
        ];
        let pts = arc(start, angle, 0.0, len);
        draw_fibre(&mut img, &pts, width, 200);
        let r = analyze(&img, &p);
        assert_eq!(statuses(&r), vec![Status::Graspable], "angle {angle}");
        let o = &r.objects[0];
        let length = o.length_um.unwrap() / UM;
        assert!(
            (length / len - 1.0).abs() < 0.01,
            "angle {angle}: length {length} vs {len}"
        );
        assert!(o.curl.unwrap().abs() < 0.01, "curl {}", o.curl.unwrap());
        let wd = o.width_um.unwrap() / UM;
        assert!((wd - width).abs() <= 1.0, "width {wd} vs {width}");
        // The oracle on the true centreline.
        let truth = Polyline::new(pts.clone());
        let grasp::GraspSearch::Found(g) = grasp::search(&truth, &GraspRules::from_params(&px))
        else {
            panic!()
        };
        let got = o.grasp.as_ref().unwrap().points_px;
        let (d1, d2) = (
            geom::dist(got[0], g.points[0]).min(geom::dist(got[0], g.points[1])),
            geom::dist(got[1], g.points[0]).min(geom::dist(got[1], g.points[1])),
        );
        assert!(
            d1 < 1.5 && d2 < 1.5,
            "angle {angle}: {got:?} vs {:?}",
            g.points
        );
        // Skeleton ordered from its first end in scan order, one step at a time.
        let s = &o.skeleton_px;
        assert!(s
            .windows(2)
            .all(|w| w[0][0].abs_diff(w[1][0]) <= 1 && w[0][1].abs_diff(w[1][1]) <= 1));
        assert!((s[0][1], s[0][0]) <= (s[s.len() - 1][1], s[s.len() - 1][0]));
    }
}

#[test]
fn a_tip_cut_off_by_a_dim_stretch_is_still_the_fibres() {
    // A straight fibre 200 px long, dim (below T = 60, well above the
    // background of 12) from 150 to 165 px: the last 35 px are a separate
    // blob too small to be an object, 15 px from the rest.
    let p = params();
    let len = 200.0;
    let at = |s: f64| along(s, 0.0);
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[at(0.0), at(150.0)], 4.0, 200);
    draw_fibre(&mut img, &[at(150.0), at(165.0)], 3.0, 40);
    draw_fibre(&mut img, &[at(165.0), at(len)], 4.0, 200);
    let r = analyze(&img, &p);
    assert_eq!(statuses(&r), vec![Status::Graspable], "{:?}", r.objects);
    let o = &r.objects[0];
    let length = o.length_um.unwrap() / UM;
    assert!((length - len).abs() < 2.0, "length {length} vs {len}");
    let g = o.grasp.as_ref().unwrap().points_px;
    let e_min = p.e_min_um / UM;
    let want = [at(e_min), at(len - e_min)];
    assert!(
        (near(g[0], want[0], 2.0) && near(g[1], want[1], 2.0))
            || (near(g[0], want[1], 2.0) && near(g[1], want[0], 2.0)),
        "{g:?} vs {want:?}"
    );
    // Where the stretch is dark (the fibre really ends there), the piece
    // beyond it is a neighbour 15 px away: too close.
    let mut img = dark(400, 300);
    draw_fibre(&mut img, &[at(0.0), at(150.0)], 4.0, 200);
    draw_fibre(&mut img, &[at(165.0), at(len)], 4.0, 200);
    let r = analyze(&img, &p);
    assert_eq!(statuses(&r), vec![Status::TooClose], "{:?}", r.objects);
}

#[test]
fn a_pair_side_by_side_along_half_the_object_is_overlapping() {
    // A straight fibre 250 px long and 4 px wide; a second one, as wide,
    // lies beside it 1.8 px off its axis along its first half. The object's
    // median width falls between the pair's 5.8 px and the single 4 px, so
    // no stretch is 1.5 times the median: only the step shows the pair.
    let len = 250.0;
    let mut img = dark(500, 300);
    draw_fibre(&mut img, &[along(0.0, 0.0), along(len, 0.0)], 4.0, 200);
    draw_fibre(
        &mut img,
        &[along(0.0, 1.8), along(len / 2.0, 1.8)],
        4.0,
        200,
    );
    let r = analyze(&img, &params());
    assert_eq!(statuses(&r), vec![Status::Overlapping], "{:?}", r.objects);
    assert_eq!(r.objects[0].reason.as_ref().unwrap().rule, Rule::WidthStep);
    // Without the step test, one edge stepping out where the other goes
    // straight on still shows it; without either, nothing does.
    let no_step = AnalysisParams {
        double_width_step_um: 0.0,
        ..params()
    };
    let r = analyze(&img, &no_step);
    assert_eq!(statuses(&r), vec![Status::Overlapping], "{:?}", r.objects);
    assert_eq!(r.objects[0].reason.as_ref().unwrap().rule, Rule::EdgeStep);
    let neither = AnalysisParams {
        edge_step_sigmas: 0.0,
        ..no_step
    };
    let r = analyze(&img, &neither);
    assert_eq!(statuses(&r), vec![Status::Graspable], "{:?}", r.objects);
}

#[test]
fn a_fibre_cut_into_pieces_shorter_than_l_min_is_still_one_fibre() {
    // A straight fibre 120 px (1.32 mm) long, dim from 70 to 85 px: both
    // pieces (70 px and 35 px) are below L_min (1 mm = 90.9 px), together
    // the fibre is not. With bridging switched off, or with the
    // stretch dark, both pieces are trash, as in the paper.
    let p = params();
    let len = 120.0;
    let at = |s: f64| along(s, 0.0);
    let draw = |dim: u8| {
        let mut img = dark(400, 300);
        draw_fibre(&mut img, &[at(0.0), at(70.0)], 4.0, 200);
        draw_fibre(&mut img, &[at(70.0), at(85.0)], 3.0, dim);
        draw_fibre(&mut img, &[at(85.0), at(len)], 4.0, 200);
        img
    };
    let r = analyze(&draw(40), &p);
    assert_eq!(r.objects.len(), 1, "{:?}", r.objects);
    let o = &r.objects[0];
    assert_eq!(o.id, 0);
    let length = o.length_um.unwrap() / UM;
    assert!((length - len).abs() < 2.0, "length {length} vs {len}");
    // 1.32 mm is too short for the grasp (needs l_min + 2 e_min = 1.75 mm).
    assert_eq!(o.status, Status::TooShort);

    assert!(analyze(&draw(12), &p).objects.is_empty());
    let off = AnalysisParams {
        tip_bridge_um: 0.0,
        ..params()
    };
    assert!(analyze(&draw(40), &off).objects.is_empty());
}

#[test]
fn statuses_follow_the_contracts_precedence() {
    // The paper's tests, without the valley division (which parts 7 and 8:
    // see the end).
    let p = AnalysisParams {
        valley_depth: 0.0,
        ..params()
    };
    let mut img = dark(1200, 900);
    // 0: a lone straight fibre: graspable.
    draw_fibre(&mut img, &arc([60.0, 60.0], 5.0, 0.0, 220.0), 4.0, 200);
    // 1: a cross: overlapping.
    draw_fibre(&mut img, &arc([400.0, 100.0], 0.0, 0.0, 200.0), 4.0, 200);
    draw_fibre(&mut img, &arc([500.0, 40.0], 80.0, 0.0, 150.0), 4.0, 200);
    // 2: too long (> 4 mm = 364 px).
    draw_fibre(&mut img, &arc([750.0, 60.0], 10.0, 0.0, 400.0), 4.0, 200);
    // 3, 4: two parallel fibres 25 px apart: both too close (d_min = 45 px).
    draw_fibre(&mut img, &arc([60.0, 300.0], 0.0, 0.0, 220.0), 4.0, 200);
    draw_fibre(&mut img, &arc([60.0, 325.0], 0.0, 0.0, 220.0), 4.0, 200);
    // 5: too short for the search (< l_min + 2 e_min = 159 px) but > L_min.
    draw_fibre(&mut img, &arc([400.0, 400.0], 30.0, 0.0, 130.0), 4.0, 200);
    // 6: a hairpin: no grasp points.
    draw_fibre(&mut img, &arc([700.0, 400.0], 0.0, 300.0, 300.0), 4.0, 200);
    // 7: two fibres side by side along 60 px, diverging: overlapping.
    let a = vec![[60.0, 600.0], [200.0, 600.0], [300.0, 640.0]];
    let b = vec![[150.0, 604.5], [200.0, 604.5], [300.0, 570.0]];
    draw_fibre(&mut img, &a, 4.0, 200);
    draw_fibre(&mut img, &b, 4.0, 200);
    // 8: a pair touching along their whole length (double width, no branch).
    draw_fibre(&mut img, &arc([500.0, 700.0], 0.0, 0.0, 220.0), 4.0, 200);
    draw_fibre(&mut img, &arc([540.0, 704.0], 0.0, 0.0, 120.0), 4.0, 200);
    let r = analyze(&img, &p);
    let got: Vec<(Status, [u32; 2])> = r
        .objects
        .iter()
        .map(|o| (o.status, [o.bbox_px[0], o.bbox_px[1]]))
        .collect();
    use Status::*;
    let want = [
        Graspable,
        TooLong,
        Overlapping,
        TooClose,
        TooClose,
        TooShort,
        NoGraspPoints,
        Overlapping,
        Overlapping,
    ];
    let mut got_sorted: Vec<Status> = got.iter().map(|g| g.0).collect();
    got_sorted.sort();
    let mut want_sorted = want.to_vec();
    want_sorted.sort();
    assert_eq!(got_sorted, want_sorted, "{got:?}");
    // Step-1 order: by first pixel, top-most then left-most.
    let firsts: Vec<(u32, u32)> = r
        .objects
        .iter()
        .map(|o| {
            let s = o.skeleton_px.iter().map(|p| (p[1], p[0])).min().unwrap();
            s
        })
        .collect();
    assert_eq!(
        r.objects.iter().map(|o| o.id).collect::<Vec<_>>(),
        (0..r.objects.len() as u32).collect::<Vec<_>>()
    );
    let tops: Vec<u32> = r.objects.iter().map(|o| o.bbox_px[1]).collect();
    assert!(tops.windows(2).all(|w| w[0] <= w[1]), "{tops:?} {firsts:?}");
    // Fields per status.
    for o in &r.objects {
        assert!(!o.skeleton_px.is_empty());
        assert_eq!(o.length_um.is_some(), o.status.is_single_fibre(), "{o:?}");
        assert_eq!(o.clearance_um.is_some(), o.status.is_single_fibre());
        assert_eq!(o.grasp.is_some(), o.status == Graspable);
    }
    let close: Vec<f64> = r
        .objects
        .iter()
        .filter(|o| o.status == TooClose)
        .map(|o| o.clearance_um.unwrap() / UM)
        .collect();
    assert!(close.iter().all(|&c| (c - 25.0).abs() < 5.0), "{close:?}");
    assert!(r.timing_ms.stages.contains_key("skeleton"));

    // With the valley division (the default), the pairs 7 and 8 are two
    // fibres each, every one `too_close`; nothing else changes.
    let r = analyze(&img, &params());
    let mut got: Vec<Status> = r.objects.iter().map(|o| o.status).collect();
    got.sort();
    let mut want = want[..7].to_vec();
    want.extend([TooClose; 4]);
    want.sort();
    assert_eq!(got, want);
}

#[test]
fn ring_encloses_the_objects_and_takes_what_touches_it() {
    let p = params();
    let (w, h) = (1700u32, 1600u32);
    let mut img = dark(w, h);
    let c = [850.4, 800.7];
    let ri = 727.0;
    draw_ring(&mut img, c, ri, ri + 60.0, 180);
    // Inside, free.
    draw_fibre(&mut img, &arc([700.0, 700.0], 20.0, 10.0, 220.0), 4.0, 200);
    // Inside, touching the ring's inner border.
    draw_fibre(
        &mut img,
        &arc([c[0] - ri - 2.0, 800.0], 0.0, 0.0, 200.0),
        4.0,
        200,
    );
    // Outside the ring.
    draw_fibre(&mut img, &arc([20.0, 20.0], 45.0, 0.0, 200.0), 4.0, 200);
    let r = analyze(&img, &p);
    let ring = r.ring.expect("ring found");
    assert!(near(ring.center_px, c, 0.5), "{ring:?}");
    assert!((ring.inner_radius_px - ri).abs() < 0.7, "{ring:?}");
    assert_eq!(statuses(&r), vec![Status::Graspable]);
    // With ring detection off, the ring is a too-long object touching nothing
    // of the margin, and the outside fibre is an object too.
    let mut q = p.clone();
    q.ring = false;
    let r = analyze(&img, &q);
    assert!(r.ring.is_none());
    assert!(r.objects.len() >= 2);
}

#[test]
fn dark_polarity_inverts_first() {
    let mut p = params();
    let mut img = dark(500, 400);
    draw_fibre(&mut img, &arc([150.0, 200.0], 10.0, 20.0, 220.0), 4.0, 200);
    let bright = analyze(&img, &p);
    let inverted = threshold::invert(&img);
    p.polarity = Polarity::Dark;
    let r = analyze(&inverted, &p);
    assert_eq!(statuses(&r), statuses(&bright));
    assert_eq!(r.objects[0].grasp, bright.objects[0].grasp);
}

#[test]
fn automatic_threshold_finds_the_fibres() {
    let mut p = params();
    p.threshold = crate::analysis::params::Threshold::Auto;
    let mut img = GrayImage::from_fn(600, 500, |x, y| {
        image::Luma([10 + ((x * 31 + y * 17) % 7) as u8])
    });
    draw_fibre(&mut img, &arc([100.0, 100.0], 15.0, 0.0, 220.0), 4.0, 160);
    draw_fibre(&mut img, &arc([100.0, 300.0], -5.0, 30.0, 250.0), 4.0, 160);
    let r = analyze(&img, &p);
    assert_eq!(statuses(&r), vec![Status::Graspable, Status::Graspable]);
    let t = r.params["threshold"].as_u64().unwrap();
    assert!((17..=100).contains(&t), "threshold {t}");
    assert_eq!(r.params["threshold_method"], "noise");
}

/// A scene of assorted fibres for the rotation test.
fn rotation_scene() -> GrayImage {
    let mut img = dark(900, 700);
    let fibres: Vec<(Vec<[f64; 2]>, f64)> = vec![
        (arc([60.3, 80.1], 12.0, 25.0, 240.0), 4.0),
        (arc([420.7, 60.2], 95.0, -40.0, 260.0), 3.0),
        (arc([600.2, 300.6], 200.0, 15.0, 200.0), 5.0),
        (arc([100.5, 400.4], -30.0, 60.0, 230.0), 3.5),
        (arc([300.1, 600.3], -5.0, 5.0, 280.0), 4.5),
        (arc([650.9, 500.2], 60.0, 100.0, 210.0), 4.0),
        (arc([750.0, 100.0], 135.0, 0.0, 220.0), 2.5),
        (vec![[250.0, 300.0], [330.0, 310.0], [420.0, 380.0]], 4.0),
    ];
    for (pts, w) in &fibres {
        draw_fibre(&mut img, pts, *w, 210);
    }
    img
}

/// Maps a point of the image rotated by `k` quarter turns clockwise back to
/// the original image of size `w`×`h`.
fn map_back(p: [f64; 2], k: u32, w: f64, h: f64) -> [f64; 2] {
    match k % 4 {
        0 => p,
        // rotate90: (x, y) -> (h - 1 - y, x)
        1 => [p[1], h - 1.0 - p[0]],
        2 => [w - 1.0 - p[0], h - 1.0 - p[1]],
        _ => [w - 1.0 - p[1], p[0]],
    }
}

#[test]
fn rotating_the_image_keeps_statuses_and_grasp_points() {
    let p = params();
    let img = rotation_scene();
    let (w, h) = (img.width() as f64, img.height() as f64);
    let base = analyze(&img, &p);
    assert!(
        base.objects
            .iter()
            .filter(|o| o.status == Status::Graspable)
            .count()
            >= 5,
        "{:?}",
        statuses(&base)
    );
    let centre = |o: &FibreObject, k: u32| -> [f64; 2] {
        let n = o.skeleton_px.len() as f64;
        let (sx, sy) = o
            .skeleton_px
            .iter()
            .fold((0.0, 0.0), |a, q| (a.0 + q[0] as f64, a.1 + q[1] as f64));
        map_back([sx / n, sy / n], k, w, h)
    };
    for k in 1..4u32 {
        let rotated = match k {
            1 => image::imageops::rotate90(&img),
            2 => image::imageops::rotate180(&img),
            _ => image::imageops::rotate270(&img),
        };
        let r = analyze(&rotated, &p);
        assert_eq!(r.objects.len(), base.objects.len(), "k = {k}");
        for o in &base.objects {
            let c = centre(o, 0);
            let m = r
                .objects
                .iter()
                .min_by(|a, b| geom::dist(centre(a, k), c).total_cmp(&geom::dist(centre(b, k), c)))
                .unwrap();
            assert!(geom::dist(centre(m, k), c) < 3.0);
            assert_eq!(m.status, o.status, "k = {k}, object {}", o.id);
            if let (Some(g), Some(gm)) = (&o.grasp, &m.grasp) {
                let q = gm.points_px.map(|x| map_back(x, k, w, h));
                let d = (geom::dist(g.points_px[0], q[0]).max(geom::dist(g.points_px[1], q[1])))
                    .min(geom::dist(g.points_px[0], q[1]).max(geom::dist(g.points_px[1], q[0])));
                assert!(
                    d <= 2.0,
                    "k = {k}, object {}: {:?} vs {:?}",
                    o.id,
                    g.points_px,
                    q
                );
            }
        }
    }
}

#[test]
fn the_sampled_histogram_counts_every_fourth_row_as_the_plain_count_does() {
    for (w, h) in [(1, 1), (3, 9), (37, 21), (64, 8), (2452, 13), (50, 103)] {
        let img = GrayImage::from_fn(w, h, |x, y| {
            image::Luma([((x * 31 + y * 17 + x * y) % 7 * 9 + (x % 3)) as u8])
        });
        let mut plain = [0u32; 256];
        for y in (0..h).step_by(4) {
            for x in 0..w {
                plain[img.get_pixel(x, y)[0] as usize] += 1;
            }
        }
        assert_eq!(sampled_histogram_on(&img, None), plain, "{w}×{h}");
        // In bands on three threads: the same counts.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        assert_eq!(
            sampled_histogram_on(&img, Some(&pool)),
            plain,
            "{w}×{h}, 3 threads"
        );
    }
}

/// The result document without its timings, which alone may differ.
fn document(r: &crate::contract::AnalysisResult) -> serde_json::Value {
    let mut v = serde_json::to_value(r).unwrap();
    v.as_object_mut().unwrap().remove("timing_ms");
    v
}

#[test]
fn two_and_three_threads_give_the_single_threaded_result_on_full_frames() {
    use crate::synth::{render, SceneSpec};
    let (two, three) = (Analyzer::new(2).unwrap(), Analyzer::new(3).unwrap());
    assert_eq!((two.threads(), three.threads()), (2, 3));
    assert_eq!(Analyzer::new(1).unwrap().threads(), 1);
    // Full frames, crowded (crossings, clusters, cut pieces, fibres at
    // the ring), bright and dark.
    let crowded = SceneSpec {
        fibres_min: 45,
        fibres_max: 55,
        ..SceneSpec::default()
    };
    let dark = SceneSpec {
        polarity: crate::analysis::params::Polarity::Dark,
        params: crate::analysis::params::AnalysisParams {
            polarity: crate::analysis::params::Polarity::Dark,
            ..Default::default()
        },
        ..crowded.clone()
    };
    // A hard frame: blobs of near-touching pairs divided along valleys.
    let hard = SceneSpec::hard();
    let (mut objects, mut divided) = (0, 0);
    for (spec, seed) in [
        (&crowded, 1),
        (&crowded, 2),
        (&crowded, 3),
        (&dark, 4),
        (&hard, 2000),
    ] {
        let scene = render(spec, seed);
        let params = &scene.truth.params;
        let one = analyze(&scene.image, params);
        objects += one.objects.len();
        divided += one
            .objects
            .iter()
            .filter(|o| {
                o.reason.as_ref().is_some_and(|r| {
                    r.notes
                        .iter()
                        .any(|n| n.rule == crate::contract::NoteRule::ValleySplit)
                })
            })
            .count();
        for analyzer in [&two, &three] {
            // Twice: the pool's threads take the blobs in another order.
            for _ in 0..2 {
                let many = analyzer.analyze(&scene.image, params);
                assert_eq!(document(&many), document(&one), "seed {seed}");
                // The stage times are summed over the threads' blobs.
                let stages: Vec<&String> = many.timing_ms.stages.keys().collect();
                assert_eq!(stages, one.timing_ms.stages.keys().collect::<Vec<_>>());
            }
        }
    }
    assert!(
        objects > 100,
        "{objects} objects: the frames are not crowded"
    );
    assert!(divided >= 2, "{divided} objects divided along a valley");
}

mod doubt;
mod tips;
mod why;
mod wide;
