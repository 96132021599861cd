//! The check: after the bench put A down, does it cross B, where, at what
//! angle, and how far from the plan?
//!
//! A laid across B makes one blob, which the analysis reports as one
//! `overlapping` (or `too_long`) object with one `track_id`. The two are
//! told apart inside it by their shapes before the move, which the plan
//! kept ([`Planned`]): each is found by fitting its own centreline rigidly
//! to the skeletons of the frame (a few rounds of nearest points and
//! [`fit_rigid`], as ICP), B from where it lay, A from where the plan put
//! it, A's fit leaving out the skeleton pixels along B. Their fitted
//! centrelines then cross (or do not) at a point measured to a fraction of
//! a pixel, at an angle from their tangents there. So both track ids keep
//! meaning their fibres through the move, whichever of them the tracker
//! gave the merged object.
//!
//! With the frame's foreground, A is also fitted to the middles of the
//! foreground no object is made of (A put down may join the ring's blob),
//! and the fit's slide along A, which a straight fibre's pixels cannot fix,
//! is set by A's tips ([`super::extent::slide`]): the bar of A's length,
//! tips as the plan measured them, where the foreground has it. A's points
//! beyond the ring's inner edge (under the ring, where nothing is seen)
//! are not looked for.
//!
//! B's fit starts from the shift across B (within `search_um`) that puts
//! the most of B on the frame's skeletons, not from where B lay: B pushed
//! off a fine that lay along it leaves the fine where B was, which a fit
//! from there stays on.
//!
//! C and the angle are measured near C ([`super::near_c`]): each fibre's
//! foreground middles (without a foreground, skeleton pixels) within half
//! of `straight_um` of C (and a few pixels beyond), the junction aside,
//! each side of it fitted by a straight line: the angle is of the chords
//! through those lines, C where the fibres' centrelines meet.
//! With the foreground, A crosses B only where A's line shows A's
//! foreground on both sides of B next to it: a fit of A that slid along
//! itself onto B (A slid partly under the ring) is no crossing; and where
//! A's fitted part does not reach B, A still crosses B when its line,
//! extended, shows that: the part of A beyond a dim stretch, which the
//! plan did not see as A.
//!
//! The verdict, first that applies: `lost` (A or B not found within
//! `search_um` of where it should be), `moved` (B moved by more than
//! `moved_um` at some point), `crossed` (the fitted centrelines cross, or
//! A's line runs on across B as above), `not_crossed`.

use serde::Serialize;

use super::extent::{self, Mask};
use super::geometry::{self, Grid};
use super::near_c;
use super::plan::{FreeLengths, Planned};
use crate::analysis::foreground::{Foreground, RING_INSET_PX};
use crate::analysis::polyline::Polyline;
use crate::calibration::Calibration;
use crate::config::PairsParams;
use crate::contract::AnalysisResult;
use crate::geom::dist;
use crate::track::{fit_rigid, Rigid};

/// Rounds of nearest points and fit.
const ROUNDS: usize = 12;

/// Share of a fibre's centreline that must find skeleton pixels for the
/// fibre to be found.
const FOUND_SHARE: f64 = 0.5;

/// How near (px) the skeleton must be for the first slide along A: a
/// put-down's error across A and its turn over half its length.
const LOOSE_PX: f64 = 8.0;

/// The final rounds' reach (px): the skeleton's own jitter.
const TIGHT_PX: f64 = 2.5;

/// What the check says.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PairVerdict {
    /// A lies across B, B where it lay.
    Crossed,
    /// A and B were found, B where it lay, and they do not cross.
    NotCrossed,
    /// B moved beyond `moved_um` from where it lay.
    Moved,
    /// A or B was not found near where it should be.
    Lost,
}

impl PairVerdict {
    /// Its wire name.
    pub fn as_str(self) -> &'static str {
        match self {
            PairVerdict::Crossed => "crossed",
            PairVerdict::NotCrossed => "not_crossed",
            PairVerdict::Moved => "moved",
            PairVerdict::Lost => "lost",
        }
    }
}

/// How far the crossing made is from the plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct PairDeviation {
    /// C measured to C planned (µm).
    pub crossing_um: f64,
    /// The angle measured minus the angle planned (degrees).
    pub angle_deg: f64,
    /// Each free length measured minus planned (µm).
    pub free_um: FreeLengths,
    /// Where A's grasp points are now, to where the plan put them (µm).
    pub place_um: [f64; 2],
}

/// The check of one pair.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct PairCheck {
    /// The verdict.
    pub outcome: PairVerdict,
    /// Why, in a sentence with the figures.
    pub message: String,
    /// C measured (px), when they cross.
    pub crossing_px: Option<[f64; 2]>,
    /// C measured in stage µm, with a calibration.
    pub crossing_stage_um: Option<[f64; 2]>,
    /// The angle measured (degrees, 0..=90), when they cross.
    pub angle_deg: Option<f64>,
    /// Whether that angle is within `angle_tolerance_deg` of the angle asked.
    pub angle_within_tolerance: Option<bool>,
    /// The free lengths measured on both sides of C (µm).
    pub free_um: Option<FreeLengths>,
    /// The measured against the plan, when they cross.
    pub deviation: Option<PairDeviation>,
    /// Farthest B moved from where it lay (µm), when found.
    pub base_moved_um: Option<f64>,
    /// Where A's grasp points are now (px), when A was found.
    pub lift_grasp_px: Option<[[f64; 2]; 2]>,
    /// The objects of the frame A and B were found in (A's, B's): the same
    /// one when they make one blob.
    pub objects: [Option<u32>; 2],
}

/// A fibre's centreline fitted to the frame's skeletons.
struct Fit {
    motion: Rigid,
    /// Share of the centreline's points that found a skeleton pixel.
    share: f64,
    /// The object most of them found.
    object: Option<usize>,
}

/// Fits `line`, first moved by `start`, to the grid's points that `keep`
/// accepts; `reach` px at first, [`TIGHT_PX`] at last. Points of `line`
/// that `skip` (as moved) are left out.
fn fit(
    line: &Polyline,
    start: Rigid,
    grid: &Grid,
    reach: f64,
    keep: &impl Fn(usize, [f64; 2]) -> bool,
    skip: &impl Fn([f64; 2]) -> bool,
) -> Fit {
    let mut m = start;
    let pts = line.points();
    let mut share = 0.0;
    let mut counts = std::collections::HashMap::new();
    for round in 0..ROUNDS {
        let t = round as f64 / (ROUNDS - 1) as f64;
        let r = reach * (1.0 - t) + TIGHT_PX.min(reach) * t;
        let (mut from, mut to) = (Vec::new(), Vec::new());
        let mut used = 0usize;
        counts.clear();
        for p in pts {
            let q = m.apply(*p);
            if skip(q) {
                continue;
            }
            used += 1;
            if let Some((o, _)) = grid.nearest_where(q, r, |o| keep(o.object, o.at)) {
                from.push(*p);
                to.push(o.at);
                *counts.entry(o.object).or_insert(0usize) += 1;
            }
        }
        share = if used == 0 {
            0.0
        } else {
            from.len() as f64 / used as f64
        };
        match fit_rigid(&from, &to) {
            Some(f) if from.len() >= 4 => m = f,
            _ => break,
        }
    }
    Fit {
        motion: m,
        share,
        object: counts.into_iter().max_by_key(|(_, n)| *n).map(|(o, _)| o),
    }
}

/// How many of `line`'s points, moved by `m` (those `skip` leaves out
/// aside), lie within `radius` px of a skeleton pixel `keep` accepts.
fn covered(
    line: &Polyline,
    m: &Rigid,
    radius: f64,
    grid: &Grid,
    keep: &impl Fn(usize, [f64; 2]) -> bool,
    skip: &impl Fn([f64; 2]) -> bool,
) -> usize {
    line.points()
        .iter()
        .map(|p| m.apply(*p))
        .filter(|q| !skip(*q))
        .filter(|q| {
            grid.nearest_where(*q, radius, |o| keep(o.object, o.at))
                .is_some()
        })
        .count()
}

/// `m` slid along the line it puts `line` on by the whole pixels (within
/// `reach`; every other pixel, then the best's neighbours) that put the
/// most of `line` within `radius` of the skeleton (the least slide of
/// those).
#[allow(clippy::too_many_arguments)]
fn slid(
    line: &Polyline,
    m: Rigid,
    grid: &Grid,
    reach: f64,
    radius: f64,
    keep: &impl Fn(usize, [f64; 2]) -> bool,
    skip: &impl Fn([f64; 2]) -> bool,
) -> Rigid {
    let pts = line.points();
    let (Some(first), Some(last)) = (pts.first(), pts.last()) else {
        return m;
    };
    let (a, b) = (m.apply(*first), m.apply(*last));
    let d = dist(a, b);
    if d < 1.0 {
        return m;
    }
    let u = [(b[0] - a[0]) / d, (b[1] - a[1]) / d];
    let shifted = |k: i64| Rigid {
        angle_rad: m.angle_rad,
        translation: [
            m.translation[0] + k as f64 * u[0],
            m.translation[1] + k as f64 * u[1],
        ],
    };
    let r = (reach / 2.0).ceil() as i64;
    let score = |k: i64| covered(line, &shifted(k), radius, grid, keep, skip);
    let better = |c: usize, k: i64, best: (usize, i64)| {
        c > best.0 || (c == best.0 && k.abs() < best.1.abs())
    };
    let mut best = (score(0), 0i64);
    for k in (-r..=r).map(|k| 2 * k).filter(|k| *k != 0) {
        let c = score(k);
        if better(c, k, best) {
            best = (c, k);
        }
    }
    for k in [best.1 - 1, best.1 + 1] {
        let c = score(k);
        if better(c, k, best) {
            best = (c, k);
        }
    }
    shifted(best.1)
}

/// Share of A's bar (its centreline with the tips' reaches) that must lie
/// on foreground for the tips to set A's slide.
const BAR_SHARE: f64 = 0.4;

/// Checks `planned` on `result` (a frame after A was put down), with the
/// frame's `foreground` when known.
pub fn check(
    planned: &Planned,
    result: &AnalysisResult,
    foreground: Option<&Foreground>,
    params: &PairsParams,
    cal: &Calibration,
) -> PairCheck {
    let um = result.um_per_px;
    let plan = &planned.pair;
    let mut out = PairCheck {
        outcome: PairVerdict::Lost,
        message: String::new(),
        crossing_px: None,
        crossing_stage_um: None,
        angle_deg: None,
        angle_within_tolerance: None,
        free_um: None,
        deviation: None,
        base_moved_um: None,
        lift_grasp_px: None,
        objects: [None, None],
    };
    if !(um.is_finite() && um > 0.0) {
        out.message = format!("the frame's um_per_px ({um}) is no calibration");
        return out;
    }
    let mut points = geometry::skeleton_points(&result.objects);
    let reach = params.search_um / um;
    let unlisted = result.objects.len();
    let id = |i: Option<usize>| i.filter(|i| *i < unlisted).map(|i| result.objects[i].id);
    // Where A may be: where the plan put it, slid along itself by up to its
    // length and `search_um`.
    let region = {
        let b = geometry::bbox(geometry::moved(&planned.lift_line, &planned.placement).points());
        let m = planned.lift_line.length() + reach + 4.0 * LOOSE_PX;
        [b[0] - m, b[1] - m, b[2] + m, b[3] + m]
    };
    let mask = foreground.map(|f| Mask::new(f, region, |_| true));
    if let Some(f) = foreground {
        // What no object is made of, as points to fit A to: the middles of
        // its thin runs, one more "object" past the last.
        let longest = 3.0 * planned.lift_half_px + 2.0;
        for p in Mask::new(f, region, |o| o.is_none()).middles(longest) {
            points.push((unlisted, p));
        }
    }
    let grid = Grid::from_points(8.0, result.width, result.height, &points);

    // B from where it lay: first the shift across B (within `search_um`)
    // that puts the most of it on the frame's skeletons, then the fit from
    // there. A fit from where B lay with a reach of `search_um` can stay
    // on what lay under B (a fine along it, left behind when B was
    // pushed), or turn onto A's skeleton where a dim stretch of B is not
    // listed.
    let keep_b = |o: usize, _: [f64; 2]| o != unlisted;
    let b_start = across(&planned.base_line, &grid, reach, &keep_b);
    let b = fit(
        &planned.base_line,
        b_start,
        &grid,
        LOOSE_PX,
        &keep_b,
        &|_| false,
    );
    out.objects[1] = id(b.object);
    if b.share < FOUND_SHARE {
        out.message = format!(
            "B (track {}) was not found within {} µm of where it lay ({:.0} % of it seen)",
            show(plan.base.track_id),
            params.search_um,
            100.0 * b.share
        );
        return out;
    }
    let base_now = geometry::moved(&planned.base_line, &b.motion);
    let moved_px = planned
        .base_line
        .points()
        .iter()
        .map(|p| dist(*p, b.motion.apply(*p)))
        .fold(0.0, f64::max);
    out.base_moved_um = Some(round1(moved_px * um));

    // A from where the plan put it, B's pixels aside.
    let along_b = planned.base_half_px + planned.lift_half_px + TIGHT_PX;
    let near_b = |q: [f64; 2]| near_line(&base_now, q, along_b);
    // Along a straight fibre a fit cannot tell how far A slid along itself
    // (every shift along the line matches as well, and a put-down that
    // missed B may lie far along): the slide is the one that covers A's
    // skeleton best, ends included: first loosely from the plan's pose,
    // then tightly after the fit.
    let keep_a = |_: usize, at: [f64; 2]| !near_b(at);
    // Where nothing can be seen (beyond the ring's inner edge, under the
    // ring), A's points are not looked for: A slid partly under the ring
    // is found by what of it lies in the well.
    let well = result
        .ring
        .as_ref()
        .map(|r| (r.center_px, r.inner_radius_px - RING_INSET_PX));
    let hidden = |q: [f64; 2]| well.is_some_and(|(c, r)| dist(q, c) > r);
    let skip_a = |q: [f64; 2]| near_b(q) || hidden(q);
    let along = planned.lift_line.length() + reach;
    let start = slid(
        &planned.lift_line,
        planned.placement,
        &grid,
        along,
        LOOSE_PX,
        &keep_a,
        &skip_a,
    );
    let a = fit(&planned.lift_line, start, &grid, reach, &keep_a, &skip_a);
    let end = slid(
        &planned.lift_line,
        a.motion,
        &grid,
        2.0 * LOOSE_PX,
        TIGHT_PX,
        &keep_a,
        &skip_a,
    );
    let a = fit(
        &planned.lift_line,
        end,
        &grid,
        2.0 * TIGHT_PX,
        &keep_a,
        &skip_a,
    );
    let mut a = a;
    // A's slide along itself from its tips, when the foreground shows them.
    if let (Some(mask), Some(tips)) = (&mask, planned.lift_reach_px) {
        let now = geometry::moved(&planned.lift_line, &a.motion);
        let u = geometry::tangent(&now, 0.0, f64::INFINITY);
        let range = planned.lift_line.length();
        if let Some(d) = extent::slide(mask, &now, tips, u, range, BAR_SHARE, hidden) {
            a.motion.translation[0] += d * u[0];
            a.motion.translation[1] += d * u[1];
        }
    }
    out.objects[0] = id(a.object);
    if a.share < FOUND_SHARE {
        out.message = format!(
            "A (track {}) was not found within {} µm of where it was to be put down ({:.0} % of it seen)",
            show(plan.lift.track_id),
            params.search_um,
            100.0 * a.share
        );
        return out;
    }
    let lift_now = geometry::moved(&planned.lift_line, &a.motion);
    // A's grasp points: where they were, through A's whole motion (the
    // plan's pose, then the fit's correction, both from the grasp frame).
    let grasp_now = plan.grasp_px.map(|g| a.motion.apply(g));
    out.lift_grasp_px = Some(grasp_now.map(round2));

    let h = params.straight_um / um / 2.0;
    // The crossing of A and B as fitted; else, with the foreground, of A's
    // line extended (up to its own length) where the frame shows A on both
    // sides of B: A's part beyond a dim stretch, which the plan did not
    // see as A, lies across B.
    let mut a_line = lift_now.clone();
    let mut crossing = geometry::crossing(&lift_now, &base_now, plan.crossing_px);
    let mut beyond_known = false;
    // With the foreground, a crossing of the fits is one where the frame
    // shows A on both sides of B: A slid along itself (its fit may slide
    // too, where A joined the ring's blob) can end short of B.
    let mut one_side = false;
    if let (Some(c), Some(mask)) = (crossing, &mask) {
        let ta = geometry::tangent(&lift_now, c.s_a, h);
        let tb = geometry::tangent(&base_now, c.s_b, h);
        if !near_c::runs_across(mask, c.at, ta, tb, planned.base_half_px) {
            crossing = None;
            one_side = true;
        }
    }
    // The frame's points near a crossing, for the straight fits there.
    let longest = 3.0 * planned.lift_half_px.max(planned.base_half_px) + 2.0;
    let points_near = |at: [f64; 2]| {
        let m = h + 2.0 * NEAR_BOX_PX;
        let near_box = [at[0] - m, at[1] - m, at[0] + m, at[1] + m];
        match foreground {
            Some(f) => Mask::new(f, near_box, |_| true).middles(longest),
            None => skeleton_within(result, near_box),
        }
    };
    let near = |ta: [f64; 2], tb: [f64; 2]| {
        (
            near_c::Near {
                tangent: ta,
                half: planned.lift_half_px,
            },
            near_c::Near {
                tangent: tb,
                half: planned.base_half_px,
            },
        )
    };
    if let (None, Some(mask)) = (crossing, &mask) {
        let by = planned.lift_line.length();
        let ext = near_c::extended(&lift_now, by);
        if let Some(c) = geometry::crossing(&ext, &base_now, plan.crossing_px) {
            let ta = geometry::tangent(&ext, c.s_a, h);
            let tb = geometry::tangent(&base_now, c.s_b, h);
            // A's line extended from its end drifts off A by what the end's
            // tangent is off (2 px at C, 26 px past the end, put A's far
            // side beyond the line's reach): where A lies near C is read
            // from the frame too, as for C itself, and either line showing
            // A on both sides of B will do (an A that ends a few pixels
            // past B shows its tip on one line and not the other).
            let across = near_c::runs_across(mask, c.at, ta, tb, planned.base_half_px) || {
                let (na, nb) = near(ta, tb);
                near_c::straight_crossing(&points_near(c.at), c.at, na, nb, h).is_some_and(
                    |(at, ua, _)| near_c::runs_across(mask, at, ua, tb, planned.base_half_px),
                )
            };
            if across {
                crossing = Some(c);
                a_line = ext;
                beyond_known = true;
            }
        }
    }
    if let Some(c) = crossing {
        let ta = geometry::tangent(&a_line, c.s_a, h);
        let tb = geometry::tangent(&base_now, c.s_b, h);
        // C and the angle from each fibre's straight fit near C.
        let (na, nb) = near(ta, tb);
        let (at, ta, tb) = near_c::straight_crossing(&points_near(c.at), c.at, na, nb, h)
            .unwrap_or((c.at, ta, tb));
        let c = geometry::Crossing { at, ..c };
        let angle = geometry::line_angle_deg(ta, tb);
        // On A's line extended, the arc counts from A's first point.
        let s_a = if beyond_known {
            c.s_a - planned.lift_line.length()
        } else {
            c.s_a
        };
        let free = FreeLengths {
            lift: [s_a * um, (lift_now.length() - s_a) * um].map(|v| round1(v.max(0.0))),
            base: [c.s_b * um, (base_now.length() - c.s_b) * um].map(round1),
        };
        let d = |x: [f64; 2], y: [f64; 2]| [x[0] - y[0], x[1] - y[1]].map(round1);
        out.crossing_px = Some(round2(c.at));
        out.crossing_stage_um = cal.to_stage(c.at).map(round2);
        out.angle_deg = Some(round2([angle, 0.0])[0]);
        out.angle_within_tolerance =
            Some((angle - params.angle_deg).abs() <= params.angle_tolerance_deg);
        out.free_um = Some(free);
        out.deviation = Some(PairDeviation {
            crossing_um: round1(dist(c.at, plan.crossing_px) * um),
            angle_deg: round2([angle - plan.angle_deg, 0.0])[0],
            free_um: FreeLengths {
                lift: d(free.lift, plan.free_um.lift),
                base: d(free.base, plan.free_um.base),
            },
            place_um: [0, 1].map(|k| round1(dist(grasp_now[k], plan.place_px[k]) * um)),
        });
    }
    let moved_um = moved_px * um;
    out.outcome = if moved_um > params.moved_um {
        PairVerdict::Moved
    } else if crossing.is_some() {
        PairVerdict::Crossed
    } else {
        PairVerdict::NotCrossed
    };
    out.message = match out.outcome {
        PairVerdict::Moved => format!(
            "B moved by up to {moved_um:.0} µm (`pairs.moved_um` is {})",
            params.moved_um
        ),
        PairVerdict::Crossed => format!(
            "A crosses B {:.0} µm from the planned C, at {:.1}° (planned {:.1}°){}",
            out.deviation.map_or(0.0, |d| d.crossing_um),
            out.angle_deg.unwrap_or(0.0),
            plan.angle_deg,
            if beyond_known {
                "; the part of A that lies across B is beyond what the plan saw of A \
                 (a dim stretch cut it then): A's free lengths and grasp points are of that part"
            } else {
                ""
            }
        ),
        _ if one_side && crossing.is_none() => "A's fit crosses B, but the frame shows A on one \
             side of B only: A ends at B, short of crossing it"
            .into(),
        _ => {
            let gap = lift_now
                .points()
                .iter()
                .map(|p| nearest_distance(&base_now, *p))
                .fold(f64::INFINITY, f64::min);
            format!(
                "A and B do not cross: their centrelines come within {:.0} µm",
                gap * um
            )
        }
    };
    out
}

/// How far (px) beyond the straight stretch the points for the straight
/// fits near C are gathered.
const NEAR_BOX_PX: f64 = 4.0;

/// The result's skeleton pixels within `bbox`, for the straight fits near
/// C without a foreground.
fn skeleton_within(result: &AnalysisResult, bbox: [f64; 4]) -> Vec<[f64; 2]> {
    result
        .objects
        .iter()
        .flat_map(|o| o.skeleton_px.iter())
        .map(|p| [p[0] as f64, p[1] as f64])
        .filter(|p| p[0] >= bbox[0] && p[0] <= bbox[2] && p[1] >= bbox[1] && p[1] <= bbox[3])
        .collect()
}

/// The shift of `line` across itself (whole pixels within `reach`,
/// perpendicular to its chord) that puts the most of it within
/// [`TIGHT_PX`] of a skeleton pixel `keep` accepts (the least shift of
/// those): where a fibre pushed across lies now.
fn across(
    line: &Polyline,
    grid: &Grid,
    reach: f64,
    keep: &impl Fn(usize, [f64; 2]) -> bool,
) -> Rigid {
    let pts = line.points();
    let (Some(first), Some(last)) = (pts.first(), pts.last()) else {
        return Rigid::IDENTITY;
    };
    let d = dist(*first, *last);
    if d < 1.0 {
        return Rigid::IDENTITY;
    }
    let n = [-(last[1] - first[1]) / d, (last[0] - first[0]) / d];
    let shifted = |k: i64| Rigid {
        angle_rad: 0.0,
        translation: [k as f64 * n[0], k as f64 * n[1]],
    };
    let r = reach.ceil() as i64;
    let mut best = (0usize, 0i64);
    for k in -r..=r {
        let c = covered(line, &shifted(k), TIGHT_PX, grid, keep, &|_| false);
        if c > best.0 || (c == best.0 && k.abs() < best.1.abs()) {
            best = (c, k);
        }
    }
    shifted(best.1)
}

/// Whether `q` lies within `d` px of the polyline's vertices.
fn near_line(line: &Polyline, q: [f64; 2], d: f64) -> bool {
    nearest_distance(line, q) <= d
}

/// Distance (px) from `q` to the polyline.
fn nearest_distance(line: &Polyline, q: [f64; 2]) -> f64 {
    let p = line.points();
    if p.len() == 1 {
        return dist(p[0], q);
    }
    p.windows(2)
        .map(|w| crate::geom::point_segment(q, w[0], w[1]).0)
        .fold(f64::INFINITY, f64::min)
}

/// A track id for a message (`-` for none).
pub fn show(id: Option<u64>) -> String {
    id.map_or_else(|| "-".into(), |i| i.to_string())
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

fn round2(p: [f64; 2]) -> [f64; 2] {
    p.map(|v| (v * 100.0).round() / 100.0)
}
