//! The width profile along a fibre's centreline, and the double-width test
//! that catches two fibres lying side by side (beyond the paper).
//!
//! Two widths are measured. The coarse one is the Euclidean distance
//! transform of the closed blob at the centreline's points: twice the
//! distance to the nearest background pixel centre, less one pixel (the
//! boundary lies half a pixel before the first background centre on either
//! side), so a band n pixels thick measures n; it is evaluated exactly, but
//! only at the centreline's points, by searching square rings of pixels
//! outwards until no nearer background can exist. It sets the reach of the
//! later stages. The fine one, [`half_max_widths`], is the full width at
//! half maximum of the grey level across the fibre, to a fraction of a pixel
//! and independent of the fibre's brightness: the double-width test and the
//! reported `width_um` use it.
//!
//! Two fibres lying side by side, or twisted round each other, along part of
//! their length thin to a single skeleton line without a branch point; what
//! gives them away is a stretch of about double width. A stretch at least
//! `min_len` long whose median width is `ratio` times the object's median —
//! or, when the pair covers most of the object, `ratio` times narrower — or
//! wider than any single fibre marks the object as more than one fibre.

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
    // The rings are searched by squared distance and only the nearest pixel's
    // distance is taken (`hypot`, as exact as before): a `hypot` per unset
    // pixel was a fifth of this function's instructions and about 0.5 ms of
    // a benchmark frame's analysis, as it waits on its division.
    let offset = |x: i64, y: i64| (x as f64 - c[0], y as f64 - c[1]);
    let (mut best, mut nearest) = (f64::INFINITY, None);
    let limit = (w.max(h) + 1) as i64;
    for k in 0..=limit {
        // Pixels in ring k are at least k − 0.5 away.
        let near = (k as f64 - 0.5).max(0.0);
        if best <= near * near {
            break;
        }
        let mut visit = |x: i64, y: i64| {
            if unset(x, y) {
                let (dx, dy) = offset(x, y);
                let d2 = dx * dx + dy * dy;
                if d2 < best {
                    (best, nearest) = (d2, Some((dx, dy)));
                }
            }
        };
        if k == 0 {
            visit(cx, cy);
            continue;
        }
        for t in -k..=k {
            visit(cx + t, cy - k);
            visit(cx + t, cy + k);
            visit(cx - k, cy + t);
            visit(cx + k, cy + t);
        }
    }
    nearest.map_or(f64::INFINITY, |(dx, dy)| dx.hypot(dy))
}

/// The width (px) at each point.
pub fn width_profile(buf: &[u8], w: usize, h: usize, pts: &[[f64; 2]]) -> Vec<f64> {
    pts.iter()
        .map(|&p| (2.0 * distance_to_background(buf, w, h, p) - 1.0).max(0.0))
        .collect()
}

/// The width (px) of the fibre at each point of a smoothed centreline,
/// measured across it in the grey image: the full width at half maximum of
/// the grey-level profile along the normal (taken over ±[`NORMAL_SPAN`]
/// points). The maximum is the brightest sample within `peak_reach` px of
/// the point; from it the profile is followed outwards on each side to where
/// it first falls below halfway between that maximum and `background`,
/// searched up to `reach` px in quarter-pixel steps (bilinear samples) and
/// interpolated linearly; a dip below half that stays at or above `floor`
/// (the threshold: still the blob) does not end it, so two fibres side by
/// side with a darker line between them measure as one wide object. A point
/// with no signal above the background measures 0; a side that never falls
/// below half measures to `reach`. Returned with the widths: each point's
/// maximum (the background where there is no signal), which tells a dim
/// stretch from a bright one.
///
/// Why not the distance transform or the thresholded width: the distance
/// transform is an integer number of pixels (a fibre 3.9 px wide measures 3
/// or 5 depending on how its edges fall on the pixel grid, so a single
/// fibre near the pixel axes shows "double-width" stretches), and the width
/// of the thresholded fibre grows with its brightness (blur spreads a bright
/// fibre further above the threshold), which varies along a fibre with its
/// birefringence. The half-maximum width is the fibre's own width to a
/// fraction of a pixel, whatever its brightness and direction, for fibres
/// wider than the blur.
///
/// ```
/// use fibregrasp::analysis::width::half_max_widths;
/// // A bar 4.4 px wide along x (axis y = 5.3) on a background of 10.
/// let f = |p: [f64; 2]| 10.0 + 150.0 * (2.7 - (p[1] - 5.3).abs()).clamp(0.0, 1.0);
/// let pts: Vec<[f64; 2]> = (0..10).map(|x| [x as f64, 5.0]).collect();
/// let (w, peaks) = half_max_widths(&pts, f, 10.0, 60.0, 2.0, 8.0);
/// assert!(w.iter().all(|&v| (v - 4.4).abs() < 0.05), "{w:?}");
/// assert!(peaks.iter().all(|&v| v == 160.0), "{peaks:?}");
/// // Two such bars side by side with a dip between them (above `floor`).
/// let g = |p: [f64; 2]| f(p).max(f([p[0], p[1] - 4.0])) - if (p[1] - 7.3).abs() < 0.5 { 40.0 } else { 0.0 };
/// let (w, _) = half_max_widths(&pts, g, 10.0, 60.0, 3.0, 12.0);
/// assert!(w.iter().all(|&v| (v - 8.4).abs() < 0.05), "{w:?}");
/// ```
pub fn half_max_widths(
    pts: &[[f64; 2]],
    sample: impl Fn([f64; 2]) -> f64,
    background: f64,
    floor: f64,
    peak_reach: f64,
    reach: f64,
) -> (Vec<f64>, Vec<f64>) {
    let (edges, peaks) = half_max_edges(pts, sample, background, floor, peak_reach, reach);
    (edges.iter().map(|[l, r]| r - l).collect(), peaks)
}

/// [`half_max_widths`]' two edges at each point: the signed offsets (px)
/// along the point's normal of its left and right half-maximum crossings
/// (`[0, 0]` where no peak stands above the background).
pub fn half_max_edges(
    pts: &[[f64; 2]],
    sample: impl Fn([f64; 2]) -> f64,
    background: f64,
    floor: f64,
    peak_reach: f64,
    reach: f64,
) -> (Vec<[f64; 2]>, Vec<f64>) {
    const STEP: f64 = 0.25;
    let n = pts.len();
    let k = (reach / STEP).ceil() as i64;
    let kp = ((peak_reach / STEP).ceil() as i64).min(k).max(0);
    // Sample j of the normal is at (j − k)·STEP; samples are read only as
    // the search reaches them (the peak's neighbourhood, then outwards to
    // each edge), most of the reach beyond the edges never is.
    let mut vals = vec![0.0; (2 * k + 1).max(0) as usize];
    let mut out = Vec::with_capacity(n);
    let mut peaks = Vec::with_capacity(n);
    for i in 0..n {
        let (a, b) = (
            pts[i.saturating_sub(NORMAL_SPAN)],
            pts[(i + NORMAL_SPAN).min(n - 1)],
        );
        let l = (b[0] - a[0]).hypot(b[1] - a[1]);
        if l <= 0.0 {
            out.push([0.0, 0.0]);
            peaks.push(background);
            continue;
        }
        let (p, nrm) = (pts[i], [-(b[1] - a[1]) / l, (b[0] - a[0]) / l]);
        let at = |j: i64| {
            let t = (j - k) as f64 * STEP;
            sample([p[0] + t * nrm[0], p[1] + t * nrm[1]])
        };
        // Samples lo..=hi have been read.
        let (mut lo, mut hi) = (k - kp, k + kp);
        for j in lo..=hi {
            vals[j as usize] = at(j);
        }
        // The brightest sample near the point (the first of equals).
        let mut top = k;
        for j in k - kp..=k + kp {
            if vals[j as usize] > vals[top as usize] {
                top = j;
            }
        }
        let peak = vals[top as usize];
        if peak <= background {
            out.push([0.0, 0.0]);
            peaks.push(background);
            continue;
        }
        peaks.push(peak);
        let half = (peak + background) / 2.0;
        // Walk on through samples at or above `floor` (still the blob), so
        // that a dip below half between two fibres side by side does not
        // end the width; the edge is the last half crossing.
        let floor = floor.min(half);
        let mut side = |dir: i64| -> f64 {
            let (mut j, mut last) = (top, top);
            loop {
                let next = j + dir;
                if next < 0 || next > 2 * k {
                    break;
                }
                if next < lo || next > hi {
                    // One step beyond what has been read (the walk is
                    // contiguous from the peak).
                    vals[next as usize] = at(next);
                    lo = lo.min(next);
                    hi = hi.max(next);
                }
                if vals[next as usize] < floor {
                    break;
                }
                if vals[next as usize] >= half {
                    last = next;
                }
                j = next;
            }
            // Read: last + dir is at most where the walk stopped.
            let next = last + dir;
            if next < 0 || next > 2 * k {
                return (last - k) as f64 * STEP;
            }
            let (u, v) = (vals[last as usize], vals[next as usize]);
            let f = if v < half { (u - half) / (u - v) } else { 0.0 };
            (last as f64 + dir as f64 * f - k as f64) * STEP
        };
        let right = side(1);
        out.push([side(-1), right]);
    }
    (out, peaks)
}

/// Points on either side over which [`half_max_widths`] takes the normal.
pub const NORMAL_SPAN: usize = 2;

/// The rule of [`has_double_width`], in pixels.
#[derive(Debug, Clone, Copy)]
pub struct DoubleWidth {
    /// How many times wider (or narrower) a stretch must be.
    pub ratio: f64,
    /// The stretch compared with the profile's median (px).
    pub min_len: f64,
    /// Each of two adjacent stretches compared with each other (px); 0: off.
    pub step_len: f64,
    /// How many times wider one of two adjacent stretches must be, where the
    /// narrower one is not dim (see [`TWIST_PEAK_FRACTION`]).
    pub step_ratio: f64,
    /// No single fibre is wider (px).
    pub max_width: f64,
    /// The longest twist (px): a narrow stretch no longer than this with
    /// the width as wide on both sides is filled before the tests
    /// ([`super::width_shape::fill_dips`]); 0: off.
    pub twist_len: f64,
    /// The shortest side of a dip (px): a stretch wider than the dip must
    /// be at least this long on each side of it.
    pub flank_len: f64,
    /// The longest a change of width takes (px) where one fibre of a pair
    /// ends (its partner's rounded tip, blurred): a stretch or a step whose
    /// every change into it is slower is the fibre's own wandering width
    /// ([`super::width_shape::transition`]); 0: any change counts.
    pub edge_len: f64,
    /// The widest a single fibre's own width goes (px): dips are filled,
    /// and slow changes are the fibre's own, only up to this width; wider,
    /// a slow change is a pair twisted round each other.
    pub one_fibre_max: f64,
}

/// A stretch whose peak grey level is below this fraction of its
/// neighbour's is dim: a fibre twisted edge-on, which is narrower *and*
/// darker there. The step test asks `ratio`, not `step_ratio`, of a dim
/// narrow stretch. Where one fibre of a pair ends, the fibre going on alone
/// keeps its own brightness; the pair beside it is no darker.
pub const TWIST_PEAK_FRACTION: f64 = 0.6;

/// Whether a width profile (samples `spacing` px apart, `peaks` the grey
/// levels the widths were measured from) shows more than one fibre:
/// - a window of `min_len` px along it whose median width is at least
///   `ratio` times the profile's median, or at most the median / `ratio`
///   (the pair covers most of the object and one fibre goes on alone);
/// - two adjacent windows of `step_len` px whose median widths differ by
///   `step_ratio` (by `ratio` where the narrow one is dim): where one fibre
///   of a pair ends, the width steps and stays there, whether the object's
///   median is the pair's width, the single fibre's, or in between;
/// - or a window of `min_len` px wider than `max_width`, which no single
///   fibre is.
///
/// Medians over windows rather than single samples, so that a few noisy
/// samples do not make a stretch; a window's median is wide when more than
/// half of it is. A single fibre's own width varies slowly, and where it is
/// twisted it is dim as well as narrow.
///
/// ```
/// use fibregrasp::analysis::width::{has_double_width, DoubleWidth};
/// let rule = DoubleWidth { ratio: 1.6, min_len: 15.0, step_len: 0.0, step_ratio: 1.4, max_width: 10.0,
///     twist_len: 0.0, flank_len: 0.0, edge_len: 0.0, one_fibre_max: 0.0 };
/// let bright = vec![150.0; 100];
/// let mut p = vec![3.0; 100];
/// for v in &mut p[40..60] { *v = 6.0; }
/// assert!(has_double_width(&p, &bright, 1.0, &rule));
/// assert!(!has_double_width(&p, &bright, 1.0, &DoubleWidth { min_len: 45.0, ..rule }));
/// assert!(!has_double_width(&vec![3.0; 100], &bright, 1.0, &rule));
/// // Uniformly wider than any single fibre.
/// assert!(has_double_width(&vec![9.0; 100], &bright, 1.0, &DoubleWidth { max_width: 8.0, ..rule }));
/// // A pair along half the object: the median is neither width, only the
/// // step between the halves shows it.
/// let half: Vec<f64> = (0..100).map(|i| if i < 50 { 3.0 } else { 4.5 }).collect();
/// let step = DoubleWidth { step_len: 20.0, ..rule };
/// assert!(!has_double_width(&half, &bright, 1.0, &rule));
/// assert!(has_double_width(&half, &bright, 1.0, &step));
/// // The same step where the narrow half is dim (a twist) takes `ratio`.
/// let dim: Vec<f64> = (0..100).map(|i| if i < 50 { 80.0 } else { 150.0 }).collect();
/// assert!(!has_double_width(&half, &dim, 1.0, &step));
/// let wide: Vec<f64> = (0..100).map(|i| if i < 50 { 3.0 } else { 5.0 }).collect();
/// assert!(has_double_width(&wide, &dim, 1.0, &step));
/// ```
pub fn has_double_width(profile: &[f64], peaks: &[f64], spacing: f64, rule: &DoubleWidth) -> bool {
    width_failure(profile, peaks, spacing, rule).is_some()
}

/// Which of [`has_double_width`]'s tests a profile failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WidthTest {
    /// A window `ratio` times the profile's median.
    Double,
    /// A window at most the median / `ratio`.
    Narrow,
    /// Two adjacent windows `step_ratio` (or `ratio`) apart.
    Step,
    /// A width step of a thin object with its brightness stepping at the
    /// same place ([`super::pair_end`]).
    PairEnd,
    /// A window wider than `max_width`.
    OverMax,
    /// One edge stepping out and staying while the other goes straight on
    /// ([`super::edge_step`]).
    EdgeStep,
}

/// The first failing stretch of [`width_failure`], the evidence of `overlapping`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WidthFailure {
    /// The test it failed.
    pub test: WidthTest,
    /// First and last sample of the failing stretch (inclusive): the
    /// centres of the windows that fail the same test one after another, or
    /// of the windows about the wider one of a step that stay nearer its
    /// width than the narrower one's.
    pub stretch: [usize; 2],
    /// The window's median width (px): the first failing window's, or the
    /// wider window's of a step.
    pub width: f64,
    /// What was held against the limit: the ratio of the window's median to
    /// the profile's (`Double`, `Narrow`), of the wider window to the
    /// narrower (`Step`), or the width in px (`OverMax`).
    pub value: f64,
    /// The limit it passed: `ratio`, 1/`ratio`, `step_ratio` (or `ratio` for
    /// a dim narrow window), or `max_width` (px).
    pub limit: f64,
    /// The profile's median width (px), or the narrower window's for a step.
    pub reference: f64,
}

/// [`has_double_width`] with the evidence: the first test failed, where,
/// and by how much; `None` when the profile shows one fibre. The search
/// stops at the first failure, as [`has_double_width`] does; the stretch is
/// then followed on over the windows that fail the same test.
pub fn width_failure(
    profile: &[f64],
    peaks: &[f64],
    spacing: f64,
    rule: &DoubleWidth,
) -> Option<WidthFailure> {
    let samples = |len: f64| ((len / spacing.max(1e-9)).round() as usize).max(1);
    // A twist is a dip: filled before the tests look.
    let filled;
    let profile: &[f64] = if rule.twist_len > 0.0 {
        filled = super::width_shape::fill_dips(
            profile,
            samples(rule.flank_len),
            samples(rule.twist_len),
            rule.one_fibre_max,
        );
        &filled
    } else {
        profile
    };
    let med = crate::stats::median(profile)?;
    let mut buf = Vec::new();
    let mut window_median = |w: &[f64]| -> f64 {
        buf.clear();
        buf.extend_from_slice(w);
        crate::stats::median_in_place(&mut buf)
    };
    // Lightly smoothed, for how fast the width changes.
    let smooth: Vec<f64> = if rule.edge_len > 0.0 {
        let len = profile.len();
        (0..len)
            .map(|k| {
                let mut w = [
                    profile[k.saturating_sub(1)],
                    profile[k],
                    profile[(k + 1).min(len - 1)],
                ];
                crate::stats::median_in_place(&mut w)
            })
            .collect()
    } else {
        Vec::new()
    };
    let edge = rule.edge_len / spacing.max(1e-9);
    // Whether the change from `inside` to `outside`, walking from `from`
    // along `dir`, is as fast as a partner's end (always, with no rule).
    let abrupt = |from: usize, dir: isize, inside: f64, outside: f64| -> Option<bool> {
        if rule.edge_len <= 0.0 || inside.max(outside) > rule.one_fibre_max {
            return Some(true);
        }
        super::width_shape::transition(&smooth, from, dir, inside, outside)
            .map(|t| t as f64 <= edge)
    };
    let ratio = rule.ratio;
    let n = samples(rule.min_len);
    let test_of = |m: f64| {
        if m >= ratio * med {
            Some(WidthTest::Double)
        } else if m * ratio <= med {
            Some(WidthTest::Narrow)
        } else if m > rule.max_width {
            Some(WidthTest::OverMax)
        } else {
            None
        }
    };
    // A narrow window whose peak is dim against the object's is a stretch
    // twisted edge-on, narrower and darker, not one fibre going on alone
    // (which is as bright as itself beside the pair). The peak of the
    // window's narrow samples (those at most its median): a window that
    // fails by a hair is half narrow, and the other half's peak is not the
    // twist's.
    let peak_med = if peaks.len() == profile.len() {
        crate::stats::median(peaks)
    } else {
        None
    };
    let mut pbuf = Vec::new();
    let mut narrow_peak = |i: usize, len: usize, m: f64| -> f64 {
        pbuf.clear();
        pbuf.extend((i..i + len).filter(|&k| profile[k] <= m).map(|k| peaks[k]));
        crate::stats::median_in_place(&mut pbuf)
    };
    let c = (n - 1) / 2;
    let mut i = 0;
    while profile.len() >= n && i + n <= profile.len() {
        let m = window_median(&profile[i..i + n]);
        let Some(test) = test_of(m) else {
            i += 1;
            continue;
        };
        if test == WidthTest::Narrow
            && peak_med.is_some_and(|pm| narrow_peak(i, n, m) < TWIST_PEAK_FRACTION * pm)
        {
            i += 1;
            continue;
        }
        // Follow the stretch on while the windows fail the same way.
        let mut last = i;
        while last + 1 + n <= profile.len()
            && test_of(window_median(&profile[last + 1..last + 1 + n])) == Some(test)
        {
            last += 1;
        }
        // A narrow stretch begins or ends where a partner does, abruptly,
        // at least on one side within the profile. (Not so a wide one: a
        // pair twisted round each other widens and narrows as slowly as
        // the twist.)
        if test == WidthTest::Narrow {
            let start = (i > 0).then(|| abrupt(i + c, -1, m, med));
            let end = (last + n < profile.len()).then(|| abrupt(last + c, 1, m, med));
            let interior = start.is_some() || end.is_some();
            let sharp = start.flatten() == Some(true) || end.flatten() == Some(true);
            if interior && !sharp {
                i = last + 1;
                continue;
            }
        }
        let (value, limit) = match test {
            WidthTest::Double => (m / med, ratio),
            WidthTest::Narrow => (m / med, 1.0 / ratio),
            _ => (m, rule.max_width),
        };
        // A window fails once more than half of it does: its centre
        // marks where the failing stretch begins (and, for the last
        // failing window, ends).
        return Some(WidthFailure {
            test,
            stretch: [i + c, last + c],
            width: m,
            value,
            limit,
            reference: med,
        });
    }
    if rule.step_len <= 0.0 || peaks.len() != profile.len() {
        return None;
    }
    // Adjacent windows, one sample apart.
    let n = samples(rule.step_len).max(2);
    if profile.len() < 2 * n + 1 {
        return None;
    }
    let m: Vec<f64> = profile.windows(n).map(&mut window_median).collect();
    let c = (n - 1) / 2;
    (0..m.len() - n - 1).find_map(|i| {
        let j = i + n + 1;
        let (narrow, wide) = if m[i] <= m[j] { (i, j) } else { (j, i) };
        let fail = |limit: f64| {
            // The wider stretch: the windows about the wide one that stay
            // nearer its width than the narrow one's, by their centres.
            let mid = (m[wide] * m[narrow].max(0.0)).sqrt();
            let (mut lo, mut hi) = (wide, wide);
            while lo > 0 && m[lo - 1] > mid {
                lo -= 1;
            }
            while hi + 1 < m.len() && m[hi + 1] > mid {
                hi += 1;
            }
            WidthFailure {
                test: WidthTest::Step,
                stretch: [lo + c, hi + c],
                width: m[wide],
                value: if m[narrow] > 0.0 {
                    m[wide] / m[narrow]
                } else {
                    f64::INFINITY
                },
                limit,
                reference: m[narrow],
            }
        };
        if m[narrow] <= 0.0 {
            return (m[wide] > 0.0).then(|| fail(ratio));
        }
        let q = m[wide] / m[narrow];
        if q < rule.step_ratio && q < ratio {
            return None;
        }
        // Where one fibre of a pair ends, the width steps within about a
        // fibre; a slower change is the fibre's own.
        let dir = if wide > narrow { 1 } else { -1 };
        if abrupt(narrow + c, dir, m[narrow], m[wide]) != Some(true) {
            return None;
        }
        // Only now the brightness: is the narrow stretch a dim twist?
        let dim = narrow_peak(narrow, n, m[narrow])
            < TWIST_PEAK_FRACTION * window_median(&peaks[wide..wide + n]);
        if !dim {
            Some(fail(rule.step_ratio))
        } else if q >= ratio {
            Some(fail(ratio))
        } else {
            None
        }
    })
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

    /// [`half_max_widths`] as it was first written: every sample of the
    /// normal read before the search.
    fn half_max_widths_reading_all(
        pts: &[[f64; 2]],
        sample: impl Fn([f64; 2]) -> f64,
        background: f64,
        floor: f64,
        peak_reach: f64,
        reach: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        const STEP: f64 = 0.25;
        let n = pts.len();
        let k = (reach / STEP).ceil() as i64;
        let kp = ((peak_reach / STEP).ceil() as i64).min(k);
        let mut vals = Vec::with_capacity(2 * k as usize + 1);
        let mut out = Vec::with_capacity(n);
        let mut peaks = Vec::with_capacity(n);
        for i in 0..n {
            let (a, b) = (
                pts[i.saturating_sub(NORMAL_SPAN)],
                pts[(i + NORMAL_SPAN).min(n - 1)],
            );
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            if l <= 0.0 {
                out.push(0.0);
                peaks.push(background);
                continue;
            }
            let (p, nrm) = (pts[i], [-(b[1] - a[1]) / l, (b[0] - a[0]) / l]);
            vals.clear();
            vals.extend((-k..=k).map(|j| {
                let t = j as f64 * STEP;
                sample([p[0] + t * nrm[0], p[1] + t * nrm[1]])
            }));
            // The brightest sample near the point (the first of equals).
            let mut top = k;
            for j in k - kp..=k + kp {
                if vals[j as usize] > vals[top as usize] {
                    top = j;
                }
            }
            let peak = vals[top as usize];
            if peak <= background {
                out.push(0.0);
                peaks.push(background);
                continue;
            }
            peaks.push(peak);
            let half = (peak + background) / 2.0;
            // Walk on through samples at or above `floor` (still the blob), so
            // that a dip below half between two fibres side by side does not
            // end the width; the edge is the last half crossing.
            let floor = floor.min(half);
            let side = |dir: i64| -> f64 {
                let (mut j, mut last) = (top, top);
                loop {
                    let next = j + dir;
                    if next < 0 || next > 2 * k || vals[next as usize] < floor {
                        break;
                    }
                    if vals[next as usize] >= half {
                        last = next;
                    }
                    j = next;
                }
                let next = last + dir;
                if next < 0 || next > 2 * k {
                    return (last - k) as f64 * STEP;
                }
                let (u, v) = (vals[last as usize], vals[next as usize]);
                let f = if v < half { (u - half) / (u - v) } else { 0.0 };
                (last as f64 + dir as f64 * f - k as f64) * STEP
            };
            out.push(side(1) - side(-1));
        }
        (out, peaks)
    }

    #[test]
    fn reading_samples_as_needed_gives_the_same_widths() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        for _ in 0..300 {
            // One or two bars of random width, brightness and direction, a
            // dip between them, noise, on a random background.
            let bg = rng.gen_range(0.0..40.0);
            let (w1, w2) = (rng.gen_range(0.5..8.0), rng.gen_range(0.5..8.0));
            let (v1, v2) = (rng.gen_range(20.0..200.0), rng.gen_range(0.0..200.0));
            let gap = rng.gen_range(0.0..6.0);
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
            let (c, s) = (angle.cos(), angle.sin());
            let wobble = rng.gen_range(0.0..1.0);
            let noise = rng.gen_range(0.0..15.0);
            let seed = rng.gen::<u64>();
            let f = move |p: [f64; 2]| {
                let across = -s * p[0] + c * p[1];
                let along = c * p[0] + s * p[1];
                let a = (w1 / 2.0 + 0.5 - across.abs()).clamp(0.0, 1.0) * v1;
                let b = (w2 / 2.0 + 0.5 - (across - w1 / 2.0 - gap - w2 / 2.0).abs())
                    .clamp(0.0, 1.0)
                    * v2;
                let h = ((p[0] * 7.13 + p[1] * 3.71 + seed as f64).sin() * 43758.5).fract();
                bg + a.max(b) + noise * h + wobble * (along * 0.3).sin()
            };
            let n = rng.gen_range(1..40);
            let pts: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let t = i as f64 * rng.gen_range(0.5..1.5);
                    [
                        c * t + rng.gen_range(-0.5..0.5),
                        s * t + rng.gen_range(-0.5..0.5),
                    ]
                })
                .collect();
            let floor = bg + rng.gen_range(0.0..60.0);
            let peak_reach = rng.gen_range(0.5..6.0);
            let reach = peak_reach + rng.gen_range(0.0..20.0);
            let lazy = half_max_widths(&pts, f, bg, floor, peak_reach, reach);
            let all = half_max_widths_reading_all(&pts, f, bg, floor, peak_reach, reach);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&lazy.0), bits(&all.0));
            assert_eq!(bits(&lazy.1), bits(&all.1));
        }
    }
}
