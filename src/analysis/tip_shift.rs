//! Beyond the paper: where the half maximum of a blurred round tip lies.
//!
//! A centreline's end is extended to where the grey level along its
//! tangent falls halfway from the fibre's own level to the background
//! (`centreline.rs`, `inspect/tips.rs`). At a straight edge that is the
//! edge itself, whatever the blur; at a round tip it is not: the blur
//! spreads the tip's light over more dark than an edge's, so the half
//! maximum lies inside the apex, the more so the nearer the tip's radius
//! is to the blur (a tip much wider than the blur is an edge; a line much
//! thinner ends at its half maximum too). Measured on generated fibres
//! with round tips, it shortened every fibre by 0.2–0.3 px per tip.
//!
//! The shift is that of a bar `w` px wide ending in a half disc (radius
//! `w/2`) under a Gaussian blur of σ px, along its axis: the level at `x`
//! beyond the apex is `∫ g_σ(v) Φ((e(v) − x)/σ) dv` over `|v| ≤ w/2`, with
//! `e(v)` the shape's end at height `v`, and the tip is where that is half
//! the bar's own level `∫ g_σ(v) dv`.

use super::blur::phi;

/// How far (px) inside the apex of a round tip of a bar `w` px wide the
/// grey level along its axis falls to half the bar's own, under a blur of
/// σ px: what the half-maximum tip misses.
///
/// ```
/// use fibregrasp::analysis::tip_shift::round_tip_shift;
/// // Much wider than the blur: an edge; much thinner: a line's end.
/// assert!(round_tip_shift(40.0, 1.0) < 0.03);
/// assert!(round_tip_shift(0.05, 1.0) < 0.03);
/// // Between, a fraction of a pixel.
/// let s = round_tip_shift(3.0, 1.0);
/// assert!(s > 0.1 && s < 0.5, "{s}");
/// ```
pub fn round_tip_shift(w: f64, sigma: f64) -> f64 {
    let r = w / 2.0;
    if r <= 0.0 || sigma <= 0.0 || !r.is_finite() || !sigma.is_finite() {
        return 0.0;
    }
    const N: usize = 64;
    // Midpoint rule over the half height v in (0, r) (the tip is symmetric).
    let dv = r / N as f64;
    let rows: Vec<(f64, f64)> = (0..N)
        .map(|k| {
            let v = (k as f64 + 0.5) * dv;
            let g = (-0.5 * (v / sigma).powi(2)).exp();
            (g, -r + (r * r - v * v).sqrt())
        })
        .collect();
    let own: f64 = rows.iter().map(|&(g, _)| g).sum();
    let level = |x: f64| -> f64 { rows.iter().map(|&(g, e)| g * phi((e - x) / sigma)).sum() };
    // At the cap's centre the level is at least half the bar's, at the
    // apex at most: bisect between.
    let (mut lo, mut hi) = (-r, 0.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if level(mid) >= own / 2.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    -0.5 * (lo + hi)
}
