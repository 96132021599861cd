//! Sub-pixel reads of the grey image: the bilinear interpolation with which
//! the centroid, the widths and the tips sample across and along a fibre.
//!
//! Every fibre's inspection reads the image some tens of thousands of times
//! here, so the read is made cheap: inside the image (all but the last row
//! and column, which is nearly every read) the four pixels are read without
//! bounds tests and the floor is a truncation, which on the baseline x86_64
//! target is one instruction where `f64::floor` is a call into libm. The
//! arithmetic is that of the general case, term by term, so every value is
//! the same to the bit (a test compares the two).

use image::GrayImage;

/// Bilinear interpolation of a grey image at `p` (pixel centres on
/// integers); pixels outside the image read as 0.
///
/// ```
/// use fibregrasp::analysis::sample::bilinear;
/// let img = image::GrayImage::from_raw(2, 2, vec![0, 100, 50, 150]).unwrap();
/// assert_eq!(bilinear(&img, [0.5, 0.0]), 50.0);
/// assert_eq!(bilinear(&img, [0.5, 0.5]), 75.0);
/// // Half-way to the pixel beyond the last column, which reads as 0.
/// assert_eq!(bilinear(&img, [1.5, 0.0]), 50.0);
/// ```
#[inline]
pub fn bilinear(img: &GrayImage, p: [f64; 2]) -> f64 {
    let (w, h) = (img.width() as usize, img.height() as usize);
    // False for NaN, and for an image less than two pixels wide or high.
    let inside = p[0] >= 0.0
        && p[1] >= 0.0
        && p[0] < w.saturating_sub(1) as f64
        && p[1] < h.saturating_sub(1) as f64;
    if !inside {
        return bilinear_checked(img, p);
    }
    // p ≥ 0: truncation is the floor.
    let (x, y) = (p[0] as usize, p[1] as usize);
    let (tx, ty) = (p[0] - x as f64, p[1] - y as f64);
    let raw = img.as_raw();
    let i = y * w + x;
    let (a, b) = (raw[i] as f64, raw[i + 1] as f64);
    let (c, d) = (raw[i + w] as f64, raw[i + w + 1] as f64);
    let top = a * (1.0 - tx) + b * tx;
    let bot = c * (1.0 - tx) + d * tx;
    top * (1.0 - ty) + bot * ty
}

/// [`bilinear`] anywhere, each of the four pixels tested against the image.
fn bilinear_checked(img: &GrayImage, p: [f64; 2]) -> f64 {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (fx, fy) = (p[0].floor(), p[1].floor());
    let (tx, ty) = (p[0] - fx, p[1] - fy);
    let (x, y) = (fx as i64, fy as i64);
    let raw = img.as_raw();
    let at = |x: i64, y: i64| -> f64 {
        if x < 0 || y < 0 || x >= w || y >= h {
            0.0
        } else {
            raw[(y * w + x) as usize] as f64
        }
    };
    let top = at(x, y) * (1.0 - tx) + at(x + 1, y) * tx;
    let bot = at(x, y + 1) * (1.0 - tx) + at(x + 1, y + 1) * tx;
    top * (1.0 - ty) + bot * ty
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_fast_read_is_the_checked_one_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..50 {
            let (w, h) = (rng.gen_range(1..12u32), rng.gen_range(1..12u32));
            let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.gen()]));
            for _ in 0..400 {
                // Inside, on the last row and column, and beyond every edge.
                let p = [
                    rng.gen_range(-2.0..w as f64 + 1.0),
                    rng.gen_range(-2.0..h as f64 + 1.0),
                ];
                let (fast, checked) = (bilinear(&img, p), bilinear_checked(&img, p));
                assert_eq!(fast.to_bits(), checked.to_bits(), "{w}x{h} at {p:?}");
            }
            // Whole and half pixels, where truncation and floor meet.
            for y in 0..2 * h + 2 {
                for x in 0..2 * w + 2 {
                    let p = [x as f64 / 2.0 - 0.5, y as f64 / 2.0 - 0.5];
                    assert_eq!(
                        bilinear(&img, p).to_bits(),
                        bilinear_checked(&img, p).to_bits()
                    );
                }
            }
        }
        let img = GrayImage::from_fn(4, 4, |x, y| image::Luma([(x * 16 + y) as u8]));
        assert!(bilinear(&img, [f64::NAN, 1.0]).is_nan());
    }
}
