//! The picture being drawn on, or a window of it: the grey image as an RGB
//! background at the picture's scale (box-averaged when smaller,
//! pixel-replicated when larger), computed for the window only, the line
//! width and font size that follow from the whole picture's size, and the
//! drawing primitives — squares, discs, lines, circles and rectangles,
//! clipped to the window.

use image::{GrayImage, Rgb, RgbImage};

use super::window::PictureWindow;

/// The window of the grey image scaled to a `full_w`x`full_h` picture, as
/// RGB: box-averaged when smaller, pixel-replicated when larger. Only the
/// window's pixels are computed, each exactly as in the whole picture.
pub(super) fn background(
    image: &GrayImage,
    full_w: u32,
    full_h: u32,
    window: PictureWindow,
) -> RgbImage {
    let grey = if (full_w, full_h) == image.dimensions() {
        image::imageops::crop_imm(image, window.x, window.y, window.width, window.height).to_image()
    } else if full_w <= image.width() && full_h <= image.height() {
        box_shrink(image, full_w, full_h, window)
    } else {
        replicate(image, full_w, full_h, window)
    };
    let rgb = grey.as_raw().iter().flat_map(|&v| [v, v, v]).collect();
    RgbImage::from_raw(window.width, window.height, rgb).expect("three bytes per pixel")
}

/// Input range `[edges[i], edges[i + 1])` of output pixels `from..=to` when
/// `n_in` pixels shrink to `n_out`; never empty.
fn edges(n_in: usize, n_out: usize, from: usize, to: usize) -> Vec<usize> {
    (from..=to).map(|o| o * n_in / n_out).collect()
}

/// Shrinks to `w`x`h` by averaging each output pixel's box of input pixels,
/// for the output pixels of `window` only. Written here because `image`'s
/// resampling filters are several times slower than this at the live view's
/// half size, and a box is all a preview needs.
fn box_shrink(image: &GrayImage, w: u32, h: u32, window: PictureWindow) -> GrayImage {
    let iw = image.width() as usize;
    let (x0, y0) = (window.x as usize, window.y as usize);
    let (ww, wh) = (window.width as usize, window.height as usize);
    let xe = edges(iw, w as usize, x0, x0 + ww);
    let ye = edges(image.height() as usize, h as usize, y0, y0 + wh);
    // Only the input columns under the window are summed.
    let (c0, c1) = (xe[0], xe[ww]);
    let src = image.as_raw();
    let mut out = Vec::with_capacity(ww * wh);
    let mut col_sums = vec![0u32; c1 - c0];
    for oy in 0..wh {
        col_sums.iter_mut().for_each(|c| *c = 0);
        for row in src[ye[oy] * iw..ye[oy + 1] * iw].chunks_exact(iw) {
            for (c, &v) in col_sums.iter_mut().zip(&row[c0..c1]) {
                *c += u32::from(v);
            }
        }
        let rows = (ye[oy + 1] - ye[oy]) as u32;
        for ox in 0..ww {
            let (a, b) = (xe[ox] - c0, xe[ox + 1] - c0);
            let n = rows * (b - a) as u32;
            let sum: u32 = col_sums[a..b].iter().sum();
            out.push(((sum + n / 2) / n) as u8);
        }
    }
    GrayImage::from_raw(window.width, window.height, out).expect("w x h bytes")
}

/// Enlarges to `w`x`h` by repeating pixels (output pixel `o` shows input
/// pixel `o * n_in / n_out`), for the output pixels of `window` only.
fn replicate(image: &GrayImage, w: u32, h: u32, window: PictureWindow) -> GrayImage {
    let iw = image.width() as usize;
    let source = |o: u32, n_in: u32, n_out: u32| {
        ((u64::from(o) * u64::from(n_in) / u64::from(n_out)) as usize).min(n_in as usize - 1)
    };
    let xs: Vec<usize> = (window.x..window.x + window.width)
        .map(|o| source(o, image.width(), w))
        .collect();
    let src = image.as_raw();
    let mut out = Vec::with_capacity(xs.len() * window.height as usize);
    for oy in window.y..window.y + window.height {
        let row = &src[source(oy, image.height(), h) * iw..][..iw];
        out.extend(xs.iter().map(|&x| row[x]));
    }
    GrayImage::from_raw(window.width, window.height, out).expect("w x h bytes")
}

/// The nearest whole pixel coordinate, or `None` for a value no picture
/// could hold (not finite, or absurdly far away), so that drawing never
/// overflows.
pub(super) fn whole(v: f64) -> Option<i64> {
    (v.is_finite() && v.abs() < 1e7).then(|| v.round() as i64)
}

/// A window of a picture being drawn on, with the sizes that follow from
/// the whole picture's size. Primitives take coordinates in the whole
/// picture and draw what falls inside the window.
pub(super) struct Canvas {
    /// The window's pixels.
    pub(super) img: RgbImage,
    /// Where the window's top-left pixel lies in the whole picture.
    origin: (i64, i64),
    /// The whole picture's size, so that what is placed (labels) is placed
    /// within the picture, the same whatever the window.
    pub(super) full: (u32, u32),
    /// Image pixels to picture pixels.
    pub(super) scale: f64,
    /// Width of lines (px), and of the gap between a fibre and its outline:
    /// thin enough not to crowd neighbouring fibres at full size, at least
    /// one pixel when scaled down.
    pub(super) line: u32,
    /// Size of one dot of the bitmap font (px), so that text stays legible
    /// when the picture is viewed shrunk to a screen.
    pub(super) dot: u32,
}

impl Canvas {
    /// A canvas over `img`, the pixels of `window` of a `full`-sized picture.
    pub(super) fn new(img: RgbImage, window: PictureWindow, full: (u32, u32), scale: f64) -> Self {
        let short = full.0.min(full.1);
        Canvas {
            img,
            origin: (i64::from(window.x), i64::from(window.y)),
            full,
            scale,
            line: (short / 512).max(1),
            dot: (short / 500).max(1),
        }
    }

    /// Image coordinates (pixel centres on whole numbers) to picture coordinates.
    pub(super) fn map(&self, x: f64, y: f64) -> (f64, f64) {
        ((x + 0.5) * self.scale - 0.5, (y + 0.5) * self.scale - 0.5)
    }

    /// The window's pixels in whole-picture coordinates: `x0..x1`, `y0..y1`.
    pub(super) fn bounds(&self) -> (i64, i64, i64, i64) {
        let (ox, oy) = self.origin;
        (
            ox,
            oy,
            ox + i64::from(self.img.width()),
            oy + i64::from(self.img.height()),
        )
    }

    /// The index (row-major, in the window) of whole-picture pixel (x, y),
    /// if it lies in the window.
    pub(super) fn index(&self, x: i64, y: i64) -> Option<usize> {
        let (x, y) = (x - self.origin.0, y - self.origin.1);
        let w = i64::from(self.img.width());
        (x >= 0 && y >= 0 && x < w && y < i64::from(self.img.height()))
            .then(|| (y * w + x) as usize)
    }

    pub(super) fn put(&mut self, x: i64, y: i64, c: Rgb<u8>) {
        let (x, y) = (x - self.origin.0, y - self.origin.1);
        if x >= 0 && y >= 0 && x < i64::from(self.img.width()) && y < i64::from(self.img.height()) {
            self.img.put_pixel(x as u32, y as u32, c);
        }
    }

    pub(super) fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb<u8>) {
        let (ox, oy) = self.origin;
        let (x0, y0, x1, y1) = (x0 - ox, y0 - oy, x1 - ox, y1 - oy);
        let (w, h) = (i64::from(self.img.width()), i64::from(self.img.height()));
        for y in y0.max(0)..=y1.min(h - 1) {
            for x in x0.max(0)..=x1.min(w - 1) {
                self.img.put_pixel(x as u32, y as u32, c);
            }
        }
    }

    /// A `size`x`size` square centred on (x, y).
    pub(super) fn square(&mut self, x: f64, y: f64, size: u32, c: Rgb<u8>) {
        let (Some(cx), Some(cy)) = (whole(x), whole(y)) else {
            return;
        };
        let lo = -((size as i64 - 1) / 2);
        let hi = size as i64 / 2;
        self.fill_rect(cx + lo, cy + lo, cx + hi, cy + hi, c);
    }

    pub(super) fn disc(&mut self, x: f64, y: f64, r: f64, c: Rgb<u8>) {
        let (Some(cx), Some(cy), Some(ri)) = (whole(x), whole(y), whole(r.ceil())) else {
            return;
        };
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let (px, py) = ((cx + dx) as f64, (cy + dy) as f64);
                if (px - x).powi(2) + (py - y).powi(2) <= r * r + 0.25 {
                    self.put(cx + dx, cy + dy, c);
                }
            }
        }
    }

    /// A line `width` pixels wide, stamped in half-pixel steps.
    pub(super) fn line(&mut self, p: (f64, f64), q: (f64, f64), width: u32, c: Rgb<u8>) {
        let len = ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt();
        if !len.is_finite() || len > 1e6 {
            return;
        }
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            self.square(p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1), width, c);
        }
    }

    pub(super) fn circle(&mut self, cx: f64, cy: f64, r: f64, width: u32, c: Rgb<u8>) {
        if !(r.is_finite() && r > 0.0 && r < 1e6) {
            return;
        }
        let steps = (std::f64::consts::TAU * r * 2.0).ceil().max(8.0) as usize;
        for i in 0..steps {
            let a = i as f64 / steps as f64 * std::f64::consts::TAU;
            self.square(cx + r * a.cos(), cy + r * a.sin(), width, c);
        }
    }

    pub(super) fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: u32, c: Rgb<u8>) {
        for (p, q) in [
            ((x0, y0), (x1, y0)),
            ((x1, y0), (x1, y1)),
            ((x1, y1), (x0, y1)),
            ((x0, y1), (x0, y0)),
        ] {
            self.line(p, q, width, c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shrinking_averages_boxes() {
        let img = GrayImage::from_raw(4, 2, vec![0, 10, 20, 30, 100, 110, 120, 131]).unwrap();
        let all = |w, h| PictureWindow {
            x: 0,
            y: 0,
            width: w,
            height: h,
        };
        assert_eq!(box_shrink(&img, 2, 1, all(2, 1)).as_raw(), &vec![55, 75]);
        assert_eq!(box_shrink(&img, 1, 1, all(1, 1)).as_raw(), &vec![65]);
        // Uneven factors cover every input pixel once.
        let img = GrayImage::from_fn(7, 5, |x, y| image::Luma([(x * 30 + y) as u8]));
        let small = box_shrink(&img, 3, 2, all(3, 2));
        assert_eq!(small.dimensions(), (3, 2));
        assert_eq!(small[(0, 0)].0[0], 16); // x 0..2, y 0..2: mean 15.5, rounded
        assert_eq!(small[(2, 1)].0[0], 153); // x 4..7 (mean 150), y 2..5 (mean 3)
                                             // A window of it is the same pixels.
        let corner = PictureWindow {
            x: 1,
            y: 1,
            width: 2,
            height: 1,
        };
        let part = box_shrink(&img, 3, 2, corner);
        assert_eq!(part.as_raw(), &vec![small[(1, 1)].0[0], small[(2, 1)].0[0]]);
    }

    #[test]
    fn enlarging_repeats_pixels() {
        let img = GrayImage::from_raw(2, 1, vec![10, 20]).unwrap();
        let all = PictureWindow {
            x: 0,
            y: 0,
            width: 5,
            height: 2,
        };
        assert_eq!(
            replicate(&img, 5, 2, all).as_raw(),
            &vec![10, 10, 10, 20, 20, 10, 10, 10, 20, 20]
        );
    }
}
