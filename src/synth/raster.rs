//! Drawing a [`Layout`] into an 8-bit image: signal of the ring, trash and
//! fibres with anti-aliased edges, optics blur, illumination with
//! vignetting, background leak, and sensor noise.
//!
//! Each fibre is drawn on its own bounding box, segment by segment, with the
//! coverage `clamp(hw + 0.5 − d, 0, 1)` of the distance `d` to the segment, so
//! a full frame costs about the fibres' area, not width × height × fibres.

use image::GrayImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;
use rayon::prelude::*;

use super::layout::{gradient_at, illumination, FibreShape, Layout};
use super::noise::value_noise;
use crate::analysis::params::Polarity;
use crate::geom::point_segment;

/// What the rasteriser needs besides the layout.
#[derive(Debug, Clone, Copy)]
pub struct Optics {
    /// σ of the Gaussian blur (px).
    pub blur: f64,
    /// σ of the read noise (grey levels); shot noise comes on top.
    pub noise: f64,
    /// Bright fibres on dark, or the inverse.
    pub polarity: Polarity,
}

/// Signal where two things overlap: crossed fibres let a little more light through.
#[inline]
fn combine(s: f32, c: f32) -> f32 {
    s.max(c) + 0.25 * s.min(c)
}

/// Draws the layout. The same layout and `noise_seed` give the same bytes.
pub fn rasterize(layout: &Layout, optics: &Optics, noise_seed: u64) -> GrayImage {
    let (w, h) = (layout.width as usize, layout.height as usize);
    let mut sig = vec![0f32; w * h];
    draw_ring(layout, &mut sig);
    for s in &layout.specks {
        draw_disc(&mut sig, w, h, s.center, s.radius, s.amplitude);
    }
    for f in &layout.fibres {
        draw_fibre(&mut sig, w, h, f);
    }
    let sig = blur(&sig, w, h, optics.blur);
    finish(layout, optics, &sig, noise_seed)
}

fn draw_ring(layout: &Layout, sig: &mut [f32]) {
    let Some(ring) = &layout.ring else { return };
    let (w, h) = (layout.width as usize, layout.height as usize);
    let wobble: f64 = ring.wobble.iter().map(|&(a, _, _)| a.abs()).sum();
    let (r_lo, r_hi) = (ring.inner_radius - wobble - 2.0, ring.outer_radius + 2.0);
    let seed = layout.texture_seed;
    sig.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let dy = y as f64 - ring.center[1];
        if dy.abs() > r_hi {
            return;
        }
        let outer = (r_hi * r_hi - dy * dy).sqrt();
        let inner = if dy.abs() < r_lo {
            (r_lo * r_lo - dy * dy).sqrt()
        } else {
            0.0
        };
        let cx = ring.center[0];
        let spans = if inner > 0.0 {
            vec![(cx - outer, cx - inner), (cx + inner, cx + outer)]
        } else {
            vec![(cx - outer, cx + outer)]
        };
        for (a, b) in spans {
            let x0 = a.floor().max(0.0) as usize;
            let x1 = (b.ceil().min(w as f64 - 1.0)).max(-1.0);
            if x1 < 0.0 {
                continue;
            }
            for (x, px) in row.iter_mut().enumerate().take(x1 as usize + 1).skip(x0) {
                let p = [x as f64, y as f64];
                let r = ((p[0] - cx).powi(2) + dy * dy).sqrt();
                let r_in = ring.inner_radius_towards(p);
                let cov = (r - r_in + 0.5)
                    .clamp(0.0, 1.0)
                    .min((ring.outer_radius - r + 0.5).clamp(0.0, 1.0));
                if cov <= 0.0 {
                    continue;
                }
                let tex = 165.0
                    + 45.0 * value_noise(seed, p[0], p[1], 40.0)
                    + 18.0 * value_noise(seed ^ 0x55, p[0], p[1], 7.0)
                    + 35.0 * (-((r - r_in) / 4.0).powi(2)).exp();
                let amp = tex.clamp(100.0, 245.0);
                *px = combine(*px, (cov * amp) as f32);
            }
        }
    });
    let _ = h;
}

fn draw_disc(sig: &mut [f32], w: usize, h: usize, c: [f64; 2], r: f64, amp: f64) {
    let x0 = (c[0] - r - 1.5).floor().max(0.0) as usize;
    let y0 = (c[1] - r - 1.5).floor().max(0.0) as usize;
    let x1 = ((c[0] + r + 1.5).ceil() as i64).min(w as i64 - 1);
    let y1 = ((c[1] + r + 1.5).ceil() as i64).min(h as i64 - 1);
    if x1 < 0 || y1 < 0 {
        return;
    }
    for y in y0..=y1 as usize {
        for x in x0..=x1 as usize {
            let d = ((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2)).sqrt();
            let cov = (r + 0.5 - d).clamp(0.0, 1.0);
            if cov > 0.0 {
                let i = y * w + x;
                sig[i] = combine(sig[i], (cov * amp) as f32);
            }
        }
    }
}

fn draw_fibre(sig: &mut [f32], w: usize, h: usize, f: &FibreShape) {
    if f.points.len() < 2 {
        return;
    }
    let hw_max = f.half_widths.iter().copied().fold(0.0, f64::max);
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &f.points {
        x0 = x0.min(p[0]);
        y0 = y0.min(p[1]);
        x1 = x1.max(p[0]);
        y1 = y1.max(p[1]);
    }
    let pad = hw_max + 2.0;
    let bx0 = (x0 - pad).floor().max(0.0) as i64;
    let by0 = (y0 - pad).floor().max(0.0) as i64;
    let bx1 = ((x1 + pad).ceil() as i64).min(w as i64 - 1);
    let by1 = ((y1 + pad).ceil() as i64).min(h as i64 - 1);
    if bx1 < bx0 || by1 < by0 {
        return;
    }
    let (bw, bh) = ((bx1 - bx0 + 1) as usize, (by1 - by0 + 1) as usize);
    let mut cov = vec![0f32; bw * bh];
    let mut amp = vec![0f32; bw * bh];
    for i in 0..f.points.len() - 1 {
        let (a, b) = (f.points[i], f.points[i + 1]);
        let (ha, hb) = (f.half_widths[i], f.half_widths[i + 1]);
        let (aa, ab) = (f.amplitude[i], f.amplitude[i + 1]);
        let r = ha.max(hb) + 1.0;
        let sx0 = ((a[0].min(b[0]) - r).floor() as i64).max(bx0);
        let sy0 = ((a[1].min(b[1]) - r).floor() as i64).max(by0);
        let sx1 = ((a[0].max(b[0]) + r).ceil() as i64).min(bx1);
        let sy1 = ((a[1].max(b[1]) + r).ceil() as i64).min(by1);
        for y in sy0..=sy1 {
            for x in sx0..=sx1 {
                let (d, t) = point_segment([x as f64, y as f64], a, b);
                let hw = ha + t * (hb - ha);
                let c = (hw + 0.5 - d).clamp(0.0, 1.0) as f32;
                let k = (y - by0) as usize * bw + (x - bx0) as usize;
                if c > cov[k] {
                    cov[k] = c;
                    amp[k] = (aa + t * (ab - aa)) as f32;
                }
            }
        }
    }
    for yy in 0..bh {
        let row = (by0 as usize + yy) * w + bx0 as usize;
        for xx in 0..bw {
            let c = cov[yy * bw + xx];
            if c > 0.0 {
                let s = &mut sig[row + xx];
                *s = combine(*s, c * amp[yy * bw + xx]);
            }
        }
    }
}

/// Separable Gaussian blur of a float image (edges clamped).
fn blur(src: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    if sigma <= 0.0 {
        return src.to_vec();
    }
    let r = (3.0 * sigma).ceil() as i64;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    let mut tmp = vec![0f32; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let row = &src[y * w..(y + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let xx = (x as i64 + j as i64 - r).clamp(0, w as i64 - 1) as usize;
                acc += kv * row[xx];
            }
            *o = acc;
        }
    });
    let mut dst = vec![0f32; w * h];
    dst.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        for (j, kv) in k.iter().enumerate() {
            let yy = (y as i64 + j as i64 - r).clamp(0, h as i64 - 1) as usize;
            let row = &tmp[yy * w..(yy + 1) * w];
            for (o, v) in out.iter_mut().zip(row) {
                *o += kv * v;
            }
        }
    });
    dst
}

/// What does not move in a sequence of frames of one layout: the light and
/// the blurred ring, as noise-free planes (one value a pixel, row by row), so
/// a simulated camera can draw only its fibres per frame.
#[derive(Debug, Clone)]
pub(crate) struct Backdrop {
    /// Relative illumination (vignetting), the gain of every signal.
    pub light: Vec<f32>,
    /// Mean grey level without fibres or trash: `light × (background + ring)
    /// + gradient`.
    pub base: Vec<f32>,
    /// The ring's signal after the blur, for combining a fibre with it.
    pub ring: Vec<f32>,
}

/// The [`Backdrop`] of `layout` (its ring and light; fibres and specks are
/// left out), blurred like [`rasterize`] blurs.
pub(crate) fn backdrop(layout: &Layout, blur_sigma: f64) -> Backdrop {
    let (w, h) = (layout.width as usize, layout.height as usize);
    let mut sig = vec![0f32; w * h];
    draw_ring(layout, &mut sig);
    let ring = blur(&sig, w, h, blur_sigma);
    let bg = layout.background;
    let seed = layout.texture_seed ^ 0xB6;
    let mut light = vec![0f32; w * h];
    let mut base = vec![0f32; w * h];
    light
        .par_chunks_mut(w)
        .zip(base.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (l_row, b_row))| {
            for (x, (l, b)) in l_row.iter_mut().zip(b_row.iter_mut()).enumerate() {
                let p = [x as f64, y as f64];
                let illum = illumination(layout, p);
                let level = bg.level + bg.unevenness * value_noise(seed, p[0], p[1], 350.0);
                *l = illum as f32;
                *b = (illum * (level + ring[y * w + x] as f64) + gradient_at(layout, p)) as f32;
            }
        });
    Backdrop { light, base, ring }
}

/// Signal where two things overlap (see `combine`), for renderers that draw
/// onto a [`Backdrop`].
#[inline]
pub(crate) fn overlap(s: f32, c: f32) -> f32 {
    combine(s, c)
}

/// Light, background (with its gradient), noise, quantisation, polarity. Each row draws its
/// noise from its own ChaCha stream, so rows can run in parallel and the
/// bytes still depend only on the seed.
fn finish(layout: &Layout, optics: &Optics, sig: &[f32], noise_seed: u64) -> GrayImage {
    let (w, h) = (layout.width as usize, layout.height as usize);
    let bg = layout.background;
    let seed = layout.texture_seed ^ 0xB6;
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let mut rng = ChaCha8Rng::seed_from_u64(noise_seed);
        rng.set_stream(y as u64 + 1);
        let normal = rand_distr::StandardNormal;
        for (x, o) in row.iter_mut().enumerate() {
            let p = [x as f64, y as f64];
            let illum = illumination(layout, p);
            let level = bg.level + bg.unevenness * value_noise(seed, p[0], p[1], 350.0);
            let mean = illum * (level + sig[y * w + x] as f64) + gradient_at(layout, p);
            let sd = (optics.noise * optics.noise + 0.05 * mean.max(0.0)).sqrt();
            let z: f64 = normal.sample(&mut rng);
            let v = (mean + sd * z).round().clamp(0.0, 255.0) as u8;
            *o = match optics.polarity {
                Polarity::Bright => v,
                Polarity::Dark => 255 - v,
            };
        }
    });
    GrayImage::from_raw(w as u32, h as u32, out).expect("buffer matches the size")
}
