//! The automatic threshold T (`threshold = "auto"`, beyond the paper): a
//! stated number of the background's noise σ above the background, both
//! measured locally, so that it holds where the background is not one
//! narrow peak — vignetting, stray light, faint out-of-focus fibres,
//! specks — where the triangle method (`threshold = "triangle"`,
//! `threshold.rs`) finds its knee in the wrong place.
//!
//! The frame is read in square tiles. In each, the background level is the
//! median and its noise the distance from the median down to the 16th
//! percentile (one σ of a normal noise, read on the dark side, which the
//! bright fibres do not reach). The frame's σ is the median of the tiles'
//! σ; the background T must clear is the 90th percentile of the medians of
//! the tiles that are background (their median below a first T made from
//! the median tile): the brighter parts of an uneven background, not the
//! ring's or a fibre's tiles. T is that level plus `sigmas` σ, and at
//! least `min_contrast` grey levels above it.

use image::GrayImage;

/// What the automatic threshold measured of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseLevel {
    /// The threshold T: the first grey level counted as foreground.
    pub t: u8,
    /// The background level T clears (the 90th percentile of the
    /// background tiles' medians).
    pub background: f64,
    /// The background's noise σ (grey levels).
    pub sigma: f64,
}

/// The tiles' side (px).
const TILE: usize = 64;

/// T for a frame: `sigmas` noise σ above its background, at least
/// `min_contrast` grey levels above it; in 1..=255.
///
/// ```
/// use fibregrasp::analysis::noise_threshold::noise_threshold;
/// // A background of 20 ± 2 with a bright bar: T is about 20 + 6·2.
/// let img = image::GrayImage::from_fn(256, 256, |x, y| {
///     let n = ((x * 7 + y * 13) % 5) as u8; // 0..4: σ about 1.4
///     image::Luma([if (100..104).contains(&x) { 200 } else { 18 + n }])
/// });
/// let l = noise_threshold(&img, 6.0, 4.0);
/// assert!((26..=34).contains(&l.t), "{l:?}");
/// ```
pub fn noise_threshold(image: &GrayImage, sigmas: f64, min_contrast: f64) -> NoiseLevel {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let raw = image.as_raw();
    let mut tiles: Vec<(f64, f64)> = Vec::new();
    let tile = TILE.min(w.max(1)).min(h.max(1));
    let mut y0 = 0;
    while y0 + tile <= h && tile > 0 {
        let mut x0 = 0;
        while x0 + tile <= w {
            let mut hist = [0u32; 256];
            // Every other pixel of every other row: a quarter is plenty.
            for y in (y0..y0 + tile).step_by(2) {
                let row = &raw[y * w + x0..y * w + x0 + tile];
                for &v in row.iter().step_by(2) {
                    hist[v as usize] += 1;
                }
            }
            let n: u32 = hist.iter().sum();
            let med = quantile_of(&hist, n, 0.5);
            let low = quantile_of(&hist, n, 0.1587);
            tiles.push((med, (med - low).max(0.0)));
            x0 += tile;
        }
        y0 += tile;
    }
    if tiles.is_empty() {
        return NoiseLevel {
            t: 1,
            background: 0.0,
            sigma: 0.0,
        };
    }
    let mut sig: Vec<f64> = tiles.iter().map(|t| t.1).collect();
    // 8-bit levels: a σ below half a level is quantisation.
    let sigma = crate::stats::median_in_place(&mut sig).max(0.5);
    let mut meds: Vec<f64> = tiles.iter().map(|t| t.0).collect();
    let mid = crate::stats::median_in_place(&mut meds.clone());
    let first = mid + (sigmas * sigma).max(min_contrast);
    meds.retain(|&m| m < first);
    meds.sort_by(f64::total_cmp);
    let background = crate::stats::quantile(&meds, 0.9).unwrap_or(mid);
    let t = background + (sigmas * sigma).max(min_contrast);
    NoiseLevel {
        t: t.ceil().clamp(1.0, 255.0) as u8,
        background,
        sigma,
    }
}

/// The grey level below which a share `q` of the `n` counts of `hist` lie,
/// interpolated within the bin (bins as unit intervals about their level).
fn quantile_of(hist: &[u32; 256], n: u32, q: f64) -> f64 {
    let target = q * n as f64;
    let mut acc = 0.0;
    for (v, &c) in hist.iter().enumerate() {
        let next = acc + c as f64;
        if next >= target && c > 0 {
            return v as f64 - 0.5 + (target - acc) / c as f64;
        }
        acc = next;
    }
    255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vignetting_and_a_bright_ring_do_not_lift_t_off_the_background() {
        // Background 30 in the middle falling to 15 at the corners, noise
        // ±3, a bright ring band over a fifth of the frame, thin fibres.
        let img = GrayImage::from_fn(640, 512, |x, y| {
            let (dx, dy) = (x as f64 - 320.0, y as f64 - 256.0);
            let r = dx.hypot(dy);
            let bg = 30.0 - 15.0 * (r / 410.0).powi(2);
            let n = (((x * 31 + y * 17) % 7) as f64) - 3.0;
            let v = if (200.0..260.0).contains(&r) {
                220.0
            } else if x % 97 < 3 {
                bg + 60.0
            } else {
                bg + n
            };
            image::Luma([v.clamp(0.0, 255.0) as u8])
        });
        let l = noise_threshold(&img, 6.0, 4.0);
        // Above the brightest background (about 33), well below the fibres (≥ 75).
        assert!((35..=60).contains(&l.t), "{l:?}");
    }
}
