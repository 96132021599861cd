//! The optics' blur, measured on the frame's own fibres, and a fibre's
//! width with the blur taken out (beyond the paper).
//!
//! A fibre seen from above is a bar of even brightness; the optics blur it
//! with (about) a Gaussian of σ. Across the fibre the grey level is then
//! `Φ((x + w/2)/σ) − Φ((x − w/2)/σ)` times its brightness: a bar of width
//! `w` measures a half-maximum width `F(w/σ)·σ` and its edges rise from a
//! quarter to three quarters of the peak over `G(w/σ)·σ`. Both depend on
//! `w/σ` alone, so the ratio of the two, which a profile across any fibre
//! gives, tells `w/σ`, and with it σ ([`sigma_of_profile`]). A thin fibre
//! (w ≲ 2σ) measures about 2.35σ whatever its width, which is why width
//! ratios of thin fibres shrink under blur: [`bar_width`] undoes it.

use std::sync::OnceLock;

/// The standard normal distribution function, by the error function of
/// Abramowitz & Stegun 7.1.26 (error below 1.5·10⁻⁷).
pub(super) fn phi(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-x * x).exp();
    if z >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

/// The blurred bar of width `u` (in units of σ) at `x` (units of σ).
fn bar(u: f64, x: f64) -> f64 {
    phi(x + u / 2.0) - phi(x - u / 2.0)
}

/// Where, beyond the centre, the blurred bar of width `u` falls to `frac`
/// of its peak (units of σ).
fn crossing(u: f64, frac: f64) -> f64 {
    let level = frac * bar(u, 0.0);
    let (mut lo, mut hi) = (0.0, u / 2.0 + 10.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if bar(u, mid) > level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The widest bar of the table (units of σ); wider bars measure their own
/// width and a rise of 1.349σ.
const U_MAX: f64 = 40.0;
/// Table steps per σ of bar width.
const STEPS: f64 = 20.0;

/// Per bar width `u` (σ, in steps of 1/[`STEPS`] up to [`U_MAX`]): its
/// half-maximum width and its edges' rise from 25 % to 75 % (both in σ).
fn table() -> &'static [(f64, f64)] {
    static TABLE: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=(U_MAX * STEPS) as usize)
            .map(|i| {
                // A bar of no width has no profile: the thinnest one's.
                let u = (i as f64 / STEPS).max(1e-3);
                (
                    2.0 * crossing(u, 0.5),
                    crossing(u, 0.25) - crossing(u, 0.75),
                )
            })
            .collect()
    })
}

/// The table's bar width (σ) at which `f` of an entry, increasing with
/// the width, reaches `v`; clamped to the table.
fn invert(v: f64, f: impl Fn((f64, f64)) -> f64) -> f64 {
    let t = table();
    if v <= f(t[0]) {
        return 0.0;
    }
    match (1..t.len()).find(|&i| f(t[i]) >= v) {
        Some(i) => {
            let (a, b) = (f(t[i - 1]), f(t[i]));
            ((i - 1) as f64 + (v - a) / (b - a)) / STEPS
        }
        None => U_MAX,
    }
}

/// The half-maximum width (px) of a bar `w` px wide blurred by σ px.
///
/// ```
/// use fibregrasp::analysis::blur::blurred_width;
/// assert!((blurred_width(10.0, 0.5) - 10.0).abs() < 0.01);
/// // A thin bar measures about 2.35 σ.
/// assert!((blurred_width(0.2, 1.3) - 2.355 * 1.3).abs() < 0.02);
/// ```
pub fn blurred_width(w: f64, sigma: f64) -> f64 {
    if sigma <= 0.0 {
        return w;
    }
    let u = w / sigma;
    if u >= U_MAX {
        return w;
    }
    let t = table();
    let x = u * STEPS;
    let i = (x.floor() as usize).min(t.len() - 2);
    let f = x - i as f64;
    sigma * (t[i].0 + f * (t[i + 1].0 - t[i].0))
}

/// The width (px) of the bar whose half-maximum width under a blur of σ px
/// is `fwhm`: the blur taken out. A width at or below a point's blurred
/// width (2.35σ) gives `floor`, so that noise on a fibre thinner than the
/// blur does not make widths of nothing.
///
/// ```
/// use fibregrasp::analysis::blur::{bar_width, blurred_width};
/// for w in [1.0, 1.6, 3.0, 6.0] {
///     let back = bar_width(blurred_width(w, 1.3), 1.3, 0.0);
///     assert!((back - w).abs() < 0.02, "{w}: {back}");
/// }
/// assert_eq!(bar_width(2.0, 1.3, 0.7), 0.7);
/// ```
pub fn bar_width(fwhm: f64, sigma: f64, floor: f64) -> f64 {
    if sigma <= 0.0 {
        return fwhm.max(floor);
    }
    let v = fwhm / sigma;
    if v >= table().last().map_or(f64::INFINITY, |e| e.0) {
        return fwhm.max(floor);
    }
    (invert(v, |e| e.0) * sigma).max(floor)
}

/// σ (px) of the blur that makes a bar measure a half-maximum width `fwhm`
/// (px) and an edge rise of `rise` (px, 25 % to 75 % of its peak); `None`
/// for figures no blurred bar gives (a rise longer than a point's).
///
/// ```
/// use fibregrasp::analysis::blur::sigma_of_profile;
/// // A wide bar: the rise is 1.349 σ.
/// let s = sigma_of_profile(20.0, 1.349 * 0.9).unwrap();
/// assert!((s - 0.9).abs() < 0.01, "{s}");
/// ```
pub fn sigma_of_profile(fwhm: f64, rise: f64) -> Option<f64> {
    if fwhm <= 0.0 || rise <= 0.0 {
        return None;
    }
    let t = table();
    let ratio = rise / fwhm;
    // The ratio falls from a point's (0.385) as the bar widens.
    if ratio > t[0].1 / t[0].0 + 0.02 {
        return None;
    }
    let u = invert(-ratio, |e| -e.1 / e.0);
    let i = ((u * STEPS).round() as usize).min(t.len() - 1);
    Some(rise / t[i].1)
}

/// One profile across a fibre at centreline point `p` along the unit normal
/// `nrm`: its half-maximum width and its edges' mean rise from 25 % to 75 %
/// of the peak (px), searched `reach` px to either side in quarter-pixel
/// steps, the peak the brightest sample within `peak_reach`; `None` where a
/// side does not fall to a quarter, or rises again before it does (a
/// neighbour), or the peak stands less than `contrast` above the
/// background.
pub fn edge_profile(
    p: [f64; 2],
    nrm: [f64; 2],
    sample: impl Fn([f64; 2]) -> f64,
    background: f64,
    contrast: f64,
    peak_reach: f64,
    reach: f64,
) -> Option<(f64, f64)> {
    const STEP: f64 = 0.25;
    let k = (reach / STEP).ceil() as i64;
    let kp = ((peak_reach / STEP).ceil() as i64).min(k);
    let vals: Vec<f64> = (-k..=k)
        .map(|j| {
            let t = j as f64 * STEP;
            sample([p[0] + t * nrm[0], p[1] + t * nrm[1]]) - background
        })
        .collect();
    let mut top = k;
    for j in k - kp..=k + kp {
        if vals[j as usize] > vals[top as usize] {
            top = j;
        }
    }
    let peak = vals[top as usize];
    if peak < contrast {
        return None;
    }
    // Each side's edge: where it first falls below half the peak, then
    // the rise about it, from the last sample at three quarters before it
    // (inwards) to the first below a quarter after it (outwards), so that
    // the fibre's own texture inside does not count. Positions in samples
    // from the centre, interpolated.
    let cross = |j: i64, next: i64, level: f64| -> f64 {
        let (u, v) = (vals[j as usize], vals[next as usize]);
        let f = if u != v { (u - level) / (u - v) } else { 0.0 };
        (j - k) as f64 + (next - j) as f64 * f
    };
    let side = |dir: i64| -> Option<(f64, f64)> {
        let inside = |j: i64| (0..=2 * k).contains(&j);
        let (mut j, mut low) = (top, peak);
        while vals[(j + dir) as usize] >= 0.5 * peak {
            j += dir;
            low = low.min(vals[j as usize]);
            // Down and up again by a fifth of the peak: a second fibre.
            if !inside(j + dir) || vals[j as usize] > low + 0.2 * peak {
                return None;
            }
        }
        let half = cross(j, j + dir, 0.5 * peak);
        let mut a = j;
        while vals[a as usize] < 0.75 * peak {
            a -= dir;
            if a == top {
                break;
            }
        }
        let q3 = cross(a, a + dir, 0.75 * peak);
        let mut b = j + dir;
        while vals[b as usize] >= 0.25 * peak {
            if !inside(b + dir) || vals[(b + dir) as usize] > vals[b as usize] + 0.1 * peak {
                return None;
            }
            b += dir;
        }
        let q1 = cross(b - dir, b, 0.25 * peak);
        Some((half, (q1 - q3).abs()))
    };
    let mut rise = 0.0;
    let mut edges = [0.0; 2];
    for (s, dir) in [(0, -1i64), (1, 1)] {
        let (h, r) = side(dir)?;
        rise += r * STEP / 2.0;
        edges[s] = h * STEP;
    }
    Some((edges[1] - edges[0], rise))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blur_of_drawn_bars_is_found_from_their_profiles() {
        // Bars of 1.5–8 px blurred by σ 0.8–1.5, sampled as the analysis
        // samples them.
        for &sigma in &[0.8, 1.0, 1.3, 1.5] {
            for &w in &[1.5, 2.5, 4.0, 8.0] {
                let f = |q: [f64; 2]| 10.0 + 150.0 * bar(w / sigma, (q[1] - 20.0) / sigma);
                let (fwhm, rise) =
                    edge_profile([5.0, 20.0], [0.0, 1.0], f, 10.0, 5.0, 3.0, 12.0).unwrap();
                assert!((fwhm - blurred_width(w, sigma)).abs() < 0.05, "{w} {sigma}");
                let s = sigma_of_profile(fwhm, rise).unwrap();
                // A bar thinner than the blur tells σ less well.
                let tol = if w <= 2.0 * sigma { 0.15 } else { 0.05 };
                assert!((s - sigma).abs() < tol * sigma, "w {w} σ {sigma}: {s}");
            }
        }
    }

    #[test]
    fn a_neighbour_beside_the_edge_gives_no_profile() {
        let f = |q: [f64; 2]| 10.0 + 150.0 * bar(3.0, q[1] - 20.0) + 150.0 * bar(3.0, q[1] - 24.5);
        assert!(edge_profile([5.0, 20.0], [0.0, 1.0], f, 10.0, 5.0, 2.0, 12.0).is_none());
    }
}
