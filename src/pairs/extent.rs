//! A fibre's extent along itself on the frame's foreground: where its tips
//! are, so that the check knows how far A slid along itself.
//!
//! A fit of a straight fibre's centreline to the pixels it lies on cannot
//! tell how far along itself the fibre lies: every slide along the line
//! matches as well, and where a part of it is left out (along B) or joins
//! another blob, the fit drifts. The tips can tell. The plan measures how
//! far the foreground reaches beyond each end of A's centreline
//! ([`reach_beyond`]: the skeleton falls short of the fibre's tips by about
//! its half width); the check then slides A along itself to where a bar of
//! that length, the centreline with those reaches, lies on the foreground
//! with background just beyond both tips ([`slide`]). One tip joined to
//! something else still leaves the other to place the bar.

use crate::analysis::foreground::Foreground;
use crate::analysis::polyline::Polyline;

/// Step (px) between the samples along a fibre.
const STEP_PX: f64 = 0.5;

/// The stretch (px) beyond each tip that must be background for the bar to
/// fit there (counted against it where it is foreground): a few pixels,
/// more than the blur's reach, less than a put-down's miss of B (8 px or
/// more past its centreline).
pub const TIP_MARGIN_PX: f64 = 2.5;

/// The tangent at a fibre's ends is taken over this arc (px).
const END_TANGENT_PX: f64 = 6.0;

/// How far (px) beyond its ends [`reach_beyond`] looks at most.
const REACH_MAX_PX: f64 = 12.0;

/// The foreground of a region of the frame as a bitmap, for quick
/// look-ups.
#[derive(Debug, Clone)]
pub struct Mask {
    x0: i64,
    y0: i64,
    w: i64,
    h: i64,
    bits: Vec<bool>,
}

impl Mask {
    /// The foreground's pixels within `bbox` (`[x_min, y_min, x_max,
    /// y_max]`, px, clamped to the frame) whose run's owner `keep` accepts.
    ///
    /// ```
    /// use fibregrasp::analysis::foreground::Foreground;
    /// use fibregrasp::analysis::label::Run;
    /// use fibregrasp::pairs::extent::Mask;
    /// let f = Foreground {
    ///     width: 10,
    ///     height: 4,
    ///     runs: vec![Run { y: 1, x0: 2, x1: 5 }, Run { y: 2, x0: 7, x1: 8 }],
    ///     owner: vec![Some(0), None],
    /// };
    /// let m = Mask::new(&f, [0.0, 0.0, 9.0, 3.0], |_| true);
    /// assert!(m.at([2.0, 1.0]) && m.at([5.4, 1.0]) && m.at([8.0, 2.0]));
    /// assert!(!m.at([6.0, 1.0]) && !m.at([20.0, 1.0]));
    /// let unlisted = Mask::new(&f, [0.0, 0.0, 9.0, 3.0], |o| o.is_none());
    /// assert!(!unlisted.at([2.0, 1.0]) && unlisted.at([7.0, 2.0]));
    /// ```
    pub fn new(f: &Foreground, bbox: [f64; 4], keep: impl Fn(Option<u32>) -> bool) -> Mask {
        let clamp = |v: f64, hi: u32| (v.floor() as i64).clamp(0, hi.max(1) as i64 - 1);
        let (x0, y0) = (clamp(bbox[0], f.width), clamp(bbox[1], f.height));
        let (x1, y1) = (clamp(bbox[2], f.width), clamp(bbox[3], f.height));
        let (w, h) = ((x1 - x0 + 1).max(0), (y1 - y0 + 1).max(0));
        let mut bits = vec![false; (w * h) as usize];
        // The runs are in raster order: the rows' first run by a search.
        let first = f.runs.partition_point(|r| (r.y as i64) < y0);
        for (r, o) in f.runs[first..].iter().zip(&f.owner[first..]) {
            let y = r.y as i64;
            if y > y1 {
                break;
            }
            if !keep(*o) {
                continue;
            }
            let (a, b) = ((r.x0 as i64).max(x0), (r.x1 as i64).min(x1));
            let row = ((y - y0) * w) as usize;
            for x in a..=b {
                bits[row + (x - x0) as usize] = true;
            }
        }
        Mask { x0, y0, w, h, bits }
    }

    /// Whether the pixel holding `p` is foreground (outside the region:
    /// not).
    pub fn at(&self, p: [f64; 2]) -> bool {
        let (x, y) = (
            (p[0] + 0.5).floor() as i64 - self.x0,
            (p[1] + 0.5).floor() as i64 - self.y0,
        );
        x >= 0 && y >= 0 && x < self.w && y < self.h && self.bits[(y * self.w + x) as usize]
    }

    /// The middles of the region's horizontal and vertical runs at most
    /// `longest` px long: the centreline of every thin thing in it, whatever
    /// its direction (a run across a fibre is at most √2 times its width
    /// one way or the other; runs along it are longer and left out).
    ///
    /// ```
    /// use fibregrasp::analysis::foreground::Foreground;
    /// use fibregrasp::analysis::label::Run;
    /// use fibregrasp::pairs::extent::Mask;
    /// // A bar 3 px high and 20 long: its vertical runs' middles, on its centre row.
    /// let runs = (4..7).map(|y| Run { y, x0: 2, x1: 21 }).collect::<Vec<_>>();
    /// let f = Foreground { width: 30, height: 12, owner: vec![None; runs.len()], runs };
    /// let m = Mask::new(&f, [0.0, 0.0, 29.0, 11.0], |_| true);
    /// let mid = m.middles(4.0);
    /// assert_eq!(mid.len(), 20);
    /// assert!(mid.iter().all(|p| p[1] == 5.0));
    /// ```
    pub fn middles(&self, longest: f64) -> Vec<[f64; 2]> {
        let mut out = Vec::new();
        let bit = |x: i64, y: i64| self.bits[(y * self.w + x) as usize];
        let mut push = |a: i64, b: i64, at: &dyn Fn(f64) -> [f64; 2]| {
            if ((b - a + 1) as f64) <= longest {
                out.push(at((a + b) as f64 / 2.0));
            }
        };
        for y in 0..self.h {
            let mut x = 0;
            while x < self.w {
                if bit(x, y) {
                    let a = x;
                    while x + 1 < self.w && bit(x + 1, y) {
                        x += 1;
                    }
                    let yy = (y + self.y0) as f64;
                    push(a, x, &|m| [m + self.x0 as f64, yy]);
                }
                x += 1;
            }
        }
        for x in 0..self.w {
            let mut y = 0;
            while y < self.h {
                if bit(x, y) {
                    let a = y;
                    while y + 1 < self.h && bit(x, y + 1) {
                        y += 1;
                    }
                    let xx = (x + self.x0) as f64;
                    push(a, y, &|m| [xx, m + self.y0 as f64]);
                }
                y += 1;
            }
        }
        out
    }
}

/// The point at arc `s` of `line`, extended straight beyond its ends along
/// its end tangents (`s` below 0 or past its length).
pub fn extended_point(line: &Polyline, s: f64) -> [f64; 2] {
    let len = line.length();
    let (at, t, d) = if s < 0.0 {
        let t = super::geometry::tangent(line, 0.0, END_TANGENT_PX);
        (line.point_at(0.0), t, s)
    } else if s > len {
        let t = super::geometry::tangent(line, len, END_TANGENT_PX);
        (line.point_at(len), t, s - len)
    } else {
        return line.point_at(s);
    };
    [at[0] + d * t[0], at[1] + d * t[1]]
}

/// Whether the foreground holds `p` or a pixel beside it across the line
/// (direction `n`, unit normal, up to 2 px either side): a centreline a
/// pixel or two off still finds its fibre.
fn on(mask: &Mask, p: [f64; 2], n: [f64; 2]) -> bool {
    ACROSS_PX
        .iter()
        .any(|k| mask.at([p[0] + k * n[0], p[1] + k * n[1]]))
}

/// The offsets (px) across the line [`on`] looks at.
const ACROSS_PX: [f64; 5] = [0.0, 1.0, -1.0, 2.0, -2.0];

/// How far (px) the foreground reaches beyond each end of `line` (its
/// first, then its last point), along the end's tangent: the stretch from
/// the centreline's end to the fibre's tip. `None` when an end is off the
/// foreground, or the foreground goes on beyond `REACH_MAX_PX` (the tip
/// joins something). Only the foreground about each end is looked at (a
/// mask of the whole fibre's box was 6 % of the plan's instructions on
/// the pairs bench's busiest frame).
///
/// ```
/// use fibregrasp::analysis::foreground::Foreground;
/// use fibregrasp::analysis::label::Run;
/// use fibregrasp::analysis::polyline::Polyline;
/// use fibregrasp::pairs::extent::reach_beyond;
/// // A bar from x = 2 to 40 on rows 9..=11; its centreline from 5 to 30.
/// let runs: Vec<Run> = (9..=11).map(|y| Run { y, x0: 2, x1: 40 }).collect();
/// let f = Foreground { width: 60, height: 20, owner: vec![Some(0); runs.len()], runs };
/// let line = Polyline::new(vec![[5.0, 10.0], [30.0, 10.0]]);
/// // To the half pixel: x = 1.5 is taken as pixel 2.
/// assert_eq!(reach_beyond(&f, &line), Some([3.5, 10.0]));
/// // Running on for more than 12 px beyond an end: joined to something.
/// let long = Polyline::new(vec![[20.0, 10.0], [25.0, 10.0]]);
/// assert_eq!(reach_beyond(&f, &long), None);
/// ```
pub fn reach_beyond(f: &Foreground, line: &Polyline) -> Option<[f64; 2]> {
    let len = line.length();
    // Beyond the farthest probe: REACH_MAX_PX and a step along the
    // tangent, ACROSS_PX's 2 px across, and a pixel of rounding.
    let m = REACH_MAX_PX + STEP_PX + 4.0;
    let mut out = [0.0; 2];
    for (k, sign) in [(0, -1.0), (1, 1.0)] {
        let s0 = if k == 0 { 0.0 } else { len };
        let at = line.point_at(s0);
        let mask = Mask::new(f, [at[0] - m, at[1] - m, at[0] + m, at[1] + m], |_| true);
        let t = super::geometry::tangent(line, s0, END_TANGENT_PX);
        let n = [-t[1], t[0]];
        if !on(&mask, at, n) {
            return None;
        }
        let mut d = 0.0;
        while on(&mask, extended_point(line, s0 + sign * (d + STEP_PX)), n) {
            d += STEP_PX;
            if d > REACH_MAX_PX {
                return None;
            }
        }
        out[k] = d;
    }
    Some(out)
}

/// How far (px, along `u`, the fibre's chord) `line` must be moved for the
/// fibre it stands for, reaching `reach` beyond its ends, to lie where the
/// foreground of `mask` has a bar of its length: within `range` px, the
/// slide whose bar has the most foreground and the least background inside,
/// and the least foreground within [`TIP_MARGIN_PX`] beyond its tips (the
/// least slide of equals). Where `hidden` (nothing can be seen there: under
/// the ring) a sample counts neither way. `None` when no slide puts as much
/// as `min_share` of the bar on foreground.
pub fn slide(
    mask: &Mask,
    line: &Polyline,
    reach: [f64; 2],
    u: [f64; 2],
    range: f64,
    min_share: f64,
    hidden: impl Fn([f64; 2]) -> bool,
) -> Option<f64> {
    let len = line.length();
    let n = [-u[1], u[0]];
    // The bar's samples (with +1 inside, -1 in the margins beyond its tips).
    let (lo, hi) = (-reach[0], len + reach[1]);
    let mut samples: Vec<([f64; 2], bool)> = Vec::new();
    let mut s = lo - TIP_MARGIN_PX;
    while s <= hi + TIP_MARGIN_PX {
        let inside = (lo..=hi).contains(&s);
        samples.push((extended_point(line, s), inside));
        s += STEP_PX;
    }
    let inside_n = samples.iter().filter(|(_, i)| *i).count().max(1);
    let score = |d: f64| {
        let (mut sc, mut held) = (0i64, 0usize);
        for (p, inside) in &samples {
            let q = [p[0] + d * u[0], p[1] + d * u[1]];
            match (on(mask, q, n), *inside) {
                (true, true) => {
                    sc += 1;
                    held += 1;
                }
                (true, false) => sc -= 1,
                (false, true) if !hidden(q) => sc -= 1,
                _ => {}
            }
        }
        (sc, held)
    };
    let better = |c: (i64, usize), d: f64, best: &(i64, usize, f64)| {
        c.0 > best.0 || (c.0 == best.0 && d.abs() < best.2.abs())
    };
    // Every 2 px over the range, then every half pixel around the best.
    let mut best = {
        let c = score(0.0);
        (c.0, c.1, 0.0)
    };
    let coarse = 2.0;
    let k = (range / coarse).ceil() as i64;
    for i in -k..=k {
        let d = i as f64 * coarse;
        let c = score(d);
        if better(c, d, &best) {
            best = (c.0, c.1, d);
        }
    }
    let centre = best.2;
    let mut d = centre - coarse;
    while d <= centre + coarse + 1e-9 {
        let c = score(d);
        if better(c, d, &best) {
            best = (c.0, c.1, d);
        }
        d += STEP_PX;
    }
    (best.1 as f64 / inside_n as f64 >= min_share).then_some(best.2)
}
