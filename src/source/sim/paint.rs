//! The drifting scene's cheap renderer: the ring and the light are drawn
//! once (a [`Backdrop`]); per frame only the fibres and the trash are drawn,
//! near themselves, with the optics blur built into their edge profile, and
//! the sensor noise comes from a noise field made once and read at a new
//! offset every frame.
//!
//! A blurred bar of half-width `hw` has, at distance `d` from its centreline,
//! the profile `Φ((hw − d)/σ) − Φ((−hw − d)/σ)` (Φ the normal distribution
//! function): what [`synth::render`](crate::synth::render) gets by drawing
//! the bar sharp and blurring the whole frame, at the cost of the fibres'
//! neighbourhoods instead of the frame. The generator designs its fibres'
//! brightness around that peak, so the scenes keep their contrasts.

use image::GrayImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;

use crate::analysis::params::Polarity;
use crate::synth::{self, Backdrop, FibreShape, Layout, SceneSpec, Speck};

/// Noise-field values per σ: the field is stored as `i8`, ±5.3 σ.
const NOISE_STEPS_PER_SIGMA: f32 = 24.0;

/// The normal distribution function, tabulated for the edge profiles.
struct Phi {
    /// Φ at `-SPAN + i / STEPS`.
    table: Vec<f32>,
}

impl Phi {
    const SPAN: f32 = 6.0;
    const STEPS: f32 = 32.0;

    fn new() -> Self {
        let n = (2.0 * Self::SPAN * Self::STEPS) as usize + 2;
        let table = (0..n)
            .map(|i| {
                let t = (i as f64) / Self::STEPS as f64 - Self::SPAN as f64;
                (0.5 * (1.0 + erf(t / std::f64::consts::SQRT_2))) as f32
            })
            .collect();
        Phi { table }
    }

    /// Φ(`t`), linearly interpolated.
    #[inline]
    fn at(&self, t: f32) -> f32 {
        let u = ((t + Self::SPAN) * Self::STEPS).clamp(0.0, (self.table.len() - 2) as f32);
        let i = u as usize;
        let f = u - i as f32;
        self.table[i] + f * (self.table[i + 1] - self.table[i])
    }
}

/// The error function (Abramowitz and Stegun 7.1.26, |error| < 1.5e-7),
/// used once to fill the table.
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-x * x).exp();
    y.copysign(x)
}

/// 1.5 · 2²³: a float in `0..=255` plus this has its rounded value in the
/// low bits of its mantissa.
const ROUNDER: f32 = 12_582_912.0;

/// Vertices per drawn segment: the centreline is sampled about every pixel,
/// and chords of a few pixels follow even a curly fibre within a tenth of a
/// pixel, at a fraction of the cost.
const SEGMENT_STEP: usize = 3;

/// A rectangle of pixels, `[x0, y0, x1, y1)`.
type Rect = [usize; 4];

/// Per-pixel bests of one fibre while its segments are visited.
#[derive(Default)]
struct Scratch {
    /// Squared distance to the nearest segment so far.
    d2: Vec<f32>,
    /// Half-width of the fibre at the nearest point.
    hw: Vec<f32>,
    /// Brightness of the fibre at the nearest point.
    amp: Vec<f32>,
    /// Columns `[from, to)` of each row of the box that segments reached
    /// (`from > to`: none yet); only these are initialised and drawn.
    spans: Vec<(usize, usize)>,
}

/// Draws frames of one ring and light with moving fibres.
pub(crate) struct Painter {
    /// Frame width (px).
    w: usize,
    /// Frame height (px).
    h: usize,
    /// The static planes.
    backdrop: Backdrop,
    /// Standard normal samples, `NOISE_STEPS_PER_SIGMA` per σ, one a pixel.
    noise: Vec<i8>,
    /// σ of the read noise (grey levels).
    read_noise: f32,
    /// σ of the edge profiles (px): the optics blur widened by the pixel's
    /// own width (the generator blurs pixels that are anti-aliased over one
    /// pixel); 0 draws sharp anti-aliased edges.
    blur: f32,
    /// Bright fibres on dark or the inverse.
    polarity: Polarity,
    /// Signal of the fibres and trash of the frame being drawn; zero outside `dirty`.
    canvas: Vec<f32>,
    /// Where `canvas` holds signal, to clear it for the next frame.
    dirty: Vec<Rect>,
    /// Buffers of the fibre being drawn, kept to save allocations.
    scratch: Scratch,
    /// Φ for the edge profiles.
    phi: Phi,
}

impl Painter {
    /// Prepares the backdrop of `layout` (its ring and light) and a noise
    /// field from `seed`. Costs about one full render; done once.
    pub(crate) fn new(spec: &SceneSpec, layout: &Layout, seed: u64) -> Self {
        let (w, h) = (layout.width as usize, layout.height as usize);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x05EE_D0F4_015E);
        let normal = rand_distr::StandardNormal;
        let noise = (0..w * h)
            .map(|_| {
                let z: f32 = normal.sample(&mut rng);
                (z * NOISE_STEPS_PER_SIGMA).round().clamp(-127.0, 127.0) as i8
            })
            .collect();
        Painter {
            w,
            h,
            backdrop: synth::backdrop(layout, spec.blur_sigma_px),
            noise,
            read_noise: spec.noise_sigma as f32,
            blur: if spec.blur_sigma_px > 0.0 {
                (spec.blur_sigma_px.powi(2) + 1.0 / 12.0).sqrt() as f32
            } else {
                0.0
            },
            polarity: spec.polarity,
            canvas: vec![0.0; w * h],
            dirty: Vec::new(),
            scratch: Scratch::default(),
            phi: Phi::new(),
        }
    }

    /// Draws a frame: `fibres` and `specks` shifted by `offset` (px) onto
    /// the backdrop, with the noise field read from `noise_at` (a pixel
    /// offset, wrapping around).
    pub(crate) fn paint(
        &mut self,
        fibres: &[FibreShape],
        specks: &[Speck],
        offset: [f64; 2],
        noise_at: [usize; 2],
    ) -> GrayImage {
        for f in fibres {
            self.draw_fibre(f, offset);
        }
        for s in specks {
            self.draw_speck(s, offset);
        }
        let out = self.compose(noise_at);
        for r in std::mem::take(&mut self.dirty) {
            for y in r[1]..r[3] {
                self.canvas[y * self.w + r[0]..y * self.w + r[2]].fill(0.0);
            }
        }
        out
    }

    /// Covers the rectangles `[x0, y0, x1, y1]` (px, half-open) of a drawn
    /// frame with opaque gripper jaws: darker than the background whatever
    /// the polarity, so they hide what lies under them and are never taken
    /// for fibres; each jaw's rim a shade lighter, so two closed jaws show.
    pub(crate) fn occlude(&self, image: &mut GrayImage, jaws: &[[f64; 4]]) {
        let (w, h) = (self.w, self.h);
        let flip = self.polarity == Polarity::Dark;
        for r in jaws {
            let x0 = r[0].floor().clamp(0.0, w as f64) as usize;
            let y0 = r[1].floor().clamp(0.0, h as f64) as usize;
            let x1 = r[2].ceil().clamp(0.0, w as f64) as usize;
            let y1 = r[3].ceil().clamp(0.0, h as f64) as usize;
            for y in y0..y1 {
                for x in x0..x1 {
                    let rim = y == y0 || y + 1 == y1 || x == x0 || x + 1 == x1;
                    let base = self.backdrop.base[y * w + x];
                    let v = (base * if rim { 0.55 } else { 0.3 }).clamp(0.0, 255.0) as u8;
                    // Dark polarity inverts the frame: opaque shows bright.
                    image.put_pixel(
                        x as u32,
                        y as u32,
                        image::Luma([if flip { 255 - v } else { v }]),
                    );
                }
            }
        }
    }

    /// How far the signal of an edge reaches beyond it (px).
    fn reach(&self) -> f64 {
        3.0 * self.blur as f64 + 1.0
    }

    /// The box around `lo`..`hi` padded by `pad`, clipped to the frame;
    /// `None` when nothing of it is in the frame.
    fn clip(&self, lo: [f64; 2], hi: [f64; 2], pad: f64) -> Option<Rect> {
        let x0 = (lo[0] - pad).floor().max(0.0);
        let y0 = (lo[1] - pad).floor().max(0.0);
        let x1 = ((hi[0] + pad).ceil() + 1.0).min(self.w as f64);
        let y1 = ((hi[1] + pad).ceil() + 1.0).min(self.h as f64);
        (x1 > x0 && y1 > y0).then_some([x0 as usize, y0 as usize, x1 as usize, y1 as usize])
    }

    /// The signal of a bar of half-width `hw` at distance `d` from its axis.
    #[inline]
    fn profile(&self, d: f32, hw: f32) -> f32 {
        if self.blur > 0.0 {
            let s = 1.0 / self.blur;
            self.phi.at((hw - d) * s) - self.phi.at((-hw - d) * s)
        } else {
            (hw + 0.5 - d).clamp(0.0, 1.0)
        }
    }

    fn draw_fibre(&mut self, f: &FibreShape, offset: [f64; 2]) {
        let n = f.points.len();
        if n < 2 || f.half_widths.len() != n || f.amplitude.len() != n {
            return;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &f.points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k] + offset[k]);
                hi[k] = hi[k].max(p[k] + offset[k]);
            }
        }
        let hw_max = f.half_widths.iter().copied().fold(0.0, f64::max);
        let reach = hw_max + self.reach();
        let Some(r) = self.clip(lo, hi, reach) else {
            return;
        };
        let (bw, bh) = (r[2] - r[0], r[3] - r[1]);
        let reach2 = (reach * reach) as f32;
        let sc = &mut self.scratch;
        // Rows' spans start empty; a span's pixels are initialised as it grows.
        if sc.d2.len() < bw * bh {
            sc.d2.resize(bw * bh, 0.0);
            sc.hw.resize(bw * bh, 0.0);
            sc.amp.resize(bw * bh, 0.0);
        }
        sc.spans.clear();
        sc.spans.resize(bh, (usize::MAX, 0));
        // Pixel coordinates relative to the box, in f32: exact enough for
        // frames of up to 16384 px.
        let rel = |p: [f64; 2]| {
            [
                (p[0] + offset[0] - r[0] as f64) as f32,
                (p[1] + offset[1] - r[1] as f64) as f32,
            ]
        };
        let pad = (reach as f32).ceil();
        let mut i = 0;
        while i + 1 < n {
            let j = (i + SEGMENT_STEP).min(n - 1);
            let (a, b) = (rel(f.points[i]), rel(f.points[j]));
            let (ha, hb) = (f.half_widths[i] as f32, f.half_widths[j] as f32);
            let (aa, ab) = (f.amplitude[i] as f32, f.amplitude[j] as f32);
            i = j;
            let sx0 = (a[0].min(b[0]) - pad).floor().max(0.0) as usize;
            let sy0 = (a[1].min(b[1]) - pad).floor().max(0.0) as usize;
            let sx1 = ((a[0].max(b[0]) + pad).ceil() as usize + 1).min(bw);
            let sy1 = ((a[1].max(b[1]) + pad).ceil() as usize + 1).min(bh);
            if sx1 <= sx0 {
                continue;
            }
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l2 = dx * dx + dy * dy;
            let inv = if l2 > 0.0 { 1.0 / l2 } else { 0.0 };
            for y in sy0..sy1 {
                let row = y * bw;
                let span = &mut sc.spans[y];
                if span.0 > span.1 {
                    sc.d2[row + sx0..row + sx1].fill(reach2);
                    *span = (sx0, sx1);
                } else {
                    if sx0 < span.0 {
                        sc.d2[row + sx0..row + span.0].fill(reach2);
                        span.0 = sx0;
                    }
                    if sx1 > span.1 {
                        sc.d2[row + span.1..row + sx1].fill(reach2);
                        span.1 = sx1;
                    }
                }
                let py = y as f32 - a[1];
                for x in sx0..sx1 {
                    let px = x as f32 - a[0];
                    let t = ((px * dx + py * dy) * inv).clamp(0.0, 1.0);
                    let (ex, ey) = (px - t * dx, py - t * dy);
                    let d2 = ex * ex + ey * ey;
                    let k = row + x;
                    if d2 < sc.d2[k] {
                        sc.d2[k] = d2;
                        sc.hw[k] = ha + t * (hb - ha);
                        sc.amp[k] = aa + t * (ab - aa);
                    }
                }
            }
        }
        for yy in 0..bh {
            let (x0, x1) = self.scratch.spans[yy];
            let row = (r[1] + yy) * self.w + r[0];
            for xx in x0..x1.max(x0) {
                let k = yy * bw + xx;
                let d2 = self.scratch.d2[k];
                if d2 >= reach2 {
                    continue;
                }
                let v = self.scratch.amp[k] * self.profile(d2.sqrt(), self.scratch.hw[k]);
                if v > 0.0 {
                    let c = &mut self.canvas[row + xx];
                    *c = synth::overlap(*c, v);
                }
            }
        }
        self.dirty.push(r);
    }

    fn draw_speck(&mut self, s: &Speck, offset: [f64; 2]) {
        let c = [s.center[0] + offset[0], s.center[1] + offset[1]];
        let Some(r) = self.clip(c, c, s.radius + self.reach()) else {
            return;
        };
        for y in r[1]..r[3] {
            for x in r[0]..r[2] {
                let d = ((x as f64 - c[0]).hypot(y as f64 - c[1])) as f32;
                let v = s.amplitude as f32 * self.profile(d, s.radius as f32);
                if v > 0.0 {
                    let px = &mut self.canvas[y * self.w + x];
                    *px = synth::overlap(*px, v);
                }
            }
        }
        self.dirty.push(r);
    }

    /// Light, noise, quantisation and polarity over the whole frame.
    fn compose(&self, noise_at: [usize; 2]) -> GrayImage {
        let (w, h) = (self.w, self.h);
        let (ox, oy) = (noise_at[0] % w, noise_at[1] % h);
        let bd = &self.backdrop;
        let mut out = vec![0u8; w * h];
        for y in 0..h {
            let i = y * w;
            let zy = (y + oy) % h * w;
            // The noise row read from `ox` on, wrapping: two runs.
            let runs = [(0, w - ox, zy + ox), (w - ox, w, zy)];
            for (from, to, z) in runs {
                let (a, b) = (i + from, i + to);
                self.compose_run(
                    &mut out[a..b],
                    [
                        &bd.base[a..b],
                        &bd.light[a..b],
                        &bd.ring[a..b],
                        &self.canvas[a..b],
                    ],
                    &self.noise[z..z + (to - from)],
                );
            }
        }
        GrayImage::from_raw(w as u32, h as u32, out).expect("buffer matches the size")
    }

    /// One run of pixels: `planes` are the base, light, ring and signal of
    /// the pixels, `z` their noise. Plain slices of one length, so the loop
    /// vectorises.
    #[inline]
    fn compose_run(&self, out: &mut [u8], planes: [&[f32]; 4], z: &[i8]) {
        let var0 = self.read_noise * self.read_noise;
        let z_scale = 1.0 / NOISE_STEPS_PER_SIGMA;
        let flip = if self.polarity == Polarity::Dark {
            255
        } else {
            0
        };
        let [base, light, ring, sig] = planes;
        let n = out.len();
        let (base, light, ring, sig, z) = (&base[..n], &light[..n], &ring[..n], &sig[..n], &z[..n]);
        for k in 0..n {
            let mean = base[k] + light[k] * (synth::overlap(ring[k], sig[k]) - ring[k]);
            let sd = (var0 + 0.05 * mean.max(0.0)).sqrt();
            let v = (mean + sd * z[k] as f32 * z_scale).clamp(0.0, 255.0);
            // Rounded to the nearest integer by the float addition itself
            // (1.5·2²³ leaves no fraction bits; the integer is the low
            // mantissa bits): unlike `as u8` it vectorises.
            let v = (v + ROUNDER).to_bits() as u8;
            out[k] = v ^ flip; // 255 − v for dark polarity
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{FibreKind, Layout};

    fn spec() -> SceneSpec {
        SceneSpec {
            width: 240,
            height: 160,
            ring: false,
            ..SceneSpec::default()
        }
    }

    fn one_fibre(spec: &SceneSpec) -> Layout {
        let mut l = Layout::empty(spec);
        l.fibres.push(FibreShape::along(
            FibreKind::Straight,
            &[[40.0, 80.0], [200.0, 80.0]],
            4.0,
            150.0,
        ));
        l
    }

    #[test]
    fn the_edge_profile_is_the_blurred_bar() {
        let phi = Phi::new();
        assert!((phi.at(0.0) - 0.5).abs() < 1e-6);
        assert!((phi.at(1.0) - 0.841_344_7).abs() < 1e-4);
        assert!(phi.at(-7.0) < 1e-6 && (phi.at(7.0) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn a_painted_fibre_looks_like_the_generators() {
        let spec = spec();
        let layout = one_fibre(&spec);
        let reference = synth::render_layout(&spec, &layout, 0, 0).image;
        let mut p = Painter::new(&spec, &layout, 0);
        let img = p.paint(&layout.fibres, &[], [0.0, 0.0], [0, 0]);
        // Across the fibre, the mean of a few columns: same profile within
        // the noise.
        for y in 72..=88u32 {
            let mean = |im: &GrayImage| {
                (100..140u32)
                    .map(|x| im.get_pixel(x, y)[0] as f64)
                    .sum::<f64>()
                    / 40.0
            };
            let (a, b) = (mean(&reference), mean(&img));
            assert!((a - b).abs() < 3.0, "row {y}: generator {a}, painter {b}");
        }
    }

    #[test]
    fn painted_layouts_analyse_as_the_generators_renders_do() {
        let spec = SceneSpec {
            width: 640,
            height: 512,
            ring: false,
            fibres_min: 5,
            fibres_max: 7,
            ..SceneSpec::default()
        };
        let params = spec.oracle_params();
        let statuses = |img: &GrayImage| {
            let mut v: Vec<_> = crate::analysis::analyze(img, &params)
                .objects
                .iter()
                .map(|o| o.status)
                .collect();
            v.sort();
            v
        };
        for seed in 1..=4 {
            let layout = synth::generate(&spec, seed);
            let reference = synth::render_layout(&spec, &layout, seed, seed).image;
            let mut p = Painter::new(&spec, &layout, seed);
            let img = p.paint(&layout.fibres, &layout.specks, [0.0, 0.0], [0, 0]);
            assert_eq!(statuses(&img), statuses(&reference), "seed {seed}");
        }
    }

    #[test]
    fn moving_draws_the_fibre_elsewhere_and_leaves_nothing_behind() {
        let spec = spec();
        let layout = one_fibre(&spec);
        let mut p = Painter::new(&spec, &layout, 0);
        let first = p.paint(&layout.fibres, &[], [0.0, 0.0], [0, 0]);
        let moved = p.paint(&layout.fibres, &[], [0.0, 30.0], [0, 0]);
        assert!(first.get_pixel(120, 80)[0] > 100);
        assert!(moved.get_pixel(120, 80)[0] < 40, "the canvas was cleared");
        assert!(moved.get_pixel(120, 110)[0] > 100);
        let empty = p.paint(&[], &[], [0.0, 0.0], [0, 0]);
        assert!(empty.pixels().all(|px| px[0] < 60));
    }

    #[test]
    fn the_noise_moves_with_its_offset_and_the_same_offset_gives_the_same_bytes() {
        let spec = spec();
        let layout = one_fibre(&spec);
        let mut p = Painter::new(&spec, &layout, 3);
        let a = p.paint(&layout.fibres, &[], [0.0, 0.0], [5, 7]);
        let b = p.paint(&layout.fibres, &[], [0.0, 0.0], [5, 7]);
        let c = p.paint(&layout.fibres, &[], [0.0, 0.0], [6, 7]);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn fibres_partly_or_wholly_outside_the_frame_are_clipped() {
        let spec = spec();
        let layout = one_fibre(&spec);
        let mut p = Painter::new(&spec, &layout, 0);
        let _ = p.paint(&layout.fibres, &[], [-150.0, -70.0], [0, 0]);
        let _ = p.paint(&layout.fibres, &[], [1e6, -1e6], [0, 0]);
        let img = p.paint(&layout.fibres, &[], [100.0, 75.0], [0, 0]);
        assert!(img.get_pixel(239, 155)[0] > 100);
    }
}
