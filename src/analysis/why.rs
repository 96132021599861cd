//! The reasons the inspection's stages give for their decisions: one
//! constructor per rule code, each turning the stage's measured figure and
//! the parameter it was held against into a [`Reason`] — the value and
//! limit in the contract's units, the evidence in the image, and one
//! sentence naming the parameter by its config key.
//!
//! The stages call these only when they decide, once per object, so the
//! messages cost nothing on the pixels' path. Lengths are given in the
//! units of their keys (µm), or in mm where a fibre's length reads better.

use crate::analysis::params::AnalysisParams;
use crate::contract::{Neighbour, Note, NoteRule, Reason, ReferenceSource, Rule};

use super::edge_step::EdgeStep;
use super::grasp::{PairMargins, Shortfall};
use super::width::{WidthFailure, WidthTest};
use super::width_basis::Basis;

/// A parameter's value as written in a configuration: no trailing zeros.
fn num(v: f64) -> String {
    format!("{}", (v * 1000.0).round() / 1000.0)
}

/// A length in µm as "1.32 mm".
fn mm(um: f64) -> String {
    format!("{:.2} mm", um / 1000.0)
}

/// `too_long`: the Feret diameter `feret` (px) between the points `ends`.
pub(super) fn feret_over_l_max(p: &AnalysisParams, feret: f64, ends: [[f64; 2]; 2]) -> Reason {
    let v = feret * p.um_per_px;
    Reason::new(
        Rule::FeretOverLMax,
        format!(
            "Feret diameter {}, longer than L_max (l_max_um = {} µm): a cluster, or a fibre too long to grasp",
            mm(v),
            num(p.l_max_um)
        ),
        Some(v),
        Some(p.l_max_um),
        ends.to_vec(),
    )
}

/// `overlapping`: the pruned skeleton keeps the branch points `points`
/// (pixels); adjacent ones are one junction, given by their mean.
pub(super) fn branch_point(p: &AnalysisParams, points: &[[f64; 2]]) -> Reason {
    let points = junctions(points);
    let n = points.len();
    Reason::new(
        Rule::BranchPoint,
        format!(
            "the pruned skeleton keeps {n} branch point{} (spurs up to lambda_um = {} µm are pruned): fibres crossing or touching",
            if n == 1 { "" } else { "s" },
            num(p.lambda_um)
        ),
        None,
        None,
        points,
    )
}

/// Branch pixels grouped by adjacency (8-neighbours, through the group),
/// each group as its mean: a crossing thins to a few adjacent branch pixels.
fn junctions(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut group: Vec<usize> = (0..points.len()).collect();
    let find = |g: &Vec<usize>, mut i: usize| {
        while g[i] != i {
            i = g[i];
        }
        i
    };
    for i in 0..points.len() {
        for j in 0..i {
            let (a, b) = (points[i], points[j]);
            if (a[0] - b[0]).abs() <= 1.0 && (a[1] - b[1]).abs() <= 1.0 {
                let (ri, rj) = (find(&group, i), find(&group, j));
                group[ri] = rj;
            }
        }
    }
    let mut sums: Vec<(usize, [f64; 2], f64)> = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let r = find(&group, i);
        match sums.iter_mut().find(|s| s.0 == r) {
            Some(s) => {
                s.1 = [s.1[0] + p[0], s.1[1] + p[1]];
                s.2 += 1.0;
            }
            None => sums.push((r, *p, 1.0)),
        }
    }
    sums.into_iter()
        .map(|(_, s, n)| [s[0] / n, s[1] / n])
        .collect()
}

/// `overlapping`: the pruned skeleton is a closed loop of `pixels` pixels.
pub(super) fn closed_loop(p: &AnalysisParams, pixels: usize) -> Reason {
    Reason::new(
        Rule::ClosedLoop,
        format!(
            "the pruned skeleton is a closed loop of {pixels} px, after closing gaps with closing_radius_um = {} µm: a fibre bent onto itself or fibres crossing twice",
            num(p.closing_radius_um)
        ),
        None,
        None,
        Vec::new(),
    )
}

/// `overlapping` by a width test: `f` found on the stretch from `from`
/// (px along the centreline) of length `len` (px), whose ends are `ends`,
/// judged against the frame's reference `basis`, which the message cites;
/// `edge`, the step of an `EdgeStep` failure, for its figures.
pub(super) fn width(
    p: &AnalysisParams,
    f: &WidthFailure,
    edge: Option<&EdgeStep>,
    basis: &Basis,
    from: f64,
    len: f64,
    ends: [[f64; 2]; 2],
) -> Reason {
    let um = p.um_per_px;
    let (w, r) = (f.width * um, f.reference * um);
    let stretch = format!("{} of the fibre from {}", mm(len * um), mm(from * um));
    let judged = reference_basis(p, basis);
    let (rule, message, value, limit) = match f.test {
        WidthTest::Double => (
            Rule::DoubleWidth,
            format!(
                "median width {w:.0} µm over {stretch} is {:.2} times the fibre's median {r:.0} µm, at least double_width_ratio = {}: two fibres side by side ({judged})",
                f.value,
                num(p.double_width_ratio)
            ),
            f.value,
            f.limit,
        ),
        WidthTest::Narrow => (
            Rule::NarrowWidth,
            format!(
                "median width {w:.0} µm over {stretch} is {:.2} of the fibre's median {r:.0} µm, at most 1/double_width_ratio = {}: one fibre going on alone beside a pair ({judged})",
                f.value,
                num(1.0 / p.double_width_ratio)
            ),
            f.value,
            f.limit,
        ),
        WidthTest::Step => {
            let key = if f.limit == p.double_width_step_ratio {
                format!("double_width_step_ratio = {}", num(f.limit))
            } else {
                format!(
                    "double_width_ratio = {} (the narrower stretch is dim)",
                    num(f.limit)
                )
            };
            (
                Rule::WidthStep,
                format!(
                    "the width steps from {r:.0} µm to {w:.0} µm ({:.2} times, at least {key}) between adjacent stretches of double_width_step_um = {} µm, where one fibre of a pair ends; the wider runs {} ({judged})",
                    f.value,
                    num(p.double_width_step_um),
                    stretch.replacen(" of the fibre", "", 1)
                ),
                f.value,
                f.limit,
            )
        }
        WidthTest::PairEnd => (
            Rule::WidthStep,
            format!(
                "the width steps from {r:.0} µm to {w:.0} µm ({:.2} times, at least {}) and its brightness with it between adjacent stretches of double_width_step_um = {} µm, where one fibre of a thin pair ends; the wider runs {} ({judged})",
                f.value,
                num(f.limit),
                num(p.double_width_step_um),
                stretch.replacen(" of the fibre", "", 1)
            ),
            f.value,
            f.limit,
        ),
        WidthTest::EdgeStep => {
            let e = edge.copied().unwrap_or(EdgeStep {
                at: 0,
                step_px: 0.0,
                other_px: 0.0,
                noise_px: 0.0,
                sigmas: f.value,
                widths_px: [f.reference, f.width],
                wide: [0, 0],
            });
            (
                Rule::EdgeStep,
                format!(
                    "one edge steps out {:.1} µm and the width stays {:.0} µm (from {:.0} µm) over {}, while the other edge goes on within {:.1} µm: {:.1} times the edges' noise {:.1} µm, at least edge_step_sigmas = {}, where a fibre lying along it ends",
                    e.step_px * um,
                    e.widths_px[1] * um,
                    e.widths_px[0] * um,
                    stretch.replacen(" of the fibre", "", 1),
                    e.other_px.abs() * um,
                    f.value,
                    e.noise_px * um,
                    num(f.limit)
                ),
                f.value,
                f.limit,
            )
        }
        WidthTest::OverMax => {
            let max = basis.max_px * um;
            let over = if basis.capped {
                format!("the hard cap fibre_width_max_um = {} µm", num(p.fibre_width_max_um))
            } else {
                format!(
                    "{max:.0} µm, fibre_width_max_ratio = {} times the single fibre's {:.0} µm",
                    num(p.fibre_width_max_ratio),
                    basis.reference_px * um
                )
            };
            (
                Rule::WidthOverMax,
                format!("median width {w:.0} µm over {stretch} is more than {over}: no single fibre here is so wide ({judged})"),
                w,
                max,
            )
        }
    };
    Reason::new(rule, message, Some(value), Some(limit), ends.to_vec())
}

/// What the width rules judged against, for their messages: the frame's
/// single fibre, measured or configured, and the blur.
fn reference_basis(p: &AnalysisParams, basis: &Basis) -> String {
    let r = &basis.reference;
    let width = if r.width_measured && r.width_source == ReferenceSource::ClusterStretches {
        format!(
            "the frame's single fibre measures {:.0} µm, the main mode of {} stretches of its clusters between branch points and its single fibres (fewer than reference_min_fibres = {} single fibres)",
            r.width_px * p.um_per_px,
            r.width_fibres,
            p.reference_min_fibres
        )
    } else if r.width_measured {
        format!(
            "the frame's single fibre measures {:.0} µm, the main mode of {} fibres",
            r.width_px * p.um_per_px,
            r.width_fibres
        )
    } else {
        format!(
            "too few single fibres to measure one on the frame (reference_min_fibres = {}): fibre_width_um = {} µm",
            p.reference_min_fibres,
            num(p.fibre_width_um)
        )
    };
    let blur = if r.blur_measured {
        format!("blur σ {:.2} px from {} fibres", r.blur_px, r.blur_fibres)
    } else {
        format!(
            "blur_px = {} (too few fibres to measure it)",
            num(p.blur_px)
        )
    };
    let widths = if basis.deblurred {
        "; widths are the fibres' own, the blur taken out"
    } else {
        ""
    };
    format!("{width}; {blur}{widths}")
}

/// `too_close`: other foreground `clear` px from the skeleton point `from`,
/// at pixel `to`, of `neighbour` (when already known).
pub(super) fn clearance_under_d_min(
    p: &AnalysisParams,
    clear: f64,
    from: [f64; 2],
    to: [f64; 2],
    neighbour: Option<Neighbour>,
) -> Reason {
    let v = clear * p.um_per_px;
    let mut r = Reason::new(
        Rule::ClearanceUnderDMin,
        clearance_message(p, v, neighbour),
        Some(v),
        Some(p.d_min_um),
        vec![from, to],
    );
    r.neighbour = neighbour;
    r
}

fn clearance_message(p: &AnalysisParams, v: f64, neighbour: Option<Neighbour>) -> String {
    let whom = neighbour.map_or("other foreground".to_string(), |n| n.to_string());
    if v >= p.d_min_um {
        // Passed by less than an edge is known to (`doubt.rs`).
        return format!(
            "clearance {v:.1} µm from the skeleton to {whom} is within half a pixel ({:.1} µm) of d_min_um = {} µm: too near to be sure",
            super::doubt::EDGE_PX * p.um_per_px,
            num(p.d_min_um)
        );
    }
    format!(
        "clearance {v:.0} µm from the skeleton to {whom} is less than d_min_um = {} µm",
        num(p.d_min_um)
    )
}

/// Names the neighbour of a `too_close` reason once the objects' ids are
/// known (the message says whom).
pub(super) fn name_neighbour(p: &AnalysisParams, r: &mut Reason, n: Neighbour) {
    r.neighbour = Some(n);
    if let Some(v) = r.value {
        r.message = clearance_message(p, v, Some(n));
    }
}

/// `too_short`: L(n) = `length` px is below l_min + 2·e_min.
pub(super) fn length_under_minimum(p: &AnalysisParams, length: f64) -> Reason {
    let v = length * p.um_per_px;
    let limit = p.grasp_l_min_um + 2.0 * p.e_min_um;
    Reason::new(
        Rule::LengthUnderMinimum,
        format!(
            "length {} is less than grasp_l_min_um + 2·e_min_um = {} µm: no room for the span and both endings",
            mm(v),
            num(limit)
        ),
        Some(v),
        Some(limit),
        Vec::new(),
    )
}

/// `no_grasp_points`: the condition that removed the last candidate pairs.
pub(super) fn no_grasp_points(p: &AnalysisParams, s: &Shortfall) -> Reason {
    let um = p.um_per_px;
    match *s {
        Shortfall::Span { longest } => Reason::new(
            Rule::SpanUnderLMin,
            format!(
                "no pair of grasp points spans grasp_l_min_um = {} µm: the longest span is {:.0} µm (Condition III)",
                num(p.grasp_l_min_um),
                longest * um
            ),
            Some(longest * um),
            Some(p.grasp_l_min_um),
            Vec::new(),
        ),
        Shortfall::Angle { angle_deg, points } => Reason::new(
            Rule::AngleUnderAlphaMin,
            format!(
                "no pair of grasp points has straight jaw sections: the straightest pair's make {angle_deg:.1}° with the grasp axis, less than alpha_min_deg = {}° (Condition I)",
                num(p.alpha_min_deg)
            ),
            Some(angle_deg),
            Some(p.alpha_min_deg),
            points.to_vec(),
        ),
        Shortfall::Folded { angle_deg, points } => Reason::new(
            Rule::EndingFoldedBack,
            format!(
                "every pair straight enough for alpha_min_deg = {}° has an ending folded back over its grasp point, at best at {angle_deg:.1}°, not more than 90° (Condition II)",
                num(p.alpha_min_deg)
            ),
            Some(angle_deg),
            Some(90.0),
            points.to_vec(),
        ),
        Shortfall::Ending { ending, points } => Reason::new(
            Rule::EndingOverEMax,
            format!(
                "the fibre is straight enough only between endings of {:.0} µm or more, longer than e_max_um = {} µm (Condition IV)",
                ending * um,
                num(p.e_max_um)
            ),
            Some(ending * um),
            Some(p.e_max_um),
            points.to_vec(),
        ),
    }
}

/// `graspable`: the chosen pair `points` with its figures `m`; the value
/// and limit are those of the condition met with the least margin, as a
/// fraction of its limit (the endings' lower bound e_min is left out: the
/// search puts the points there).
pub(super) fn graspable(p: &AnalysisParams, m: &PairMargins, points: [[f64; 2]; 2]) -> Reason {
    let um = p.um_per_px;
    let (span, ending) = (m.span * um, m.longer_ending * um);
    let candidates = [
        (
            (m.straightness_deg - p.alpha_min_deg) / p.alpha_min_deg,
            m.straightness_deg,
            p.alpha_min_deg,
            format!(
                "Condition I: the jaw sections make at least {:.1}° with the grasp axis, {:.1}° more than alpha_min_deg = {}°",
                m.straightness_deg,
                m.straightness_deg - p.alpha_min_deg,
                num(p.alpha_min_deg)
            ),
        ),
        (
            (m.fold_deg - 90.0) / 90.0,
            m.fold_deg,
            90.0,
            format!(
                "Condition II: the endings, e_min_um = {} µm or longer, leave the grasp axis at no less than {:.1}°, {:.1}° above the method's fixed 90°",
                num(p.e_min_um),
                m.fold_deg,
                m.fold_deg - 90.0
            ),
        ),
        (
            (span - p.grasp_l_min_um) / p.grasp_l_min_um,
            span,
            p.grasp_l_min_um,
            format!(
                "Condition III: the span {span:.0} µm is {:.0} µm above grasp_l_min_um = {} µm",
                span - p.grasp_l_min_um,
                num(p.grasp_l_min_um)
            ),
        ),
        (
            (p.e_max_um - ending) / p.e_max_um,
            ending,
            p.e_max_um,
            format!(
                "Condition IV: the longer ending {ending:.0} µm is {:.0} µm below e_max_um = {} µm",
                p.e_max_um - ending,
                num(p.e_max_um)
            ),
        ),
    ];
    let (_, value, limit, what) = candidates
        .into_iter()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("four conditions");
    Reason::new(
        Rule::Graspable,
        format!("the chosen pair meets Conditions I–IV, with the least margin on {what}"),
        Some(value),
        Some(limit),
        points.to_vec(),
    )
}

/// A bridged tip that would otherwise have been a neighbour `clear` px away,
/// closer than d_min; `gaps` are the ends of the bridged dim stretches.
pub(super) fn tip_bridged(p: &AnalysisParams, clear: f64, gaps: &[[[f64; 2]; 2]]) -> Note {
    let longest = gaps
        .iter()
        .map(|g| crate::geom::dist(g[0], g[1]))
        .fold(0.0, f64::max);
    Note {
        rule: NoteRule::TipBridged,
        message: format!(
            "a tip cut off by a dim stretch of {:.0} µm (at most tip_bridge_um = {} µm) is taken as part of the fibre; as a neighbour it would be {:.0} µm away, closer than d_min_um = {} µm",
            longest * p.um_per_px,
            num(p.tip_bridge_um),
            clear * p.um_per_px,
            num(p.d_min_um)
        ),
        where_px: gaps.iter().flatten().copied().collect(),
    }
}

/// An object made of `pieces` blobs each shorter than L_min, joined into a
/// fibre of Feret diameter `feret` px across the dim stretches `gaps`.
pub(super) fn cut_pieces_joined(
    p: &AnalysisParams,
    pieces: usize,
    feret: f64,
    gaps: &[[[f64; 2]; 2]],
) -> Note {
    Note {
        rule: NoteRule::CutPiecesJoined,
        message: format!(
            "{pieces} pieces each shorter than l_min_um = {} µm, joined across dim stretches of at most tip_bridge_um = {} µm, make one fibre of Feret diameter {}",
            num(p.l_min_um),
            num(p.tip_bridge_um),
            mm(feret * p.um_per_px)
        ),
        where_px: gaps.iter().flatten().copied().collect(),
    }
}

/// A blob that the hysteresis level `low` holds together: at T alone it is
/// `pieces.len()` pieces (their centroids are the evidence).
pub(super) fn held_below_threshold(
    p: &AnalysisParams,
    t: u8,
    low: u8,
    pieces: &[[f64; 2]],
) -> Note {
    Note {
        rule: NoteRule::HeldBelowThreshold,
        message: format!(
            "held together through dim stretches below T = {t} by pixels down to {low} (hysteresis_low = {}): at T alone it falls into {} pieces",
            num(p.hysteresis_low),
            pieces.len()
        ),
        where_px: pieces.to_vec(),
    }
}

/// An object whose blob was divided from a fibre beside it along valleys,
/// the longest `length` px, with the ends `valleys`.
pub(super) fn valley_split(p: &AnalysisParams, length: f64, valleys: &[[[f64; 2]; 2]]) -> Note {
    Note {
        rule: NoteRule::ValleySplit,
        message: format!(
            "divided from a fibre lying beside it along a grey-level valley {:.0} µm long (at least valley_min_um = {} µm) whose floor lies at least valley_depth = {} of the way from the lower ridge down to the background",
            length * p.um_per_px,
            num(p.valley_min_um),
            num(p.valley_depth)
        ),
        where_px: valleys.iter().flatten().copied().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_read_as_configured() {
        assert_eq!(num(500.0), "500");
        assert_eq!(num(0.33), "0.33");
        assert_eq!(num(1.0 / 1.5), "0.667");
        assert_eq!(mm(1320.4), "1.32 mm");
    }

    #[test]
    fn adjacent_branch_pixels_are_one_junction() {
        let cross = [
            [200.0, 149.0],
            [199.0, 150.0],
            [200.0, 150.0],
            [201.0, 150.0],
            [200.0, 151.0],
        ];
        assert_eq!(junctions(&cross), vec![[200.0, 150.0]]);
        let apart = [[10.0, 10.0], [11.0, 11.0], [40.0, 10.0]];
        assert_eq!(junctions(&apart), vec![[10.5, 10.5], [40.0, 10.0]]);
        let r = branch_point(&AnalysisParams::default(), &apart);
        assert!(r.message.contains("keeps 2 branch points"), "{}", r.message);
    }

    #[test]
    fn graspable_names_the_tightest_condition() {
        let p = AnalysisParams::default();
        let m = PairMargins {
            straightness_deg: 179.0,
            fold_deg: 179.0,
            // 800 µm at 11 µm/px: 50 µm above grasp_l_min_um = 750.
            span: 800.0 / 11.0,
            longer_ending: 510.0 / 11.0,
        };
        let r = graspable(&p, &m, [[0.0, 0.0], [1.0, 0.0]]);
        assert_eq!(r.rule, Rule::Graspable);
        assert!((r.value.unwrap() - 800.0).abs() < 1e-9);
        assert_eq!(r.limit, Some(750.0));
        assert!(r.message.contains("Condition III") && r.message.contains("grasp_l_min_um"));
        let bent = PairMargins {
            straightness_deg: 150.0,
            span: 2000.0 / 11.0,
            ..m
        };
        let r = graspable(&p, &bent, [[0.0, 0.0], [1.0, 0.0]]);
        assert_eq!((r.value, r.limit), (Some(150.0), Some(145.0)));
        assert!(r.message.contains("alpha_min_deg = 145°"), "{}", r.message);
    }
}
