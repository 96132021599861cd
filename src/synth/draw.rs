//! Drawing of test scenes: fibres as thick anti-aliased polylines and the
//! ring as an anti-aliased annulus, so that unit tests and benchmarks can
//! build images whose right answer is known.
//!
//! These are bare shapes, without the blur, vignetting, noise and ground
//! truth of the scenes [`super::render`] makes: the tests place each fibre
//! themselves and know what the analysis must find.
//!
//! Coverage is approximated by the distance from the pixel centre to the
//! shape's edge (a one-pixel linear ramp), which is what an area-sampling
//! renderer gives along straight edges. Fibre ends are cut square at the
//! polyline's end points, so the drawn fibre is exactly as long as its
//! polyline; joints are round.

use image::GrayImage;

use crate::geom::{dist, point_segment_along};

/// Draws a fibre of the given width along `pts` at grey level `value`,
/// keeping the brighter of the old and new value at every pixel.
///
/// ```
/// use fibregrasp::synth::draw::draw_fibre;
/// let mut img = image::GrayImage::new(20, 9);
/// draw_fibre(&mut img, &[[2.0, 4.0], [17.0, 4.0]], 3.0, 200);
/// assert_eq!(img.get_pixel(10, 4)[0], 200);
/// assert_eq!(img.get_pixel(10, 5)[0], 200);
/// assert_eq!(img.get_pixel(10, 7)[0], 0);
/// // Square ends at the polyline's end points: half coverage at x = 2 and 17.
/// assert_eq!(img.get_pixel(2, 4)[0], 100);
/// assert_eq!(img.get_pixel(1, 4)[0], 0);
/// ```
pub fn draw_fibre(img: &mut GrayImage, pts: &[[f64; 2]], width: f64, value: u8) {
    if pts.len() < 2 {
        return;
    }
    let r = width / 2.0;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in pts {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let m = r + 1.5;
    let clampx = |v: f64| v.clamp(0.0, img.width() as f64 - 1.0) as u32;
    let clampy = |v: f64| v.clamp(0.0, img.height() as f64 - 1.0) as u32;
    let (px0, px1) = (clampx((x0 - m).floor()), clampx((x1 + m).ceil()));
    let (py0, py1) = (clampy((y0 - m).floor()), clampy((y1 + m).ceil()));
    if img.width() == 0 || img.height() == 0 {
        return;
    }
    let n = pts.len();
    // Segments' bounding boxes, to skip far pixels quickly.
    let boxes: Vec<[f64; 4]> = pts
        .windows(2)
        .map(|s| {
            [
                s[0][0].min(s[1][0]) - m,
                s[0][1].min(s[1][1]) - m,
                s[0][0].max(s[1][0]) + m,
                s[0][1].max(s[1][1]) + m,
            ]
        })
        .collect();
    for y in py0..=py1 {
        for x in px0..=px1 {
            let p = [x as f64, y as f64];
            let mut best = f64::INFINITY;
            let mut cut = 1.0f64;
            for (k, bx) in boxes.iter().enumerate() {
                if p[0] < bx[0] || p[0] > bx[2] || p[1] < bx[1] || p[1] > bx[3] {
                    continue;
                }
                let (d, along) = point_segment_along(p, pts[k], pts[k + 1]);
                if d < best {
                    best = d;
                    let seg_len = dist(pts[k], pts[k + 1]);
                    cut = 1.0;
                    if k == 0 {
                        cut = cut.min((along + 0.5).clamp(0.0, 1.0));
                    }
                    if k == n - 2 {
                        cut = cut.min((seg_len - along + 0.5).clamp(0.0, 1.0));
                    }
                }
            }
            let cov = (r - best + 0.5).clamp(0.0, 1.0) * cut;
            if cov > 0.0 {
                let v = (cov * value as f64).round() as u8;
                let px = img.get_pixel_mut(x, y);
                px[0] = px[0].max(v);
            }
        }
    }
}

/// Draws an annulus (the plastic ring) of inner radius `ri` and outer `ro`.
pub fn draw_ring(img: &mut GrayImage, center: [f64; 2], ri: f64, ro: f64, value: u8) {
    for (x, y, px) in img.enumerate_pixels_mut() {
        let d = (x as f64 - center[0]).hypot(y as f64 - center[1]);
        let cov = (d - ri + 0.5).clamp(0.0, 1.0) * (ro - d + 0.5).clamp(0.0, 1.0);
        if cov > 0.0 {
            px[0] = px[0].max((cov * value as f64).round() as u8);
        }
    }
}

/// A smooth gently curved polyline of length ≈ `len` starting at `start`
/// in direction `angle_deg`, turning by `bend_deg` in total, sampled every
/// 2 px.
pub fn arc(start: [f64; 2], angle_deg: f64, bend_deg: f64, len: f64) -> Vec<[f64; 2]> {
    let n = (len / 2.0).ceil().max(1.0) as usize;
    let ds = len / n as f64;
    let mut pts = vec![start];
    let mut p = start;
    for i in 0..n {
        let a = (angle_deg + bend_deg * (i as f64 + 0.5) / n as f64).to_radians();
        p = [p[0] + ds * a.cos(), p[1] + ds * a.sin()];
        pts.push(p);
    }
    pts
}
