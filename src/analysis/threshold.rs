//! Binarisation (the paper's section 3.1): one global threshold T, fixed or
//! chosen per image, after an optional inversion for dark fibres on a bright
//! background.
//!
//! The automatic threshold is the **triangle method** (Zack, Rogers & Latt,
//! 1977). Our images are a large, narrow background peak at the dark end and
//! a long, thin tail of bright fibre, ring and trash pixels covering a few per
//! cent of the frame. Otsu's method assumes two classes of comparable size
//! and, on such a histogram, lands inside the background peak or far up the
//! tail depending on how much ring is visible; the triangle method is built
//! for exactly this shape: it draws a line from the background peak to the
//! far end of the histogram and takes the grey level furthest below that
//! line, i.e. the knee where the background peak ends.

use image::GrayImage;

/// The grey-level histogram of an image.
///
/// ```
/// use fibregrasp::analysis::threshold::histogram;
/// let img = image::GrayImage::from_raw(3, 1, vec![0, 7, 7]).unwrap();
/// let h = histogram(&img);
/// assert_eq!((h[0], h[7], h[8]), (1, 2, 0));
/// ```
pub fn histogram(image: &GrayImage) -> [u32; 256] {
    let mut h = [0u32; 256];
    for &v in image.as_raw() {
        h[v as usize] += 1;
    }
    h
}

/// The image with every grey level `v` replaced by `255 − v`: dark fibres on
/// a bright background become bright fibres on a dark one.
///
/// ```
/// use fibregrasp::analysis::threshold::invert;
/// let img = image::GrayImage::from_raw(2, 1, vec![0, 200]).unwrap();
/// assert_eq!(invert(&img).as_raw(), &vec![255, 55]);
/// ```
pub fn invert(image: &GrayImage) -> GrayImage {
    let data = image.as_raw().iter().map(|&v| 255 - v).collect();
    GrayImage::from_raw(image.width(), image.height(), data).expect("same size")
}

/// The triangle threshold of a histogram of bright objects on a dark
/// background: the first grey level counted as foreground.
///
/// The line runs from the histogram's peak to the brightest occupied level;
/// the threshold is one above the level between them whose bin lies furthest
/// below the line. A histogram with a single occupied level gives the level
/// above it (everything is background); the result is always in 1..=255.
///
/// ```
/// use fibregrasp::analysis::threshold::triangle_threshold;
/// // A big dark peak at 10 falling off by 20, and a flat bright tail up to 200.
/// let mut h = [0u32; 256];
/// h[10] = 10_000; h[11] = 5_000; h[12] = 2_000; h[13] = 500; h[14] = 100;
/// for v in 15..=200 { h[v] = 20; }
/// let t = triangle_threshold(&h);
/// assert!((14..=17).contains(&t), "{t}");
/// ```
pub fn triangle_threshold(hist: &[u32; 256]) -> u8 {
    let (peak, &peak_count) = hist
        .iter()
        .enumerate()
        .max_by_key(|&(i, &c)| (c, std::cmp::Reverse(i)))
        .expect("256 bins");
    let Some(last) = (0..256).rev().find(|&i| hist[i] > 0) else {
        return 1;
    };
    if last <= peak || peak_count == 0 {
        return (peak + 1).clamp(1, 255) as u8;
    }
    // Distance below the line (peak, h[peak]) -> (last, h[last]), up to a
    // constant factor: the line's height at i minus h[i].
    let (x0, y0) = (peak as f64, peak_count as f64);
    let (x1, y1) = (last as f64, hist[last] as f64);
    let mut best = peak;
    let mut best_d = f64::NEG_INFINITY;
    for (i, &c) in hist.iter().enumerate().take(last + 1).skip(peak) {
        let line = y0 + (y1 - y0) * (i as f64 - x0) / (x1 - x0);
        let d = line - c as f64;
        if d > best_d {
            best_d = d;
            best = i;
        }
    }
    (best + 1).clamp(1, 255) as u8
}

/// The background grey level: the histogram's mode (the darkest on ties).
pub fn background_level(hist: &[u32; 256]) -> u8 {
    hist.iter()
        .enumerate()
        .max_by_key(|&(i, &c)| (c, std::cmp::Reverse(i)))
        .map(|(i, _)| i as u8)
        .unwrap_or(0)
}

/// The binary image of pixels `>= t`: 255 for foreground, 0 for background.
///
/// ```
/// use fibregrasp::analysis::threshold::binarize;
/// let img = image::GrayImage::from_raw(4, 1, vec![10, 59, 60, 255]).unwrap();
/// assert_eq!(binarize(&img, 60).as_raw(), &vec![0, 0, 255, 255]);
/// ```
pub fn binarize(image: &GrayImage, t: u8) -> GrayImage {
    let data = image
        .as_raw()
        .iter()
        .map(|&v| if v >= t { 255 } else { 0 })
        .collect();
    GrayImage::from_raw(image.width(), image.height(), data).expect("same size")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_on_a_backlit_like_histogram_separates_fibres_from_noise() {
        // Background ~ N(20, 4) on 95 % of pixels, fibres spread over 80..220.
        let mut h = [0u32; 256];
        for (v, bin) in h.iter_mut().enumerate() {
            let z = (v as f64 - 20.0) / 4.0;
            *bin += (950_000.0 * (-0.5 * z * z).exp() / (4.0 * 2.5066)) as u32;
            if (80..=220).contains(&v) {
                *bin += 50_000 / 141;
            }
        }
        let t = triangle_threshold(&h);
        assert!((28..=60).contains(&t), "threshold {t}");
    }

    #[test]
    fn degenerate_histograms_give_valid_thresholds() {
        let mut h = [0u32; 256];
        assert_eq!(triangle_threshold(&h), 1);
        h[0] = 100;
        assert_eq!(triangle_threshold(&h), 1);
        let mut h = [0u32; 256];
        h[255] = 100;
        assert_eq!(triangle_threshold(&h), 255);
    }

    #[test]
    fn inversion_turns_dark_fibres_bright() {
        let img = GrayImage::from_raw(3, 1, vec![250, 30, 250]).unwrap();
        let b = binarize(&invert(&img), 60);
        assert_eq!(b.as_raw(), &vec![0, 255, 0]);
    }
}
