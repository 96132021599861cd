//! The grasp point search of the paper's section 3.2, steps 2–4, with
//! Conditions I–IV, on an ordered centreline.
//!
//! The paper walks the skeleton's pixels. We walk the centreline by arc
//! length instead, on a grid anchored at e_min from each end: candidate B
//! sits at `s_a = e_min + k·step`, candidate E at `s_e = L − e_min − j·step`
//! (plus a hair, since the paper's inequalities are strict). Anchoring at the
//! ends makes the choice a property of the curve, not of where its pixels
//! happen to fall, so a rotated image (whose skeleton pixels differ) gives the
//! same grasp points, and the oracle on a true centreline is comparable.
//!
//! Pairs are visited in order of decreasing span (`k + j` increasing), so the
//! first span with a valid pair is the longest (step 4). Among valid pairs of
//! equal span the one with the largest worst-case margin over the conditions
//! wins: a criterion that does not change when the centreline is reversed.
//!
//! ```
//! use fibregrasp::analysis::grasp::{search, GraspRules, GraspSearch};
//! use fibregrasp::analysis::polyline::Polyline;
//! // A straight fibre 200 px long along x; e_min 45, e_max 136, l_min 68 px.
//! let line = Polyline::new(vec![[0.0, 10.0], [200.0, 10.0]]);
//! let rules = GraspRules { e_min: 45.0, e_max: 136.0, l_min: 68.0, alpha_min_deg: 145.0, step: 1.0 };
//! let GraspSearch::Found(g) = search(&line, &rules) else { panic!() };
//! assert!((g.points[0][0] - 45.0).abs() < 0.1 && (g.points[1][0] - 155.0).abs() < 0.1);
//! assert!((g.span - 110.0).abs() < 0.1);
//! assert_eq!(g.axis_deg, 0.0);
//! ```

use crate::analysis::params::PixelParams;
use crate::contract::fold_axis_deg;

use super::polyline::{angle_deg, Polyline};

/// Conditions III and IV's lengths and Condition I's angle, in pixels/degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspRules {
    /// e_min: minimum ending length, and the jaw section length of Condition I.
    pub e_min: f64,
    /// e_max: maximum ending length.
    pub e_max: f64,
    /// l_min: minimum span between the grasp points.
    pub l_min: f64,
    /// α_min, degrees.
    pub alpha_min_deg: f64,
    /// Spacing of candidate points along the centreline (px).
    pub step: f64,
}

impl GraspRules {
    /// The rules of a parameter set, with a search step of half a pixel.
    pub fn from_params(p: &PixelParams) -> Self {
        GraspRules {
            e_min: p.e_min,
            e_max: p.e_max,
            l_min: p.grasp_l_min,
            alpha_min_deg: p.alpha_min_deg,
            step: 0.5,
        }
    }

    /// Step 2's test: is a centreline of this length long enough to search?
    pub fn long_enough(&self, length: f64) -> bool {
        length >= self.l_min + 2.0 * self.e_min
    }
}

/// The chosen pair B, E.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspChoice {
    /// Arc length L(a) of B from the centreline's first end.
    pub s_b: f64,
    /// Arc length L(b) of E from the centreline's first end.
    pub s_e: f64,
    /// B and E, `[x, y]`.
    pub points: [[f64; 2]; 2],
    /// L(b) − L(a).
    pub span: f64,
    /// Direction B→E in (−90, 90] degrees.
    pub axis_deg: f64,
    /// The smallest margin (degrees) by which the pair meets Conditions I and II.
    pub margin_deg: f64,
}

/// The outcome of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GraspSearch {
    /// L(n) < l_min + 2·e_min (Conditions III and IV cannot hold).
    TooShort,
    /// No pair meets Conditions I–IV.
    NoGraspPoints,
    /// The longest valid pair.
    Found(GraspChoice),
}

/// A hair beyond e_min, for the paper's strict inequalities L(a) > e_min.
const HAIR: f64 = 1e-6;

/// Runs steps 2–4 on one centreline, ordered from one end to the other.
pub fn search(line: &Polyline, rules: &GraspRules) -> GraspSearch {
    let len = line.length();
    if !rules.long_enough(len) || line.len() < 2 {
        return GraspSearch::TooShort;
    }
    let step = rules.step.max(1e-3);
    // Candidate offsets from each end: e_min < e <= e_max, and e < L - l_min - e_min.
    let max_end = rules.e_max.min(len - rules.l_min - rules.e_min);
    let n_off = if max_end > rules.e_min {
        ((max_end - rules.e_min - HAIR) / step).floor() as usize + 1
    } else {
        1
    };
    let ends = [line.point_at(0.0), line.point_at(len)];
    let half = rules.e_min / 2.0;

    // Precompute each candidate B (from the first end) and E (from the second).
    let cand = |s: f64| -> [[f64; 2]; 3] {
        [
            line.point_at(s - half),
            line.point_at(s),
            line.point_at(s + half),
        ]
    };
    let bs: Vec<(f64, [[f64; 2]; 3])> = (0..n_off)
        .map(|k| rules.e_min + HAIR + k as f64 * step)
        .map(|s| (s, cand(s)))
        .collect();
    let es: Vec<(f64, [[f64; 2]; 3])> = (0..n_off)
        .map(|j| len - rules.e_min - HAIR - j as f64 * step)
        .map(|s| (s, cand(s)))
        .collect();

    for t in 0..(2 * n_off).saturating_sub(1) {
        let mut best: Option<GraspChoice> = None;
        let k_lo = t.saturating_sub(n_off - 1);
        let k_hi = t.min(n_off - 1);
        for (k, &(s_b, [a, b, c])) in bs.iter().enumerate().take(k_hi + 1).skip(k_lo) {
            let (s_e, [d, e, f]) = es[t - k];
            let span = s_e - s_b;
            if span < rules.l_min {
                continue;
            }
            if let Some(margin) = margins(ends, [a, b, c], [d, e, f], rules.alpha_min_deg) {
                if best.is_none_or(|g| margin > g.margin_deg) {
                    let axis = (e[1] - b[1]).atan2(e[0] - b[0]).to_degrees();
                    best = Some(GraspChoice {
                        s_b,
                        s_e,
                        points: [b, e],
                        span,
                        axis_deg: fold_axis_deg(axis),
                        margin_deg: margin,
                    });
                }
            }
        }
        if let Some(g) = best {
            return GraspSearch::Found(g);
        }
    }
    GraspSearch::NoGraspPoints
}

/// Why [`search`] found no pair: the condition that removed the last
/// candidate pairs, when the conditions are applied one after another to
/// every pair whose endings are longer than e_min (however long): III (the
/// span), then I (the jaw sections' angles), then II (the endings not folded
/// back), then IV (no ending longer than e_max). Each carries the figure of
/// the pair that came closest, for the message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shortfall {
    /// Condition III: no pair spans l_min; the longest span (px).
    Span {
        /// L(n) − 2·e_min, the longest span there is.
        longest: f64,
    },
    /// Condition I: the straightest pair's smallest angle (degrees), less
    /// than α_min.
    Angle {
        /// min(∠ABE, ∠BEF, 180° − ∠EBC, 180° − ∠BED) of that pair.
        angle_deg: f64,
        /// That pair's B and E.
        points: [[f64; 2]; 2],
    },
    /// Condition II: of the pairs meeting Condition I, the one least folded:
    /// its smallest angle ∠OBE or ∠BEY (degrees), at most 90°.
    Folded {
        /// min(∠OBE, ∠BEY) of that pair.
        angle_deg: f64,
        /// That pair's B and E.
        points: [[f64; 2]; 2],
    },
    /// Condition IV: pairs meet Conditions I–III only with an ending longer
    /// than e_max; the shortest such longer ending (px).
    Ending {
        /// The longer of that pair's two endings.
        ending: f64,
        /// That pair's B and E.
        points: [[f64; 2]; 2],
    },
}

/// Candidate spacing (px) of [`shortfall`]: coarser than the search's, on a
/// grid that is part of the search's (same anchors, a multiple of its step),
/// since it only says why, after the search has decided.
const SHORTFALL_STEP: f64 = 2.0;

/// Why [`search`] gave [`GraspSearch::NoGraspPoints`] (see [`Shortfall`]);
/// run only then.
///
/// ```
/// use fibregrasp::analysis::grasp::{search, shortfall, GraspRules, GraspSearch, Shortfall};
/// use fibregrasp::analysis::polyline::Polyline;
/// let rules = GraspRules { e_min: 45.0, e_max: 136.0, l_min: 68.0, alpha_min_deg: 145.0, step: 0.5 };
/// // 330° of a circle of radius 40 px: no jaw section is straight enough.
/// let curl = Polyline::new((0..=330).map(|d| {
///     let t = (d as f64).to_radians();
///     [40.0 * t.cos(), 40.0 * t.sin()]
/// }).collect());
/// assert!(matches!(shortfall(&curl, &rules), Shortfall::Angle { angle_deg, .. } if angle_deg < 145.0));
/// // Straight only between hooks of 150 px: Condition IV.
/// let hooks = Polyline::new(vec![[0.0, 150.0], [0.0, 0.0], [300.0, 0.0], [300.0, 150.0]]);
/// assert!(matches!(search(&hooks, &rules), GraspSearch::NoGraspPoints));
/// assert!(matches!(shortfall(&hooks, &rules), Shortfall::Ending { ending, .. } if ending > 136.0));
/// ```
pub fn shortfall(line: &Polyline, rules: &GraspRules) -> Shortfall {
    let len = line.length();
    let longest = len - 2.0 * (rules.e_min + HAIR);
    if longest < rules.l_min || line.len() < 2 {
        return Shortfall::Span {
            longest: (len - 2.0 * rules.e_min).max(0.0),
        };
    }
    let step = rules.step.max(1e-3);
    let d = step * (SHORTFALL_STEP / step).round().max(1.0);
    let n = ((longest - rules.l_min) / d).floor() as usize + 1;
    let half = rules.e_min / 2.0;
    let cand = |s: f64| {
        [
            line.point_at(s - half),
            line.point_at(s),
            line.point_at(s + half),
        ]
    };
    let bs: Vec<(f64, [[f64; 2]; 3])> = (0..n)
        .map(|k| rules.e_min + HAIR + k as f64 * d)
        .map(|s| (s, cand(s)))
        .collect();
    let es: Vec<(f64, [[f64; 2]; 3])> = (0..n)
        .map(|j| len - rules.e_min - HAIR - j as f64 * d)
        .map(|s| (s, cand(s)))
        .collect();
    let [o, y] = [line.point_at(0.0), line.point_at(len)];
    let ca = rules.alpha_min_deg.to_radians().cos();
    let deg = |c: f64| c.clamp(-1.0, 1.0).acos().to_degrees();
    // The closest pair at each stage: (its figure, B, E).
    let mut straightest: (f64, [f64; 2], [f64; 2]) = (f64::INFINITY, o, y);
    let mut least_folded: Option<(f64, [f64; 2], [f64; 2])> = None;
    let mut shortest_ending: Option<(f64, [f64; 2], [f64; 2])> = None;
    for &(s_b, [a, b, c]) in &bs {
        for &(s_e, [dd, e, f]) in &es {
            if s_e - s_b < rules.l_min {
                break;
            }
            // Condition I as cosines: the largest is the least straight.
            let c1 = cos_at(a, b, e)
                .max(cos_at(b, e, f))
                .max(-cos_at(e, b, c))
                .max(-cos_at(b, e, dd));
            if c1 < straightest.0 {
                straightest = (c1, b, e);
            }
            if c1 > ca + 1e-9 {
                continue;
            }
            let c2 = cos_at(o, b, e).max(cos_at(b, e, y));
            if least_folded.is_none_or(|l| c2 < l.0) {
                least_folded = Some((c2, b, e));
            }
            if c2 >= 0.0 {
                continue;
            }
            let ending = s_b.max(len - s_e);
            if shortest_ending.is_none_or(|l| ending < l.0) {
                shortest_ending = Some((ending, b, e));
            }
        }
    }
    match (least_folded, shortest_ending) {
        (_, Some((ending, b, e))) if ending > rules.e_max => Shortfall::Ending {
            ending,
            points: [b, e],
        },
        (Some((c2, b, e)), None) => Shortfall::Folded {
            angle_deg: deg(c2),
            points: [b, e],
        },
        // No pair meets Condition I (or, on the coarser grid, one seems to
        // meet them all): the straightest pair says why.
        _ => Shortfall::Angle {
            angle_deg: deg(straightest.0),
            points: [straightest.1, straightest.2],
        },
    }
}

/// How far a chosen pair is from failing each condition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairMargins {
    /// Condition I: min(∠ABE, ∠BEF, 180° − ∠EBC, 180° − ∠BED), ≥ α_min.
    pub straightness_deg: f64,
    /// Condition II: min(∠OBE, ∠BEY), > 90°.
    pub fold_deg: f64,
    /// Condition III: the span L(b) − L(a) (px), ≥ l_min.
    pub span: f64,
    /// Condition IV: the longer ending (px), ≤ e_max.
    pub longer_ending: f64,
}

/// The figures of Conditions I–IV for a pair the search chose on `line`.
pub fn pair_margins(line: &Polyline, rules: &GraspRules, g: &GraspChoice) -> PairMargins {
    let len = line.length();
    let half = rules.e_min / 2.0;
    let (a, b, c) = (
        line.point_at(g.s_b - half),
        line.point_at(g.s_b),
        line.point_at(g.s_b + half),
    );
    let (d, e, f) = (
        line.point_at(g.s_e - half),
        line.point_at(g.s_e),
        line.point_at(g.s_e + half),
    );
    let (o, y) = (line.point_at(0.0), line.point_at(len));
    PairMargins {
        straightness_deg: angle_deg(a, b, e)
            .min(angle_deg(b, e, f))
            .min(180.0 - angle_deg(e, b, c))
            .min(180.0 - angle_deg(b, e, d)),
        fold_deg: angle_deg(o, b, e).min(angle_deg(b, e, y)),
        span: g.s_e - g.s_b,
        longer_ending: g.s_b.max(len - g.s_e),
    }
}

/// The cosine of the angle at `v` between `p` and `q`; 1 when degenerate.
fn cos_at(p: [f64; 2], v: [f64; 2], q: [f64; 2]) -> f64 {
    let (u, w) = ([p[0] - v[0], p[1] - v[1]], [q[0] - v[0], q[1] - v[1]]);
    let n = ((u[0] * u[0] + u[1] * u[1]) * (w[0] * w[0] + w[1] * w[1])).sqrt();
    if n > 0.0 {
        (u[0] * w[0] + u[1] * w[1]) / n
    } else {
        1.0
    }
}

/// Conditions I and II for B (with A, C) and E (with D, F): the smallest
/// margin in degrees if all hold, else `None`.
fn margins(
    ends: [[f64; 2]; 2],
    [a, b, c]: [[f64; 2]; 3],
    [d, e, f]: [[f64; 2]; 3],
    alpha_min: f64,
) -> Option<f64> {
    let [o, y] = ends;
    // A cheap pre-check on cosines (no atan2) rejects the pairs that clearly
    // fail, which are most of them; borderline pairs go to the exact test.
    const SLACK: f64 = 1e-9;
    let ca = alpha_min.to_radians().cos();
    if cos_at(a, b, e) > ca + SLACK
        || cos_at(b, e, f) > ca + SLACK
        || cos_at(e, b, c) < -ca - SLACK
        || cos_at(b, e, d) < -ca - SLACK
        || cos_at(o, b, e) > SLACK
        || cos_at(b, e, y) > SLACK
    {
        return None;
    }
    let m = [
        // Condition I: the sections outside the grasp points continue the axis ...
        angle_deg(a, b, e) - alpha_min,
        angle_deg(b, e, f) - alpha_min,
        // ... and the sections inside it stay close to the axis.
        (180.0 - alpha_min) - angle_deg(e, b, c),
        (180.0 - alpha_min) - angle_deg(b, e, d),
        // Condition II: the endings are not folded back over the grasp points.
        angle_deg(o, b, e) - 90.0,
        angle_deg(b, e, y) - 90.0,
    ];
    let worst = m.iter().copied().fold(f64::INFINITY, f64::min);
    // Condition I's inequalities are non-strict, Condition II's strict.
    let ok = m[..4].iter().all(|&x| x >= 0.0) && m[4] > 0.0 && m[5] > 0.0;
    ok.then_some(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules() -> GraspRules {
        // The paper's Table 3 at 11 µm/px.
        GraspRules {
            e_min: 500.0 / 11.0,
            e_max: 1500.0 / 11.0,
            l_min: 750.0 / 11.0,
            alpha_min_deg: 145.0,
            step: 0.5,
        }
    }

    #[test]
    fn too_short_below_l_min_plus_two_e_min() {
        let r = rules();
        let need = r.l_min + 2.0 * r.e_min;
        let short = Polyline::new(vec![[0.0, 0.0], [need - 0.5, 0.0]]);
        assert_eq!(search(&short, &r), GraspSearch::TooShort);
        let long = Polyline::new(vec![[0.0, 0.0], [need + 0.5, 0.0]]);
        assert!(matches!(search(&long, &r), GraspSearch::Found(_)));
    }

    #[test]
    fn straight_fibre_is_grasped_e_min_from_each_end() {
        let r = rules();
        let line = Polyline::new(vec![[10.0, 10.0], [310.0, 10.0 + 300.0 * 0.2]]);
        let GraspSearch::Found(g) = search(&line, &r) else {
            panic!("no grasp")
        };
        assert!((g.s_b - r.e_min).abs() < 1e-3);
        assert!((line.length() - g.s_e - r.e_min).abs() < 1e-3);
        assert!((g.axis_deg - 0.2f64.atan().to_degrees()).abs() < 1e-6);
    }

    #[test]
    fn reversal_gives_the_same_points() {
        let r = rules();
        // A gentle arc with a kink near one end.
        let mut pts: Vec<[f64; 2]> = (0..=300)
            .map(|i| {
                let t = i as f64;
                [t, 0.002 * (t - 150.0).powi(2)]
            })
            .collect();
        for (i, p) in pts.iter_mut().enumerate().skip(260) {
            p[1] += (i as f64 - 260.0) * 1.5;
        }
        let line = Polyline::new(pts);
        let GraspSearch::Found(g) = search(&line, &r) else {
            panic!()
        };
        let GraspSearch::Found(h) = search(&line.reversed(), &r) else {
            panic!()
        };
        let d = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
        assert!(
            d(g.points[0], h.points[1]) < 1e-6 && d(g.points[1], h.points[0]) < 1e-6,
            "{g:?} {h:?}"
        );
        assert!((g.span - h.span).abs() < 1e-9);
    }

    #[test]
    fn at_exactly_l_min_plus_two_e_min_no_pair_spans_l_min() {
        // Long enough to search, but the strict L(a) > e_min leaves every
        // span a hair short of l_min: Condition III removed the last pairs.
        let r = rules();
        let line = Polyline::new(vec![[0.0, 0.0], [r.l_min + 2.0 * r.e_min, 0.0]]);
        assert_eq!(search(&line, &r), GraspSearch::NoGraspPoints);
        let Shortfall::Span { longest } = shortfall(&line, &r) else {
            panic!("{:?}", shortfall(&line, &r))
        };
        assert!((longest - r.l_min).abs() < 1e-9);
    }

    #[test]
    fn a_sharp_kink_in_the_middle_has_no_grasp_points() {
        let r = rules();
        // Two straight arms of 150 px meeting at 90 degrees.
        let line = Polyline::new(vec![[0.0, 0.0], [150.0, 0.0], [150.0, 150.0]]);
        assert_eq!(search(&line, &r), GraspSearch::NoGraspPoints);
    }

    #[test]
    fn a_bent_ending_moves_the_grasp_point_inwards() {
        let r = rules();
        // Straight for 250 px, then an ending bent by 60 degrees for 60 px:
        // B cannot sit e_min from that end, because its jaw section would bend.
        let bend = 60f64.to_radians();
        let line = Polyline::new(vec![
            [0.0, 0.0],
            [250.0, 0.0],
            [250.0 + 60.0 * bend.cos(), 60.0 * bend.sin()],
        ]);
        let GraspSearch::Found(g) = search(&line, &r) else {
            panic!()
        };
        // Geometry: with E at x before the corner, F lies e_min/2 - x along the
        // bent arm; angle BEF >= 145 degrees needs x >= 9.66 px here.
        let u_max = (r.e_min / 2.0) * (180.0f64 - 145.0).to_radians().tan()
            / (bend.sin() + (180.0f64 - 145.0).to_radians().tan() * (1.0 - bend.cos()));
        let x_min = r.e_min / 2.0 - u_max;
        let from_bend = 250.0 - g.points[1][0];
        assert!(
            from_bend >= x_min - 1e-6 && from_bend <= x_min + r.step + 1e-6,
            "E at {:?}, x_min {x_min}",
            g.points[1]
        );
        assert!((g.s_b - r.e_min).abs() < 1e-3);
        assert!(g.points[1][1].abs() < 1e-9);
    }
}
