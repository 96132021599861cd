//! The width profile along a fibre's centreline, and the double-width test
//! that catches two fibres lying side by side (beyond the paper).
//!
//! The width at a centreline point is twice its Euclidean distance to the
//! nearest background pixel centre, less one pixel (the boundary lies half a
//! pixel before the first background centre on either side): a band n pixels
//! thick measures n. The distance is the Euclidean distance transform,
//! evaluated exactly, but only at the centreline's points, by searching
//! square rings of pixels outwards until no nearer background can exist;
//! a full transform of the blob's window would cost more and give nothing
//! more.
//!
//! Two fibres lying side by side, or twisted round each other, along part of
//! their length thin to a single skeleton line without a branch point; what
//! gives them away is a stretch of about double width. A stretch at least
//! `min_len` long that is `ratio` times wider than the median — or, when the
//! pair covers most of the object, `ratio` times narrower — marks the object
//! as more than one fibre.

/// Distance from `c` (buffer coordinates, pixel centres on integers) to the
/// nearest unset pixel centre of a row-major buffer; outside counts as unset.
///
/// ```
/// use fibregrasp::analysis::width::distance_to_background;
/// // A 5-row band: from its middle row the background is 3 rows away.
/// let (w, h) = (9, 7);
/// let b: Vec<u8> = (0..w * h).map(|i| ((1..6).contains(&(i / w))) as u8).collect();
/// assert_eq!(distance_to_background(&b, w, h, [4.0, 3.0]), 3.0);
/// ```
pub fn distance_to_background(buf: &[u8], w: usize, h: usize, c: [f64; 2]) -> f64 {
    let (cx, cy) = (c[0].round() as i64, c[1].round() as i64);
    let unset = |x: i64, y: i64| {
        x < 0 || y < 0 || x >= w as i64 || y >= h as i64 || buf[y as usize * w + x as usize] == 0
    };
    let d = |x: i64, y: i64| (x as f64 - c[0]).hypot(y as f64 - c[1]);
    let mut best = f64::INFINITY;
    let limit = (w.max(h) + 1) as i64;
    for k in 0..=limit {
        // Pixels in ring k are at least k − 0.5 away.
        if best <= k as f64 - 0.5 {
            break;
        }
        if k == 0 {
            if unset(cx, cy) {
                best = best.min(d(cx, cy));
            }
            continue;
        }
        for t in -k..=k {
            for (x, y) in [
                (cx + t, cy - k),
                (cx + t, cy + k),
                (cx - k, cy + t),
                (cx + k, cy + t),
            ] {
                if unset(x, y) {
                    best = best.min(d(x, y));
                }
            }
        }
    }
    best
}

/// The width (px) at each point.
pub fn width_profile(buf: &[u8], w: usize, h: usize, pts: &[[f64; 2]]) -> Vec<f64> {
    pts.iter()
        .map(|&p| (2.0 * distance_to_background(buf, w, h, p) - 1.0).max(0.0))
        .collect()
}

/// The median (mean of the middle two for an even count); `None` if empty.
///
/// ```
/// use fibregrasp::analysis::width::median;
/// assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
/// assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
/// assert_eq!(median(&[]), None);
/// ```
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    })
}

/// Whether the profile (samples `spacing` px apart) has a stretch of at
/// least `min_len` px that is at least `ratio` × the median wide, or at most
/// the median / `ratio`.
///
/// ```
/// use fibregrasp::analysis::width::has_double_width;
/// let mut p = vec![3.0; 100];
/// for v in &mut p[40..60] { *v = 6.0; }
/// assert!(has_double_width(&p, 1.0, 1.6, 15.0));
/// assert!(!has_double_width(&p, 1.0, 1.6, 25.0));
/// assert!(!has_double_width(&vec![3.0; 100], 1.0, 1.6, 15.0));
/// ```
pub fn has_double_width(profile: &[f64], spacing: f64, ratio: f64, min_len: f64) -> bool {
    let Some(med) = median(profile) else {
        return false;
    };
    let stretch = |pred: &dyn Fn(f64) -> bool| {
        let mut run = 0usize;
        for &v in profile {
            if pred(v) {
                run += 1;
                if run as f64 * spacing >= min_len {
                    return true;
                }
            } else {
                run = 0;
            }
        }
        false
    };
    stretch(&|v| v >= ratio * med) || stretch(&|v| v * ratio <= med)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_is_exact_against_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let (w, h) = (rng.gen_range(1..15), rng.gen_range(1..15));
            let b: Vec<u8> = (0..w * h).map(|_| rng.gen_bool(0.8) as u8).collect();
            let c = [rng.gen_range(0.0..w as f64), rng.gen_range(0.0..h as f64)];
            let mut want = f64::INFINITY;
            for y in -1..=h as i64 {
                for x in -1..=w as i64 {
                    let inside = x >= 0 && y >= 0 && x < w as i64 && y < h as i64;
                    if !inside || b[y as usize * w + x as usize] == 0 {
                        want = want.min((x as f64 - c[0]).hypot(y as f64 - c[1]));
                    }
                }
            }
            assert!((distance_to_background(&b, w, h, c) - want).abs() < 1e-12);
        }
    }

    #[test]
    fn a_band_of_n_rows_measures_n() {
        for n in 1..8usize {
            let (w, h) = (20, n + 4);
            let b: Vec<u8> = (0..w * h)
                .map(|i| ((2..2 + n).contains(&(i / w))) as u8)
                .collect();
            let mid = 2.0 + (n as f64 - 1.0) / 2.0;
            let p = width_profile(&b, w, h, &[[10.0, mid.floor()]]);
            // The skeleton sits on a pixel row; for even n that is half a
            // pixel off the middle.
            let want = if n % 2 == 1 { n as f64 } else { n as f64 - 1.0 };
            assert_eq!(p[0], want, "n = {n}");
        }
    }
}
