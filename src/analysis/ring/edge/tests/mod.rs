//! The grey-level fit of the ring's inner border on tiny drawn images whose
//! circle is known to the last digit: blurred annuli, with and without
//! fibres touching the border, a wobbling border, a ring partly outside.

use image::GrayImage;

use super::*;
use crate::analysis::label::{label_at, Connectivity};
use crate::analysis::ring::{find_region, fit_circle_robust, Region};
use crate::synth::draw::draw_fibre;

const BACKGROUND: f64 = 12.0;
const RING: f64 = 190.0;
const T: u8 = 60;

/// A blurred annulus: the level steps up at the inner radius `inner(angle)`
/// and down at `outer`, each step a smooth symmetric ramp of scale `sigma`
/// whose middle is exactly at the border.
fn annulus(
    (w, h): (u32, u32),
    c: [f64; 2],
    inner: impl Fn(f64) -> f64,
    outer: f64,
    sigma: f64,
) -> GrayImage {
    let step = |x: f64| 0.5 * (1.0 + (x / sigma).tanh());
    GrayImage::from_fn(w, h, |x, y| {
        let (dx, dy) = (x as f64 - c[0], y as f64 - c[1]);
        let d = dx.hypot(dy);
        let ri = inner(dy.atan2(dx));
        let v = BACKGROUND + RING * (step(d - ri) - step(d - outer));
        image::Luma([v.round() as u8])
    })
}

fn search() -> EdgeSearch {
    EdgeSearch {
        rays: 360,
        reach: 20.0,
        background: BACKGROUND,
        threshold: T as f64,
    }
}

/// Centre distance and radius difference of two circles.
fn off(a: Circle, center: [f64; 2], radius: f64) -> (f64, f64) {
    (dist(a.center, center), (a.radius - radius).abs())
}

const C: [f64; 2] = [120.37, 118.61];
const RI: f64 = 80.0;

#[test]
fn a_blurred_border_is_found_to_a_twentieth_of_a_pixel_from_a_poor_first_circle() {
    let img = annulus((240, 240), C, |_| RI, 105.0, 1.2);
    let first = Circle {
        center: [C[0] + 3.0, C[1] - 2.0],
        radius: RI - 3.0,
    };
    let c = refine(&img, &[first], search()).expect("a circle");
    let (dc, dr) = off(c, C, RI);
    assert!(dc < 0.05 && dr < 0.05, "{c:?}");
}

/// Fibres at the angles `deg` from 3 px within the ring `inwards` px
/// towards the centre, 4 px wide and as bright as the threshold's double:
/// part of the ring's blob.
fn fibres_from_the_ring(img: &mut GrayImage, deg: impl Iterator<Item = f64>, inwards: f64) {
    for a in deg.map(f64::to_radians) {
        let u = [a.cos(), a.sin()];
        let at = |r: f64| [C[0] + r * u[0], C[1] + r * u[1]];
        draw_fibre(img, &[at(RI + 3.0), at(RI - inwards)], 4.0, 140);
    }
}

#[test]
fn fibres_touching_the_border_do_not_pull_the_circle_the_binary_border_does() {
    let mut img = annulus((240, 240), C, |_| RI, 105.0, 1.0);
    // Twelve fibres from within the ring 45 px inwards, over the upper half,
    // as bright as the threshold's double: part of the ring's blob.
    fibres_from_the_ring(&mut img, (0..12).map(|k| 200.0 + 12.5 * k as f64), 45.0);
    let lab = label_at(&img, T, Connectivity::Eight);
    let region = find_region(&lab, true, 50.0, 5);
    let binary = region.circle().expect("the ring");
    let (dc, dr) = off(binary, C, RI);
    assert!(
        dc > 1.0 || dr > 1.0,
        "the binary fit is not pulled: {binary:?}"
    );
    let c = region
        .refined(&img, search())
        .circle()
        .expect("still the ring");
    let (dc, dr) = off(c, C, RI);
    assert!(dc < 0.1 && dr < 0.1, "{c:?} (binary {binary:?})");
}

#[test]
fn the_rays_read_on_two_threads_give_the_same_points_and_circle() {
    let mut img = annulus((240, 240), C, |_| RI, 105.0, 1.0);
    fibres_from_the_ring(&mut img, (0..5).map(|k| 30.0 + 61.0 * k as f64), 30.0);
    let first = Circle {
        center: [C[0] + 2.0, C[1] - 1.5],
        radius: RI - 3.0,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let one = border_points(&img, first, &search());
    assert!(one.len() > 300, "{} points", one.len());
    assert_eq!(
        pool.install(|| border_points_par(&img, first, &search())),
        one
    );
    let c = refine(&img, &[first], search()).expect("a circle");
    assert_eq!(refine_on(&img, &[first], search(), Some(&pool)), Some(c));
}

#[test]
fn a_fibre_across_the_well_splits_it_yet_the_whole_border_is_found() {
    // A fibre from ring to ring, 20 px right of the centre: the largest hole
    // is the part left of it, whose border is an arc and the fibre's edge.
    let mut img = annulus((240, 240), C, |_| RI, 105.0, 1.0);
    let x = C[0] + 20.0;
    draw_fibre(
        &mut img,
        &[[x, C[1] - RI - 3.0], [x, C[1] + RI + 3.0]],
        4.0,
        140,
    );
    let lab = label_at(&img, T, Connectivity::Eight);
    let region = find_region(&lab, true, 50.0, 5);
    let binary = region.circle().expect("the ring");
    assert!(off(binary, C, RI).0 > 5.0, "{binary:?}");
    // The holes together still span the well.
    let Region::Ring { enclosure, .. } = &region else {
        unreachable!("a ring")
    };
    assert!(off(*enclosure, C, RI).0 < 1.0, "{enclosure:?}");
    let c = region.refined(&img, search()).circle().unwrap();
    let (dc, dr) = off(c, C, RI);
    assert!(dc < 0.1 && dr < 0.1, "{c:?} (binary {binary:?})");
}

#[test]
fn the_wobble_of_the_border_averages_out() {
    let wobble = |a: f64| RI + 0.4 * (3.0 * a + 1.0).sin() + 0.3 * (7.0 * a - 0.4).sin();
    let img = annulus((240, 240), C, wobble, 105.0, 1.0);
    let first = Circle {
        center: [C[0] - 1.0, C[1] + 1.5],
        radius: RI + 1.0,
    };
    let c = refine(&img, &[first], search()).expect("a circle");
    let (dc, dr) = off(c, C, RI);
    assert!(dc < 0.05 && dr < 0.05, "{c:?}");
}

#[test]
fn a_ring_partly_outside_the_image_is_fitted_to_what_is_seen() {
    // A quarter of the inner border lies beyond the left edge.
    let c0 = [40.6, 120.2];
    let img = annulus((200, 240), c0, |_| RI, 105.0, 1.0);
    let first = Circle {
        center: [c0[0] + 2.0, c0[1]],
        radius: RI - 1.0,
    };
    let c = refine(&img, &[first], search()).expect("a circle");
    let (dc, dr) = off(c, c0, RI);
    assert!(dc < 0.1 && dr < 0.1, "{c:?}");
}

#[test]
fn without_an_edge_or_rays_the_first_circle_stands() {
    let first = Circle {
        center: [20.0, 20.0],
        radius: 15.0,
    };
    // No ring in the image: every ray stays below T.
    let flat = GrayImage::from_pixel(40, 40, image::Luma([BACKGROUND as u8]));
    assert_eq!(refine(&flat, &[first], search()), None);
    // All ring: no ray falls below T.
    let bright = GrayImage::from_pixel(40, 40, image::Luma([200]));
    assert_eq!(refine(&bright, &[first], search()), None);
    // Nothing to sample, and none asked for.
    assert_eq!(refine(&GrayImage::new(1, 1), &[first], search()), None);
    assert_eq!(refine(&GrayImage::new(0, 0), &[first], search()), None);
    let img = annulus((240, 240), C, |_| RI, 105.0, 1.0);
    let none = EdgeSearch {
        rays: 0,
        ..search()
    };
    assert_eq!(refine(&img, &[first], none), None);
}

#[test]
fn the_consensus_leaves_out_points_pulled_inwards() {
    let (c, r) = ([500.25, -40.5], 300.0);
    let pts: Vec<[f64; 2]> = (0..200)
        .map(|i| {
            let a = TAU * i as f64 / 200.0;
            // Two in five pulled in by 2-11 px, in runs, as fibres do.
            let pull = if (i / 4) % 5 < 2 {
                2.0 + (i % 10) as f64
            } else {
                0.0
            };
            [c[0] + (r - pull) * a.cos(), c[1] + (r - pull) * a.sin()]
        })
        .collect();
    let fit = fit_circle_consensus(&pts).expect("a circle");
    let (dc, dr) = off(fit, c, r);
    assert!(dc < 1e-6 && dr < 1e-6, "{fit:?}");
    // The binary border's fit, on the same points, is pulled in.
    let kasa = fit_circle_robust(&pts).unwrap();
    assert!(off(kasa, c, r).1 > 1.0, "{kasa:?}");
    // Too few points for a fit.
    assert_eq!(fit_circle_consensus(&pts[..MIN_POINTS - 1]), None);
}

#[test]
fn the_geometric_fit_holds_on_an_arc() {
    // A sixth of a circle, its points off by ±0.2 px alternately: the fit
    // stays near. Three points make one circle, collinear ones none, and
    // fewer than three no fit.
    let (c, r) = ([10.0, 20.0], 50.0);
    let pts: Vec<[f64; 2]> = (0..30)
        .map(|i| {
            let a = 1.0 + 0.035 * i as f64;
            let e = if i % 2 == 0 { 0.2 } else { -0.2 };
            [c[0] + (r + e) * a.cos(), c[1] + (r + e) * a.sin()]
        })
        .collect();
    let start = Circle {
        center: [14.0, 25.0],
        radius: 45.0,
    };
    let fit = fit_circle_geometric(&pts, start).expect("a circle");
    let (dc, dr) = off(fit, c, r);
    assert!(dc < 0.5 && dr < 0.5, "{fit:?}");
    assert_eq!(fit_circle_geometric(&pts[..2], start), None);
    // Points 0, 10 and 20 all lie 0.2 px out.
    let exact = circle_through(pts[0], pts[10], pts[20]).unwrap();
    let (dc, dr) = off(exact, c, r + 0.2);
    assert!(dc < 1e-9 && dr < 1e-9, "{exact:?}");
    assert_eq!(circle_through([0.0, 0.0], [1.0, 1.0], [2.0, 2.0]), None);
}

#[test]
fn the_rays_read_equals_the_plain_read_to_the_bit() {
    // Random grey levels; reads everywhere in and around the image, on the
    // pixel centres, on the last row and column, beyond them, and NaN.
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    for (w, h) in [(2, 2), (7, 5), (31, 17)] {
        let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.gen::<u8>()]));
        let grey = Grey::new(&img).expect("at least 2×2");
        let mut points: Vec<(f64, f64)> = (0..4000)
            .map(|_| {
                (
                    rng.gen_range(-1.5..w as f64 + 0.5),
                    rng.gen_range(-1.5..h as f64 + 0.5),
                )
            })
            .collect();
        let (xm, ym) = ((w - 1) as f64, (h - 1) as f64);
        points.extend([(0.0, 0.0), (xm, ym), (xm, 0.3), (0.7, ym), (-0.0, 1.0)]);
        points.extend([
            (xm + 1e-9, 0.0),
            (0.0, ym + 1e-9),
            (f64::NAN, 1.0),
            (1.0, f64::NAN),
        ]);
        for (x, y) in points {
            let (fast, plain) = (grey.sample(x, y), sample(&img, x, y));
            assert_eq!(
                fast.map(f64::to_bits),
                plain.map(f64::to_bits),
                "at ({x}, {y})"
            );
        }
    }
    for (w, h) in [(1, 5), (5, 1), (0, 0)] {
        assert!(Grey::new(&GrayImage::new(w, h)).is_none());
    }
}

mod scenes;
