//! The plan: from one frame's result, the pairs (A, B) for a bond, ranked,
//! each with the crossing C and the pose to put A down in.
//!
//! 1. Every single fibre gets its smoothed centreline
//!    ([`geometry::centreline`]); every object's skeleton goes into one
//!    [`Grid`], the nearest other object's edge a cell or two away. When
//!    the analysis gave the frame's [`Foreground`], its edge pixels go
//!    into the grid instead, each with its object: the objects' edges as
//!    they are, and what no object is made of (fines, specks, fibres
//!    touching the ring) as one more object.
//! 2. A lift A is a `graspable` fibre (no tip bridged across a dim
//!    stretch: `lift_allowed`) with a point P on a straight stretch
//!    (`straight_um`, `straight_dev_um`) at least `lift_free_um` from both
//!    its ends, as near its middle as can be.
//! 3. A base B is a single fibre (`graspable`, `no_grasp_points`, or
//!    `too_close` with A as its nearest neighbour) with crossing points C on
//!    a straight stretch, at least `base_free_um` from both its ends and
//!    from any object but A (which is lifted away) and B.
//! 4. For each pair, A is turned so that its tangent at P makes the angle
//!    (`angle_deg`, then angles within `angle_tolerance_deg`) with B's at C,
//!    either side and either way round, and moved so that P lies on C. The
//!    first pose (best C first) in which A lies inside the frame and the
//!    ring and keeps `clearance_um` from every other object, and from B
//!    away from C, is the pair's pose: A's grasp points moved by it are
//!    where the grippers put them down.
//! 5. Pairs are ranked by their score (the free lengths', the clearances'
//!    and the straightness' margins, 0..1) and the best `max_pairs` kept.

use serde::Serialize;

use super::geometry::{self, Grid};
use crate::analysis::foreground::Foreground;
use crate::analysis::polyline::Polyline;
use crate::calibration::Calibration;
use crate::config::PairsParams;
use crate::contract::{AnalysisResult, FibreObject, Neighbour, NoteRule, Status};
use crate::geom::dist;
use crate::track::Rigid;

/// Half width (µm) assumed of an object that is not a single fibre (no
/// `width_um`): the widest fibres of the bench's pulp.
pub const CLUSTER_HALF_WIDTH_UM: f64 = 25.0;

/// Step (px) between the candidate crossing points along B.
const STEP_PX: f64 = 2.0;

/// Side of the grid's cells (px): about the clearance's reach, so that a
/// query looks at a few cells of few points.
const GRID_CELL_PX: f64 = 12.0;

/// Crossing points tried per pair at most, best first.
const TRIES_PER_PAIR: usize = 8;

/// Margin (px) the plan keeps beyond every stated clearance: the skeleton's
/// own error, so that the truth, not only the skeleton, keeps it.
const MARGIN_PX: f64 = 1.5;

/// Margin (px) A put down keeps beyond `clearance_um` and [`MARGIN_PX`]:
/// the foreground's edge pixels are a pixel's step apart and the edge
/// itself lies up to half a pixel beyond a pixel's centre, while the
/// clearance is to hold from the fibres' true edges.
const EDGE_MARGIN_PX: f64 = 1.0;

/// The footprint's first pass looks at every this many of A's points (a
/// few px apart, well within the clearance): most poses that do not fit
/// are refused by it.
const COARSE_STRIDE: usize = 8;

/// Step (px) between the samples of the unlisted foreground's runs.
const FOREGROUND_STEP: u32 = 2;

/// Half width (px) counted for a sample of the unlisted foreground: the
/// half step to the pixels between samples, and the pixel's own half.
const FOREGROUND_HALF_PX: f64 = 1.0;

/// One fibre of a pair: its track and its place in the frame's result.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub struct PairMember {
    /// The fibre's `track_id` (`None` when the service does not track).
    pub track_id: Option<u64>,
    /// Its index in `objects` of the frame planned on.
    pub object: u32,
}

/// The free lengths (µm) on both sides of the crossing, along each fibre:
/// from its first skeleton end to C, and from C to its other end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct FreeLengths {
    /// A's, in the order of its skeleton.
    pub lift: [f64; 2],
    /// B's, in the order of its skeleton.
    pub base: [f64; 2],
}

/// One proposed pair.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct PairPlan {
    /// A, the fibre to lift and lay across B.
    pub lift: PairMember,
    /// B, the fibre that stays.
    pub base: PairMember,
    /// C, where A will cross B (px).
    pub crossing_px: [f64; 2],
    /// C in stage µm, when a calibration is configured.
    pub crossing_stage_um: Option<[f64; 2]>,
    /// The crossing's angle (degrees, 0..=90).
    pub angle_deg: f64,
    /// The free lengths of A (once put down) and B on both sides of C (µm).
    pub free_um: FreeLengths,
    /// A's grasp points now (its `grasp.points_px`).
    pub grasp_px: [[f64; 2]; 2],
    /// Where A's two grasp points must be put down (px), in the order of
    /// its `grasp.points_px`.
    pub place_px: [[f64; 2]; 2],
    /// The same in stage µm, when a calibration is configured.
    pub place_stage_um: Option<[[f64; 2]; 2]>,
    /// How far A turns between its grasp and its put-down (degrees, from
    /// +x towards +y).
    pub turn_deg: f64,
    /// How good the pair is, 0..1 (its margins over the free lengths,
    /// the clearances and the straightness asked): higher is better.
    pub score: f64,
}

/// A pair with the shapes the check needs later: A's and B's centrelines
/// as they lay in the frame planned on, and A's pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The pair as proposed.
    pub pair: PairPlan,
    /// A's centreline before the move (px).
    pub lift_line: Polyline,
    /// B's centreline (px).
    pub base_line: Polyline,
    /// The motion that puts A down (px).
    pub placement: Rigid,
    /// A's half width (px).
    pub lift_half_px: f64,
    /// B's half width (px).
    pub base_half_px: f64,
    /// How far (px) the frame's foreground reached beyond A's centreline's
    /// first and last points ([`super::extent::reach_beyond`]): with it the
    /// check finds how far A slid along itself by its tips. `None` without
    /// the foreground, or when a tip could not be measured.
    pub lift_reach_px: Option<[f64; 2]>,
}

/// A single fibre's centreline and half width, in px.
struct Body {
    line: Polyline,
    half: f64,
}

/// A lift's crossing point: arc length, tangent.
struct LiftPoint {
    s: f64,
    tangent: [f64; 2],
}

/// A crossing point on a base.
struct BaseCandidate {
    s: f64,
    at: [f64; 2],
    tangent: [f64; 2],
    deviation: f64,
    /// The nearest objects (index, edge distance px), nearest first: the
    /// nearest but A counts. Found when first asked for (most candidates
    /// are never tried).
    nearest: std::cell::OnceCell<[(usize, f64); 2]>,
}

/// The parameters in px for one frame.
struct Px {
    base_free: f64,
    lift_free: f64,
    clearance: f64,
    straight_half: f64,
    straight_dev: f64,
    cluster_half: f64,
    /// How far beyond a point of the grid its object's edge may lie.
    obstacle_half: f64,
}

/// The pairs proposed for `result`, best first (at most `max_pairs`),
/// clear of its `foreground` no object is made of, if given (without it,
/// the plan sees only the objects, and may lay A on a fine or a fibre
/// touching the ring).
pub fn plan(
    result: &AnalysisResult,
    foreground: Option<&Foreground>,
    params: &PairsParams,
    cal: &Calibration,
) -> Vec<Planned> {
    plan_by(result, foreground, params, cal, true)
}

/// [`plan`] with every distance asked of every point of the frame (a grid
/// of one cell): the obvious rule the grid's cells must agree with.
#[cfg(test)]
pub(super) fn plan_exact(
    result: &AnalysisResult,
    foreground: Option<&Foreground>,
    params: &PairsParams,
    cal: &Calibration,
) -> Vec<Planned> {
    plan_by(result, foreground, params, cal, false)
}

/// [`plan`], on a grid of cells or (`grid_cells` false) of one cell.
fn plan_by(
    result: &AnalysisResult,
    foreground: Option<&Foreground>,
    params: &PairsParams,
    cal: &Calibration,
    grid_cells: bool,
) -> Vec<Planned> {
    let um = result.um_per_px;
    if !(um.is_finite() && um > 0.0) {
        return Vec::new();
    }
    let px = Px {
        base_free: params.base_free_um / um,
        lift_free: params.lift_free_um / um,
        clearance: params.clearance_um / um + MARGIN_PX + EDGE_MARGIN_PX,
        straight_half: params.straight_um / um / 2.0,
        straight_dev: params.straight_dev_um / um,
        cluster_half: CLUSTER_HALF_WIDTH_UM / um,
        obstacle_half: if foreground.is_some() {
            FOREGROUND_HALF_PX
        } else {
            2.0 * CLUSTER_HALF_WIDTH_UM / um
        },
    };
    let objects = &result.objects;
    let bodies: Vec<Option<Body>> = objects.iter().map(|o| body(o, um)).collect();
    let pixels = foreground.is_some();
    let half = |i: usize| match bodies.get(i) {
        Some(b) if !pixels => b.as_ref().map_or(px.cluster_half, |b| b.half),
        _ => FOREGROUND_HALF_PX,
    };
    let lifts: Vec<(usize, LiftPoint)> = objects
        .iter()
        .enumerate()
        .filter(|(_, o)| lift_allowed(o))
        .filter_map(|(i, _)| Some((i, lift_point(bodies[i].as_ref()?, &px)?)))
        .collect();
    // A base is `too_close` only to a lift (`base_allowed`): the others
    // need no crossing points.
    let lift_ids: Vec<u32> = lifts.iter().map(|(i, _)| objects[*i].id).collect();
    let bases: Vec<(usize, Vec<BaseCandidate>)> = objects
        .iter()
        .enumerate()
        .filter(|(_, o)| lift_ids.iter().any(|&id| base_allowed(o, id)))
        .filter_map(|(i, _)| {
            let b = bodies[i].as_ref()?;
            let c = base_candidates(b, &px);
            (!c.is_empty()).then_some((i, c))
        })
        .collect();

    if lifts.is_empty() || bases.is_empty() {
        return Vec::new();
    }

    let points: Vec<(usize, [f64; 2])> = match foreground {
        // The edges, each pixel with its object; what no object is made
        // of as one more "object" past the last.
        Some(f) => geometry::edge_points(f, FOREGROUND_STEP, objects.len()),
        None => geometry::skeleton_points(objects),
    };
    // The obvious rule asks every point: one cell over the whole frame.
    let cell = if grid_cells {
        GRID_CELL_PX
    } else {
        result.width.max(result.height).max(1) as f64
    };
    let grid = Grid::from_points(cell, result.width, result.height, &points);
    let obstacles = Obstacles { grid };

    let angles = angles(params.angle_deg, params.angle_tolerance_deg);
    let mut out = Vec::new();
    for (ai, lp) in &lifts {
        let a = bodies[*ai].as_ref().expect("a lift is a single fibre");
        for (bi, cands) in &bases {
            if ai == bi || !base_allowed(&objects[*bi], objects[*ai].id) {
                continue;
            }
            let b = bodies[*bi].as_ref().expect("a base is a single fibre");
            if let Some(p) = pair(
                result, *ai, lp, a, *bi, b, cands, &angles, &obstacles, &px, &half, params, cal,
            ) {
                out.push(p);
            }
        }
    }
    out.sort_by(|x, y| y.pair.score.total_cmp(&x.pair.score));
    out.truncate(params.max_pairs);
    if let Some(f) = foreground {
        for p in &mut out {
            // How far the foreground reaches beyond A's centreline's ends,
            // for the check to find A's tips by.
            p.lift_reach_px = super::extent::reach_beyond(f, &p.lift_line);
        }
    }
    out
}

/// A single fibre's centreline, long enough to hold a crossing.
fn body(o: &FibreObject, um: f64) -> Option<Body> {
    if !o.status.is_single_fibre() || o.skeleton_px.len() < 8 {
        return None;
    }
    Some(Body {
        line: geometry::centreline(&o.skeleton_px),
        half: o.width_um.unwrap_or(2.0 * CLUSTER_HALF_WIDTH_UM) / um / 2.0,
    })
}

/// B may be `too_close` only to A.
/// Whether `a` may be lifted: `graspable`, and all of it in its
/// centreline. A tip the analysis bridged across a dim stretch
/// (`tip_bridged`) is part of the fibre but not of its skeleton: lifted,
/// it moves with A, and the plan, which places A's centreline, cannot say
/// where it lands (on the generated frames such a tip, up to 700 µm,
/// came down within the clearance of another fibre or across the ring).
fn lift_allowed(a: &FibreObject) -> bool {
    a.status == Status::Graspable
        && a.grasp.is_some()
        && !a
            .reason
            .as_ref()
            .is_some_and(|r| r.notes.iter().any(|n| n.rule == NoteRule::TipBridged))
}

fn base_allowed(b: &FibreObject, lift_id: u32) -> bool {
    match b.status {
        Status::Graspable | Status::NoGraspPoints => true,
        Status::TooClose => matches!(
            b.reason.as_ref().and_then(|r| r.neighbour),
            Some(Neighbour::Object(id)) if id == lift_id
        ),
        _ => false,
    }
}

/// The angles tried: the asked one, then half the tolerance and the whole
/// of it on either side (within 0..=90).
fn angles(deg: f64, tol: f64) -> Vec<f64> {
    let mut v = vec![deg];
    for k in [tol / 2.0, tol] {
        for a in [deg - k, deg + k] {
            if k > 0.0 && a > 0.0 && a <= 90.0 && !v.contains(&a) {
                v.push(a);
            }
        }
    }
    v
}

/// A's crossing point: on a straight stretch, free on both sides, as near
/// its middle as can be.
fn lift_point(a: &Body, px: &Px) -> Option<LiftPoint> {
    let len = a.line.length();
    let mid = len / 2.0;
    let lo = px.lift_free.max(px.straight_half);
    let mut k = 0.0;
    while k <= mid {
        for s in [mid - k, mid + k] {
            if s >= lo
                && len - s >= lo
                && geometry::deviation(&a.line, s, px.straight_half) <= px.straight_dev
            {
                return Some(LiftPoint {
                    s,
                    tangent: geometry::tangent(&a.line, s, px.straight_half),
                });
            }
        }
        k += STEP_PX;
    }
    None
}

/// B's crossing points, best first: straight, free of B's ends and of
/// other objects (A aside, which the pair decides).
fn base_candidates(b: &Body, px: &Px) -> Vec<BaseCandidate> {
    let len = b.line.length();
    let lo = px.base_free.max(px.straight_half);
    let mut out = Vec::new();
    let mut s = lo;
    while s <= len - lo {
        let dev = geometry::deviation(&b.line, s, px.straight_half);
        if dev <= px.straight_dev {
            let at = b.line.point_at(s);
            out.push(BaseCandidate {
                s,
                at,
                tangent: geometry::tangent(&b.line, s, px.straight_half),
                deviation: dev,
                nearest: std::cell::OnceCell::new(),
            });
        }
        s += STEP_PX;
    }
    // Nearest the middle first: the free lengths' margin is the smaller one.
    out.sort_by(|x, y| {
        let m = |c: &BaseCandidate| c.s.min(len - c.s);
        m(y).total_cmp(&m(x))
    });
    out
}

/// The two objects nearest to `at` (but `bi`), by edge distance (px).
fn nearest_two(
    at: [f64; 2],
    bi: usize,
    grid: &Grid,
    px: &Px,
    half: &impl Fn(usize) -> f64,
) -> [(usize, f64); 2] {
    let reach = px.base_free + px.obstacle_half + MARGIN_PX;
    let none = (usize::MAX, f64::INFINITY);
    grid.two_least_gaps(at, reach, |o| o != bi, half)
        .map(|n| n.map_or(none, |(o, d)| (o.object, d)))
}

/// The best pose of A across B, if any fits.
#[allow(clippy::too_many_arguments)]
fn pair(
    result: &AnalysisResult,
    ai: usize,
    lp: &LiftPoint,
    a: &Body,
    bi: usize,
    b: &Body,
    cands: &[BaseCandidate],
    angles: &[f64],
    obstacles: &Obstacles,
    px: &Px,
    half: &impl Fn(usize) -> f64,
    params: &PairsParams,
    cal: &Calibration,
) -> Option<Planned> {
    let p_at = a.line.point_at(lp.s);
    let blen = b.line.length();
    let alen = a.line.length();
    let mut tried = 0;
    for c in cands {
        // C's distance to the nearest object but A.
        let nearest = c
            .nearest
            .get_or_init(|| nearest_two(c.at, bi, &obstacles.grid, px, half));
        let free_c = if nearest[0].0 == ai {
            nearest[1].1
        } else {
            nearest[0].1
        };
        if free_c < px.base_free + MARGIN_PX {
            continue;
        }
        tried += 1;
        if tried > TRIES_PER_PAIR {
            break;
        }
        let tb = heading(c.tangent);
        let ta = heading(lp.tangent);
        for &deg in angles {
            for side in [1.0, -1.0] {
                for flip in [0.0, std::f64::consts::PI] {
                    let phi = tb + side * deg.to_radians() + flip - ta;
                    let r = Rigid {
                        angle_rad: phi,
                        translation: [0.0, 0.0],
                    };
                    let rp = r.apply(p_at);
                    let m = Rigid {
                        angle_rad: phi,
                        translation: [c.at[0] - rp[0], c.at[1] - rp[1]],
                    };
                    let Some(clear) = footprint_clear(
                        result, ai, a, lp.s, &m, bi, b.half, deg, obstacles, px, half,
                    ) else {
                        continue;
                    };
                    let grasp = result.objects[ai]
                        .grasp
                        .as_ref()
                        .expect("a lift has a grasp");
                    let place_px = grasp.points_px.map(|g| m.apply(g));
                    let um = result.um_per_px;
                    let free_um = FreeLengths {
                        lift: [lp.s * um, (alen - lp.s) * um],
                        base: [c.s * um, (blen - c.s) * um],
                    };
                    let need = params.lift_free_um.max(params.base_free_um).max(1e-9);
                    let free_margin = (free_um.lift[0].min(free_um.lift[1]))
                        .min(free_um.base[0].min(free_um.base[1]))
                        / (2.0 * need);
                    let clear_margin =
                        (clear.min(free_c) / (2.0 * px.clearance.max(1e-9))).min(1.0);
                    let straight = 1.0 - c.deviation / px.straight_dev.max(1e-9);
                    let on_angle = 1.0 - (deg - params.angle_deg).abs() / 90.0;
                    let score = (0.35 * free_margin.min(1.0)
                        + 0.35 * clear_margin
                        + 0.15 * straight.clamp(0.0, 1.0)
                        + 0.15 * on_angle)
                        .clamp(0.0, 1.0);
                    let stage = |p: [f64; 2]| cal.to_stage(p);
                    let turn_deg = crate::track::motion::wrap_angle(phi).to_degrees();
                    let o = |i: usize| PairMember {
                        track_id: result.objects[i].track_id,
                        object: result.objects[i].id,
                    };
                    return Some(Planned {
                        pair: PairPlan {
                            lift: o(ai),
                            base: o(bi),
                            crossing_px: round2(c.at),
                            crossing_stage_um: stage(c.at).map(round2),
                            angle_deg: deg,
                            free_um: FreeLengths {
                                lift: free_um.lift.map(round1),
                                base: free_um.base.map(round1),
                            },
                            grasp_px: grasp.points_px,
                            place_px: place_px.map(round2),
                            place_stage_um: place_px
                                .iter()
                                .map(|p| stage(*p).map(round2))
                                .collect::<Option<Vec<_>>>()
                                .map(|v| [v[0], v[1]]),
                            turn_deg: (turn_deg * 100.0).round() / 100.0,
                            score: (score * 1000.0).round() / 1000.0,
                        },
                        lift_line: a.line.clone(),
                        base_line: b.line.clone(),
                        placement: m,
                        lift_half_px: a.half,
                        base_half_px: b.half,
                        lift_reach_px: None,
                    });
                }
            }
        }
    }
    None
}

/// What A put down must keep clear of: the grid of the frame's edge
/// points (or skeletons).
struct Obstacles {
    grid: Grid,
}

/// How far (px) from a point of A put down the footprint check looks for
/// another object's points: the clearance, A's half width, the obstacle's
/// and a little more.
fn footprint_reach(px: &Px, a_half: f64) -> f64 {
    px.clearance + a_half + px.obstacle_half + 2.0
}

/// How far (px) along A from C the crossing reaches: B is that near A
/// only there. Beyond it A must keep the clearance from B too: a straight
/// crossing at `deg` of fibres `a_half` and `b_half` px half wide reaches
/// `clearance` px (the stated one with the plan's margins) there.
fn crossing_zone(clearance: f64, a_half: f64, b_half: f64, deg: f64) -> f64 {
    (clearance + a_half + b_half) / deg.to_radians().sin().max(0.05) + a_half
}

/// `crossing_zone` for the stated `clearance_um` at `um` µm/px, with the
/// margins the plan keeps beyond it: where along A (px from C) the plan
/// lets B come nearer than the clearance.
///
/// ```
/// use fibregrasp::pairs::plan::crossing_zone_px;
/// // 150 µm at 11 µm/px and 2.5 px of margins, fibres 2 px half wide, 90°.
/// assert!((crossing_zone_px(150.0, 11.0, 2.0, 2.0, 90.0) - (150.0 / 11.0 + 2.5 + 6.0)).abs() < 1e-9);
/// ```
pub fn crossing_zone_px(clearance_um: f64, um: f64, a_half: f64, b_half: f64, deg: f64) -> f64 {
    crossing_zone(
        clearance_um / um + MARGIN_PX + EDGE_MARGIN_PX,
        a_half,
        b_half,
        deg,
    )
}

/// Whether A, moved by `m`, lies inside the frame and the ring and clear
/// of every other object (and of B away from the crossing at arc `s_p`
/// of A); its least edge distance (px) to them if so.
///
#[allow(clippy::too_many_arguments)]
fn footprint_clear(
    result: &AnalysisResult,
    ai: usize,
    a: &Body,
    s_p: f64,
    m: &Rigid,
    bi: usize,
    b_half: f64,
    deg: f64,
    obstacles: &Obstacles,
    px: &Px,
    half: &impl Fn(usize) -> f64,
) -> Option<f64> {
    let (w, h) = (result.width as f64, result.height as f64);
    let edge = px.clearance + a.half;
    let window = crossing_zone(px.clearance, a.half, b_half, deg);
    let reach = footprint_reach(px, a.half);
    let grid = &obstacles.grid;
    let ring = result
        .ring
        .as_ref()
        .map(|r| (r.center_px, r.inner_radius_px - edge));
    let inside = |q: [f64; 2]| {
        q[0] >= edge
            && q[1] >= edge
            && q[0] <= w - 1.0 - edge
            && q[1] <= h - 1.0 - edge
            && ring.is_none_or(|(c, r)| dist(q, c) <= r)
    };
    // The motion's sine and cosine once (as `Rigid::apply` computes them).
    let (sn, cs) = m.angle_rad.sin_cos();
    let t = m.translation;
    let mv = |p: [f64; 2]| [cs * p[0] - sn * p[1] + t[0], sn * p[0] + cs * p[1] + t[1]];
    // Both ends first: most poses that do not fit leave the frame or the ring.
    let pts = a.line.points();
    if let (Some(first), Some(last)) = (pts.first(), pts.last()) {
        if !inside(mv(*first)) || !inside(mv(*last)) {
            return None;
        }
    }
    let cum = a.line.cumulative();
    let mut least = f64::INFINITY;
    let mut gap_at = |i: usize| -> Option<()> {
        let q = mv(pts[i]);
        if !inside(q) {
            return None;
        }
        let near_c = (cum[i] - s_p).abs() <= window;
        let keep = |o: usize| o != ai && (o != bi || !near_c);
        if let Some((_, d)) = grid.least_gap(q, reach, keep, half) {
            let gap = d - a.half;
            if gap < px.clearance {
                return None;
            }
            least = least.min(gap);
        }
        Some(())
    };
    // Every few points first, the farthest from C first: most poses that
    // do not fit meet an object within a few of them, and far from C,
    // where A sweeps the most and B is not near, sooner (the answer does
    // not depend on the order: 60 % fewer queries on the bench's seed 1);
    // then every other point, and the last.
    let n = pts.len();
    for i in farthest_first(cum, s_p, COARSE_STRIDE) {
        gap_at(i)?;
    }
    for i in (0..n).filter(|i| (i % 2 == 0 || i + 1 == n) && i % COARSE_STRIDE != 0) {
        gap_at(i)?;
    }
    Some(least)
}

/// Every `stride`-th index of the arc lengths `cum` (increasing, from 0),
/// the farthest from arc `s` first: from whichever end is farther, inward.
///
/// ```
/// use fibregrasp::pairs::plan::farthest_first;
/// let cum: Vec<f64> = (0..10).map(|i| i as f64).collect();
/// assert_eq!(farthest_first(&cum, 3.0, 2).collect::<Vec<_>>(), [8, 0, 6, 2, 4]);
/// ```
pub fn farthest_first(cum: &[f64], s: f64, stride: usize) -> impl Iterator<Item = usize> + '_ {
    let stride = stride.max(1);
    let (mut lo, mut hi) = (0, cum.len().div_ceil(stride));
    std::iter::from_fn(move || {
        if lo >= hi {
            return None;
        }
        let (i, j) = (lo * stride, (hi - 1) * stride);
        if (cum[i] - s).abs() >= (cum[j] - s).abs() {
            lo += 1;
            Some(i)
        } else {
            hi -= 1;
            Some(j)
        }
    })
}

/// The angle of a direction (radians, from +x towards +y).
fn heading(v: [f64; 2]) -> f64 {
    v[1].atan2(v[0])
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

fn round2(p: [f64; 2]) -> [f64; 2] {
    p.map(|v| (v * 100.0).round() / 100.0)
}
