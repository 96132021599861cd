//! How well the pairs for bonds are planned and checked, against the truth
//! of generated frames (`fibregrasp::pairs`, without the service):
//!
//! 1. **plan**: on `--frames` generated frames (the generator's defaults: a
//!    full bench frame with the ring and 4–55 fibres with the hard cases),
//!    every pair the plan proposes on the analysis is judged by the truth
//!    (A a graspable single fibre, B a single fibre, no other fibre, speck
//!    or the ring within `clearance_um` of C or of A where it is put down);
//!    the plan is also run on the truth itself (its objects, statuses,
//!    centrelines and grasps), and of the frames where it finds a pair, the
//!    share where the analysis' plan finds one too is the recall. The plan's
//!    time per frame is printed (median and largest).
//! 2. **check**: `--placements` put-downs of the best pair of a frame, A
//!    moved in the layout by the simulated placement
//!    (`source::sim::place`) with errors drawn around the plan — a third
//!    near the plan (σ 1.5 px, 1.5°: `crossed`), a third shifted along A
//!    past B by 8–30 px beyond the crossing (`not_crossed`), a third with
//!    B pushed across by 2–4 × `moved_um` (`moved`) — the frame rendered and
//!    analysed again and checked (`pairs::check`). The crossing measured is
//!    compared with the true centrelines' crossing, the angle with theirs,
//!    and the verdict with the truth's.
//!
//! ```sh
//! cargo run --release --example pair_accuracy -- --frames 100 --placements 200 --seed 1
//! ```
//!
//! Each invalid pair's line gives A's and B's measures (status and rule,
//! width with its 10th and 90th percentiles, the frame's reference width,
//! length, clearance, curl, grasp span, area over length × width, notes);
//! with `PAIR_DIAG` set in the environment, so does every valid pair's, to
//! compare the two.
//!
//! `--show-wrong` prints, for each wrong verdict, the placement (its
//! errors, B's push), the plan, the truth (the true crossing, how far A's
//! ends lie from B, A's true length against the plan's, A's and B's dim
//! stretches, the true fibres near B) and the check's measurement;
//! `--crops DIR` also writes a picture of each (the frame around C, the
//! true centrelines, A where the check found it and where the plan put it,
//! the skeletons); `--only N,M,...` renders and checks only those
//! placements (the others draw their errors all the same, so these are
//! the same put-downs as in a full run).
//!
//! Exits 1 when a target is missed: a proposed pair invalid by the truth,
//! recall under 95 %, a crossing off by more than 1 px or an angle by more
//! than 2°, a verdict wrong, or the plan slower than 1 ms per frame.

use std::time::Instant;

use fibregrasp::analysis::analyze_with_foreground;
use fibregrasp::analysis::foreground::Foreground;
use fibregrasp::analysis::label::Run;
use fibregrasp::analysis::polyline::Polyline;
use fibregrasp::calibration::Calibration;
use fibregrasp::config::PairsParams;
use fibregrasp::contract::{AnalysisResult, FibreObject, Grasp, Status, Timing, SCHEMA};
use fibregrasp::pairs::geometry::{self, Grid};
use fibregrasp::pairs::{check, plan, PairVerdict, Planned};
use fibregrasp::source::sim::place::{moved, PlacePlay};
use fibregrasp::synth::{self, GroundTruth, Layout, SceneSpec};
use fibregrasp::track::Rigid;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

struct Args {
    frames: u64,
    placements: usize,
    seed: u64,
    /// Print every wrong verdict's placement, truth and measurement.
    show_wrong: bool,
    /// Write a picture of each wrong verdict's crossing here.
    crops: Option<std::path::PathBuf>,
    /// Only these placements are rendered and checked (the others only
    /// draw their errors, so these are the same as in a full run).
    only: Option<Vec<usize>>,
}

fn args() -> Result<Args, String> {
    let mut a = Args {
        frames: 100,
        placements: 200,
        seed: 1,
        show_wrong: false,
        crops: None,
        only: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        if k == "--show-wrong" {
            a.show_wrong = true;
            continue;
        }
        let v = it.next().ok_or(format!("{k} needs a value"))?;
        let n = || v.parse::<u64>().map_err(|e| format!("{k} {v}: {e}"));
        match k.as_str() {
            "--frames" => a.frames = n()?,
            "--placements" => a.placements = n()? as usize,
            "--seed" => a.seed = n()?,
            "--crops" => {
                a.show_wrong = true;
                a.crops = Some(v.clone().into());
            }
            "--only" => {
                a.only = Some(
                    v.split(',')
                        .map(|x| {
                            x.trim()
                                .parse::<usize>()
                                .map_err(|e| format!("{k} {x}: {e}"))
                        })
                        .collect::<Result<_, _>>()?,
                )
            }
            _ => return Err(format!("unknown option {k}")),
        }
    }
    Ok(a)
}

/// The truth fibre an analysed single fibre is (its skeleton within 3 px of
/// that fibre's centreline, at least 80 % of it), if any.
fn truth_of(o: &FibreObject, truth: &GroundTruth, grid: &Grid) -> Option<usize> {
    if o.skeleton_px.is_empty() {
        return None;
    }
    let mut votes = std::collections::HashMap::new();
    for p in &o.skeleton_px {
        if let Some((q, _)) = grid.nearest([p[0] as f64, p[1] as f64], 3.0, |_| true) {
            *votes.entry(q.object).or_insert(0usize) += 1;
        }
    }
    let (f, n) = votes.into_iter().max_by_key(|(_, n)| *n)?;
    (n as f64 >= 0.8 * o.skeleton_px.len() as f64 && !truth.fibres[f].is_fine()).then_some(f)
}

fn truth_grid(truth: &GroundTruth) -> Grid {
    let points: Vec<(usize, [f64; 2])> = truth
        .fibres
        .iter()
        .flat_map(|f| f.centreline_px.iter().map(move |p| (f.id as usize, *p)))
        .collect();
    Grid::from_points(8.0, truth.width, truth.height, &points)
}

/// The edge distance (px) from `p` to truth fibre `f`.
fn edge_distance(truth: &GroundTruth, f: usize, p: [f64; 2]) -> f64 {
    let fib = &truth.fibres[f];
    let um = truth.um_per_px;
    fib.centreline_px
        .iter()
        .zip(&fib.widths_um)
        .map(|(q, w)| geometry_dist(*q, p) - w / um / 2.0)
        .fold(f64::INFINITY, f64::min)
}

fn geometry_dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Whether the image shows truth fibre `f` lying on others as more than
/// one fibre (`synth::visible`): ", shown" or ", not shown in the image".
fn shown(truth: &GroundTruth, f: usize) -> &'static str {
    let fib = &truth.fibres[f];
    if fib.overlaps.is_empty() {
        return "";
    }
    let mut ids = vec![f as u32];
    ids.extend(fib.overlaps.iter().copied());
    if fibregrasp::synth::visible::any_pair_visible(truth, &ids) {
        ", shown"
    } else {
        ", not shown in the image"
    }
}

/// Why a proposed pair is invalid by the truth, if it is.
fn invalid(
    p: &Planned,
    result: &AnalysisResult,
    truth: &GroundTruth,
    params: &PairsParams,
    trash: bool,
) -> Option<String> {
    let grid = truth_grid(truth);
    let um = truth.um_per_px;
    let obj = |i: u32| &result.objects[i as usize];
    let Some(a) = truth_of(obj(p.pair.lift.object), truth, &grid) else {
        return (!trash).then(|| "A is no single true fibre".into());
    };
    let Some(b) = truth_of(obj(p.pair.base.object), truth, &grid) else {
        return (!trash).then(|| "B is no single true fibre".into());
    };
    let (fa, fb) = (&truth.fibres[a], &truth.fibres[b]);
    if trash {
        // Only the trash below.
    } else if fa.oracle.status != Some(Status::Graspable) || fa.blob_fibres != 1 {
        return Some(format!(
            "A is {:?} in the truth{}",
            fa.oracle.status,
            shown(truth, a)
        ));
    } else if !fb.oracle.status.is_some_and(Status::is_single_fibre) || fb.blob_fibres > 2 {
        return Some(format!(
            "B is {:?} in the truth{}",
            fb.oracle.status,
            shown(truth, b)
        ));
    } else if fb.blob_fibres == 2 && !fb.overlaps.contains(&(a as u32)) {
        return Some("B touches a fibre other than A".into());
    }
    let clear = params.clearance_um / um;
    let c = p.pair.crossing_px;
    for f in &truth.fibres {
        let i = f.id as usize;
        if i == a || i == b || f.is_fine() != trash {
            continue;
        }
        let d = edge_distance(truth, i, c);
        if d < clear {
            return Some(format!("fibre {i} lies {:.0} µm from C", d * um));
        }
    }
    for s in truth.specks.iter().filter(|s| s.visible && trash) {
        if geometry_dist(s.center_px, c) - s.radius_px < clear {
            return Some("a speck lies within the clearance of C".into());
        }
    }
    // A where the plan puts it.
    let half_a = fa.width_um / um / 2.0;
    let line = Polyline::new(fa.centreline_px.clone());
    let s_c = geometry::arc_of_nearest(&line, inverse(&p.placement).apply(c));
    // Where along A (its arc `s`, px) a put-down went wrong, against its
    // length in truth and as analysed.
    let along_a = |s: f64| {
        format!(
            "{:.0} µm along A's {:.0} µm in truth, {:.0} µm as analysed; C at {:.0} µm",
            s * um,
            line.length() * um,
            p.lift_line.length() * um,
            s_c * um
        )
    };
    // B comes near A only at the crossing: as far along A from C as the
    // plan says (its margins beyond the clearance counted).
    let window = fibregrasp::pairs::plan::crossing_zone_px(
        params.clearance_um,
        um,
        half_a,
        fb.width_um / um / 2.0,
        p.pair.angle_deg,
    );
    for (q, s) in line.points().iter().zip(line.cumulative()) {
        let q = p.placement.apply(*q);
        for f in &truth.fibres {
            let i = f.id as usize;
            if i == a || (i == b && (s - s_c).abs() <= window) || f.is_fine() != trash {
                continue;
            }
            let d = edge_distance(truth, i, q) - half_a;
            if d < clear {
                return Some(format!(
                    "A put down comes {:.0} µm from fibre {i} ({})",
                    d * um,
                    along_a(*s)
                ));
            }
        }
        if let Some(r) = truth.ring.as_ref().filter(|_| !trash) {
            if geometry_dist(q, r.center_px) > r.inner_radius_px - half_a {
                return Some(format!("A put down crosses the ring ({})", along_a(*s)));
            }
        }
    }
    None
}

/// An object's measures, for the lines of invalid pairs: what the plan
/// could judge it by.
fn describe(result: &AnalysisResult, i: u32) -> String {
    let o = &result.objects[i as usize];
    let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.0}"));
    let spread = o.morphology.as_ref().map_or("-".into(), |m| {
        format!("{:.0}/{:.0}", m.width_um.p10, m.width_um.p90)
    });
    let reference = result
        .width_reference
        .map_or("-".into(), |r| format!("{:.0}", r.reference_width_um));
    let notes = o.reason.as_ref().map_or(String::new(), |r| {
        r.notes
            .iter()
            .map(|n| n.rule.as_str())
            .collect::<Vec<_>>()
            .join(",")
    });
    let rule = o.reason.as_ref().map_or("-", |r| r.rule.as_str());
    let span = o
        .grasp
        .as_ref()
        .map_or("-".into(), |g| format!("{:.0}", g.span_um));
    let um = result.um_per_px;
    let fill = match (o.length_um, o.width_um) {
        (Some(l), Some(w)) if l > 0.0 && w > 0.0 => {
            format!("{:.2}", o.area_px as f64 * um * um / (l * w))
        }
        _ => "-".into(),
    };
    format!(
        "{} ({rule}) width {} p10/p90 {spread} ref {reference} length {} clearance {} curl {} span {span} fill {fill} notes [{notes}]",
        o.status,
        f(o.width_um),
        f(o.length_um),
        f(o.clearance_um),
        o.curl.map_or("-".into(), |c| format!("{c:.3}")),
    )
}

fn inverse(m: &Rigid) -> Rigid {
    let r = Rigid {
        angle_rad: -m.angle_rad,
        translation: [0.0, 0.0],
    };
    let t = r.apply(m.translation);
    Rigid {
        angle_rad: -m.angle_rad,
        translation: [-t[0], -t[1]],
    }
}

/// The truth as a result: its objects with their oracle statuses, their
/// centrelines as skeletons, their grasps; and each fibre's object.
fn truth_result(truth: &GroundTruth) -> (AnalysisResult, Vec<Option<u32>>) {
    let mut owner = vec![None; truth.fibres.len()];
    let mut by_blob: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
    for f in &truth.fibres {
        if f.oracle.object {
            by_blob.entry(f.blob).or_default().push(f.id as usize);
        }
    }
    let mut objects = Vec::new();
    for ids in by_blob.values() {
        let f0 = &truth.fibres[ids[0]];
        let Some(status) = f0.oracle.status else {
            continue;
        };
        let mut skeleton: Vec<[u32; 2]> = Vec::new();
        for &i in ids {
            for p in &truth.fibres[i].centreline_px {
                let q = [p[0].round().max(0.0) as u32, p[1].round().max(0.0) as u32];
                if skeleton.last() != Some(&q) {
                    skeleton.push(q);
                }
            }
        }
        let b = skeleton.iter().fold([u32::MAX, u32::MAX, 0, 0], |b, p| {
            [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ]
        });
        for &i in ids {
            owner[i] = Some(objects.len() as u32);
        }
        let mut o = FibreObject::new(objects.len() as u32, status, b, 0, skeleton);
        if status.is_single_fibre() {
            o.width_um = Some(f0.width_um);
            o.length_um = Some(f0.length_um);
        }
        o.grasp = f0.oracle.grasp.clone().map(|g: Grasp| g);
        objects.push(o);
    }
    let result = AnalysisResult {
        schema: SCHEMA.into(),
        width: truth.width,
        height: truth.height,
        um_per_px: truth.um_per_px,
        params: serde_json::Value::Null,
        ring: truth.ring.as_ref().map(|r| fibregrasp::contract::Ring {
            center_px: r.center_px,
            inner_radius_px: r.inner_radius_px,
        }),
        objects,
        timing_ms: Timing::default(),
        width_reference: None,
    };
    (result, owner)
}

/// The truth's foreground, for the plan run on the truth: every fibre
/// (with its object in [`truth_result`], or none: fines, those touching
/// the ring) and the visible specks, painted as discs.
fn truth_foreground(truth: &GroundTruth, owner: &[Option<u32>]) -> Foreground {
    let (w, h) = (truth.width as i64, truth.height as i64);
    // 0: background; else the owner + 2, or 1 for none.
    let mut mask = vec![0u32; (w * h) as usize];
    let mut disc = |c: [f64; 2], r: f64, code: u32| {
        let r = r.max(0.5);
        for y in ((c[1] - r).floor() as i64).max(0)..=((c[1] + r).ceil() as i64).min(h - 1) {
            for x in ((c[0] - r).floor() as i64).max(0)..=((c[0] + r).ceil() as i64).min(w - 1) {
                if (x as f64 - c[0]).hypot(y as f64 - c[1]) <= r {
                    let m = &mut mask[(y * w + x) as usize];
                    *m = (*m).max(code);
                }
            }
        }
    };
    for f in &truth.fibres {
        let code = owner[f.id as usize].map_or(1, |o| o + 2);
        let line = Polyline::new(f.centreline_px.clone());
        let mut s = 0.0;
        while s <= line.length() {
            disc(line.point_at(s), f.width_um / truth.um_per_px / 2.0, code);
            s += 0.5;
        }
    }
    for s in truth.specks.iter().filter(|s| s.visible) {
        disc(s.center_px, s.radius_px, 1);
    }
    let (mut runs, mut owners) = (Vec::new(), Vec::new());
    for y in 0..h {
        let mut x = 0;
        while x < w {
            let code = mask[(y * w + x) as usize];
            if code > 0 {
                let x0 = x;
                while x + 1 < w && mask[(y * w + x + 1) as usize] == code {
                    x += 1;
                }
                runs.push(Run {
                    y: y as u32,
                    x0: x0 as u32,
                    x1: x as u32,
                });
                owners.push(code.checked_sub(2));
            }
            x += 1;
        }
    }
    Foreground {
        width: truth.width,
        height: truth.height,
        runs,
        owner: owners,
    }
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The truth's crossing of A and B in a layout: point and angle.
fn true_crossing(
    layout: &Layout,
    a: usize,
    b: usize,
    near: [f64; 2],
    h: f64,
) -> Option<([f64; 2], f64)> {
    let la = Polyline::new(layout.fibres[a].points.clone());
    let lb = Polyline::new(layout.fibres[b].points.clone());
    let c = geometry::crossing(&la, &lb, near)?;
    let angle = geometry::line_angle_deg(
        geometry::tangent(&la, c.s_a, h),
        geometry::tangent(&lb, c.s_b, h),
    );
    Some((c.at, angle))
}

/// A wrong verdict, for `--show-wrong`: the placement, the truth, the
/// measurement.
struct Wrong<'a> {
    n: usize,
    seed: u64,
    kind: usize,
    play: &'a PlacePlay,
    push_px: f64,
    planned: &'a Planned,
    layout: &'a Layout,
    a: usize,
    b: usize,
    truth_cross: Option<([f64; 2], f64)>,
    got: &'a fibregrasp::pairs::PairCheck,
    um: f64,
}

impl Wrong<'_> {
    /// The check's motion of A: the one that takes A's grasp points to
    /// where it says they are.
    fn lift_motion(&self) -> Option<Rigid> {
        let now = self.got.lift_grasp_px?;
        fibregrasp::track::fit_rigid(&self.planned.pair.grasp_px, &now)
    }

    fn print(&self) {
        let p = self.planned;
        let la = Polyline::new(self.layout.fibres[self.a].points.clone());
        let lb = Polyline::new(self.layout.fibres[self.b].points.clone());
        let kind = ["near the plan", "slid along A past B", "B pushed"][self.kind];
        println!(
            "  placement: {kind}; turn {:.2}°, shift [{:.1}, {:.1}] px, B pushed {:.1} px ({:.0} µm; `moved_um` {} µm)",
            self.play.turn_deg,
            self.play.shift_px[0],
            self.play.shift_px[1],
            self.push_px,
            self.push_px.abs() * self.um,
            PairsParams::default().moved_um,
        );
        println!(
            "  plan: C {:?}, angle {:.1}°, free lift {:?} base {:?} µm; A half width {:.1} px, B {:.1} px, A's tips' reach {:?}",
            p.pair.crossing_px,
            p.pair.angle_deg,
            p.pair.free_um.lift,
            p.pair.free_um.base,
            p.lift_half_px,
            p.base_half_px,
            p.lift_reach_px
        );
        let gap = la
            .points()
            .iter()
            .map(|q| {
                lb.points()
                    .windows(2)
                    .map(|w| fibregrasp::geom::point_segment(*q, w[0], w[1]).0)
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        let ends = [la.points()[0], *la.points().last().expect("points")].map(|e| {
            lb.points()
                .windows(2)
                .map(|w| fibregrasp::geom::point_segment(e, w[0], w[1]).0)
                .fold(f64::INFINITY, f64::min)
        });
        let true_grasp = p.pair.grasp_px.map(|g| self.play.motion().apply(g));
        println!(
            "  truth: crossing {:?}; A's centreline to B's: least {gap:.1} px, A's ends {:.1} / {:.1} px from B; A's grasp points {:?}",
            self.truth_cross.map(|(c, a)| (c.map(|v| (v * 100.0).round() / 100.0), (a * 100.0).round() / 100.0)),
            ends[0],
            ends[1],
            true_grasp.map(|g| g.map(|v| (v * 10.0).round() / 10.0)),
        );
        let g = self.got;
        let grasp_err = g.lift_grasp_px.map(|now| {
            [0, 1].map(|k| (geometry_dist(now[k], true_grasp[k]) * 10.0).round() / 10.0)
        });
        println!(
            "  check: {} — C {:?}, angle {:?}, B moved {:?} µm, A's grasp points {:?} (off the truth by {:?} px), objects {:?}",
            g.outcome.as_str(),
            g.crossing_px,
            g.angle_deg,
            g.base_moved_um,
            g.lift_grasp_px,
            grasp_err,
            g.objects
        );
    }

    /// The truth's other fibres within 20 px of B where it lay, and A's
    /// true length against the plan's.
    fn print_neighbours(&self, truth: &GroundTruth) {
        let la = Polyline::new(self.layout.fibres[self.a].points.clone());
        let reach = self.planned.lift_reach_px.unwrap_or([0.0, 0.0]);
        println!(
            "  A's true centreline {:.1} px long, the plan's {:.1} px and its tips' reaches {:.1} px",
            la.length(),
            self.planned.lift_line.length(),
            reach[0] + reach[1]
        );
        for (name, i) in [("A", self.a), ("B", self.b)] {
            let f = &self.layout.fibres[i];
            let t = &truth.fibres[i];
            println!(
                "  {name} (truth fibre {i}): {:?}, {:?}, dim stretches {:?}, amplitude at its ends {:.0} / {:.0}, truth length {:.0} µm, oracle {:?} object {}",
                f.kind,
                f.role,
                f.dim,
                f.amplitude.first().copied().unwrap_or(0.0),
                f.amplitude.last().copied().unwrap_or(0.0),
                t.length_um,
                t.oracle.status,
                t.oracle.object
            );
        }
        let lb = &self.planned.base_line;
        for f in &truth.fibres {
            let i = f.id as usize;
            if i == self.a || i == self.b {
                continue;
            }
            let (near, d) = f
                .centreline_px
                .iter()
                .map(|q| {
                    let d = lb
                        .points()
                        .windows(2)
                        .map(|w| fibregrasp::geom::point_segment(*q, w[0], w[1]).0)
                        .fold(f64::INFINITY, f64::min);
                    (d <= 20.0, d)
                })
                .fold((0usize, f64::INFINITY), |(n, m), (c, d)| {
                    (n + c as usize, m.min(d))
                });
            if near > 0 {
                println!(
                    "  truth fibre {i}{}: {:.0} µm long, {:.0} µm wide, {near} of its {} points within 20 px of B where it lay (least {d:.1} px)",
                    if f.is_fine() { " (a fine)" } else { "" },
                    f.length_um,
                    f.width_um,
                    f.centreline_px.len()
                );
            }
        }
    }

    /// A picture (4× the pixels) of the after-frame around the planned C:
    /// the frame, the result's skeletons (magenta), the true centrelines
    /// (A green, B blue), A where the check found it (red) and where the
    /// plan put it (yellow).
    fn picture(
        &self,
        image: &image::GrayImage,
        result: &AnalysisResult,
        dir: &std::path::Path,
    ) -> Result<(), String> {
        const R: i64 = 90;
        const S: i64 = 4;
        let c = self.planned.pair.crossing_px.map(|v| v.round() as i64);
        let (x0, y0) = (c[0] - R, c[1] - R);
        let side = (2 * R + 1) * S;
        let mut pic = image::RgbImage::new(side as u32, side as u32);
        for y in 0..side {
            for x in 0..side {
                let (ix, iy) = (x0 + x / S, y0 + y / S);
                let v = if ix >= 0
                    && iy >= 0
                    && (ix as u32) < image.width()
                    && (iy as u32) < image.height()
                {
                    image.get_pixel(ix as u32, iy as u32)[0]
                } else {
                    0
                };
                pic.put_pixel(x as u32, y as u32, image::Rgb([v, v, v]));
            }
        }
        let mut dot = |p: [f64; 2], rgb: [u8; 3]| {
            let x = ((p[0] - x0 as f64 + 0.5) * S as f64).floor() as i64;
            let y = ((p[1] - y0 as f64 + 0.5) * S as f64).floor() as i64;
            if x >= 0 && y >= 0 && x < side && y < side {
                pic.put_pixel(x as u32, y as u32, image::Rgb(rgb));
            }
        };
        let mut line = |l: &Polyline, rgb: [u8; 3]| {
            let mut s = 0.0;
            while s <= l.length() {
                dot(l.point_at(s), rgb);
                s += 0.1;
            }
        };
        line(
            &Polyline::new(self.layout.fibres[self.a].points.clone()),
            [0, 255, 0],
        );
        line(
            &Polyline::new(self.layout.fibres[self.b].points.clone()),
            [0, 128, 255],
        );
        line(
            &geometry::moved(&self.planned.lift_line, &self.planned.placement),
            [255, 255, 0],
        );
        line(&self.planned.base_line, [0, 255, 255]);
        if let Some(m) = self.lift_motion() {
            line(&geometry::moved(&self.planned.lift_line, &m), [255, 0, 0]);
        }
        for o in &result.objects {
            for q in &o.skeleton_px {
                let q = [q[0] as f64, q[1] as f64];
                for d in [[-0.1, -0.1], [0.1, -0.1], [-0.1, 0.1], [0.1, 0.1]] {
                    dot([q[0] + d[0], q[1] + d[1]], [255, 0, 255]);
                }
            }
        }
        let path = dir.join(format!("placement-{}-seed-{}.png", self.n, self.seed));
        pic.save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))
    }
}

fn run() -> Result<bool, String> {
    let args = args()?;
    let spec = SceneSpec::default();
    let params = PairsParams::default();
    let cal = Calibration::default();
    let analysis = spec.oracle_params();
    let mut ok = true;

    // 1. The plan.
    let (mut proposed, mut bad, mut near_trash, mut allowed, mut found) = (0, 0, 0, 0, 0);
    let mut plan_ms = Vec::new();
    let mut frames_with_pairs = Vec::new();
    for seed in args.seed..args.seed + args.frames {
        let scene = synth::render(&spec, seed);
        let seen = analyze_with_foreground(&scene.image, &analysis);
        let result = seen.result;
        let t = Instant::now();
        let pairs = plan(&result, Some(&seen.foreground), &params, &cal);
        plan_ms.push(t.elapsed().as_secs_f64() * 1e3);
        proposed += pairs.len();
        for p in &pairs {
            if let Some(why) = invalid(p, &result, &scene.truth, &params, false) {
                bad += 1;
                println!(
                    "seed {seed}: pair A object {} B object {} invalid: {why}\n  A {}\n  B {}",
                    p.pair.lift.object,
                    p.pair.base.object,
                    describe(&result, p.pair.lift.object),
                    describe(&result, p.pair.base.object)
                );
            } else if std::env::var_os("PAIR_DIAG").is_some() {
                println!(
                    "diag seed {seed} valid\n  A {}\n  B {}",
                    describe(&result, p.pair.lift.object),
                    describe(&result, p.pair.base.object)
                );
            }
            if let Some(why) = invalid(p, &result, &scene.truth, &params, true) {
                near_trash += 1;
                println!(
                    "seed {seed}: pair A object {} B object {}: trash the plan cannot see: {why}",
                    p.pair.lift.object, p.pair.base.object
                );
            }
        }
        let (truth_objects, owner) = truth_result(&scene.truth);
        let truth_pairs = plan(
            &truth_objects,
            Some(&truth_foreground(&scene.truth, &owner)),
            &params,
            &cal,
        );
        if !truth_pairs.is_empty() {
            allowed += 1;
            found += (!pairs.is_empty()) as usize;
            if pairs.is_empty() {
                println!(
                    "seed {seed}: the truth allows {} pairs, the analysis none",
                    truth_pairs.len()
                );
            }
        }
        if !pairs.is_empty() {
            frames_with_pairs.push(seed);
        }
    }
    let recall = found as f64 / allowed.max(1) as f64;
    let p95 = quantile(&mut plan_ms.clone(), 0.95);
    let (p50, pmax) = (
        quantile(&mut plan_ms.clone(), 0.5),
        quantile(&mut plan_ms, 1.0),
    );
    println!(
        "plan: {} frames (seeds {}..{}), {proposed} pairs proposed, {bad} invalid by the truth's fibres \
         ({near_trash} more with a fine or a speck, which no result lists, within the clearance); \
         the truth allows a pair in {allowed} frames, the analysis proposes one in {found} of them ({:.1} %); \
         plan time median {p50:.3} ms, 95th percentile {p95:.3} ms, largest {pmax:.3} ms",
        args.frames,
        args.seed,
        args.seed + args.frames - 1,
        100.0 * recall
    );
    ok &= bad == 0 && near_trash == 0 && recall >= 0.95 && p95 <= 1.0;

    // 2. The check.
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed ^ 0x9A1E);
    let normal = Normal::new(0.0, 1.5).expect("a normal");
    let mut confusion = std::collections::BTreeMap::new();
    let (mut c_err, mut a_err) = (Vec::new(), Vec::new());
    let (mut c_err_valid, mut a_err_valid) = (Vec::new(), Vec::new());
    let mut wrong = 0;
    let mut n = 0;
    let mut k = 0usize;
    let mut before = std::collections::HashMap::new();
    while n < args.placements && !frames_with_pairs.is_empty() {
        let seed = frames_with_pairs[k % frames_with_pairs.len()];
        k += 1;
        // Each frame's layout, analysis and plan once: the rounds through
        // the frames take a different pair of the same plan.
        let memo = before
            .entry(seed)
            .or_insert_with(|| {
                let layout0 = synth::generate(&spec, seed);
                let scene = synth::render_layout(&spec, &layout0, seed, seed);
                let seen = analyze_with_foreground(&scene.image, &analysis);
                let pairs = plan(&seen.result, Some(&seen.foreground), &params, &cal);
                std::rc::Rc::new((layout0, scene.truth, seen.result, pairs))
            })
            .clone();
        let (layout0, truth, result, pairs) = &*memo;
        // A different pair of the frame each round through the frames.
        let Some(p) = pairs.get((k / frames_with_pairs.len()) % pairs.len().max(1)) else {
            continue;
        };
        let grid = truth_grid(truth);
        let (Some(a), Some(b)) = (
            truth_of(&result.objects[p.pair.lift.object as usize], truth, &grid),
            truth_of(&result.objects[p.pair.base.object as usize], truth, &grid),
        ) else {
            continue;
        };
        let kind = n % 3;
        let mut play = PlacePlay {
            from_px: p.pair.grasp_px,
            to_px: p.pair.place_px,
            turn_deg: normal.sample(&mut rng),
            shift_px: [normal.sample(&mut rng), normal.sample(&mut rng)],
            push_at_px: None,
            push_px: [0.0, 0.0],
        };
        let um = spec.um_per_px;
        if kind == 1 {
            // Along A, past B: A's end beyond C by 8–30 px.
            let u = geometry::tangent(&geometry::moved(&p.lift_line, &p.placement), 0.0, 1.0e9);
            let (behind, ahead) = (p.pair.free_um.lift[0] / um, p.pair.free_um.lift[1] / um);
            let beyond = rng.gen_range(8.0..30.0);
            let d = if rng.gen_bool(0.5) {
                behind + beyond
            } else {
                -(ahead + beyond)
            };
            play.shift_px = [u[0] * d, u[1] * d];
            play.turn_deg = 0.0;
        }
        let mut layout = layout0.clone();
        layout.fibres[a] = moved(&layout.fibres[a], &play.motion(), [0.0, 0.0]);
        let mut push_px = 0.0;
        if kind == 2 {
            let lb = &p.base_line;
            let t = geometry::tangent(lb, lb.length() / 2.0, lb.length());
            let d = rng.gen_range(2.0..4.0) * params.moved_um / um
                * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let push = Rigid {
                angle_rad: 0.0,
                translation: [-t[1] * d, t[0] * d],
            };
            layout.fibres[b] = moved(&layout.fibres[b], &push, [0.0, 0.0]);
            push_px = d;
        }
        if args.only.as_ref().is_some_and(|o| !o.contains(&n)) {
            n += 1;
            continue;
        }
        let after = synth::render_layout(&spec, &layout, seed, seed + 1_000_003);
        let seen2 = analyze_with_foreground(&after.image, &analysis);
        let result2 = seen2.result;
        let got = check(p, &result2, Some(&seen2.foreground), &params, &cal);
        let h = params.straight_um / um / 2.0;
        let truth_cross = true_crossing(&layout, a, b, p.pair.crossing_px, h);
        let want = match kind {
            2 => PairVerdict::Moved,
            _ if truth_cross.is_some() => PairVerdict::Crossed,
            _ => PairVerdict::NotCrossed,
        };
        *confusion
            .entry((want.as_str(), got.outcome.as_str()))
            .or_insert(0usize) += 1;
        if want != got.outcome {
            wrong += 1;
            if got.outcome == PairVerdict::Lost || args.show_wrong {
                let c = p.pair.crossing_px;
                for o in &result2.objects {
                    let b = o.bbox_px;
                    if (b[0] as f64) <= c[0] + 50.0
                        && c[0] - 50.0 <= b[2] as f64
                        && (b[1] as f64) <= c[1] + 50.0
                        && c[1] - 50.0 <= b[3] as f64
                    {
                        println!(
                            "  near C: object {} {} bbox {:?} skeleton {} px",
                            o.id,
                            o.status,
                            b,
                            o.skeleton_px.len()
                        );
                    }
                }
            }
            println!(
                "placement {n} (seed {seed}): truth {} check {}: {}",
                want.as_str(),
                got.outcome.as_str(),
                got.message
            );
            if args.show_wrong {
                let wrong = Wrong {
                    n,
                    seed,
                    kind,
                    play: &play,
                    push_px,
                    planned: p,
                    layout: &layout,
                    a,
                    b,
                    truth_cross,
                    got: &got,
                    um,
                };
                wrong.print();
                wrong.print_neighbours(truth);
                if let Some(dir) = &args.crops {
                    wrong.picture(&after.image, &result2, dir)?;
                }
            }
        }
        if let (Some((tc, ta)), Some(mc), Some(ma), PairVerdict::Crossed) =
            (truth_cross, got.crossing_px, got.angle_deg, want)
        {
            // A pair invalid by the truth (B two fibres lying together, say)
            // has no one true crossing: its errors are also given apart.
            let why = invalid(p, result, truth, &params, false);
            c_err.push(geometry_dist(tc, mc));
            a_err.push((ta - ma).abs());
            if why.is_none() {
                c_err_valid.push(geometry_dist(tc, mc));
                a_err_valid.push((ta - ma).abs());
            }
            if geometry_dist(tc, mc) > 0.8 || (ta - ma).abs() > 1.5 {
                println!(
                    "placement {n} (seed {seed}): crossing off by {:.2} px, angle by {:.2}° (true {ta:.2}°, measured {ma:.2}°, A half width {:.1} px, B {:.1} px){}",
                    geometry_dist(tc, mc),
                    (ta - ma).abs(),
                    p.lift_half_px,
                    p.base_half_px,
                    why.map_or(String::new(), |w| format!("; the pair is invalid by the truth: {w}"))
                );
            }
        }
        n += 1;
    }
    let (c50, cmax) = (quantile(&mut c_err.clone(), 0.5), quantile(&mut c_err, 1.0));
    let (a50, amax) = (quantile(&mut a_err.clone(), 0.5), quantile(&mut a_err, 1.0));
    println!("check: {n} placements; truth → check:");
    for ((w, g), c) in &confusion {
        println!("  {w:>12} → {g:<12} {c}");
    }
    println!(
        "  crossing point off by median {c50:.2} px, largest {cmax:.2} px; angle off by median {a50:.2}°, largest {amax:.2}°; {wrong} verdicts wrong"
    );
    println!(
        "  of the pairs valid by the truth ({} crossed): crossing point largest {:.2} px, angle largest {:.2}°",
        c_err_valid.len(),
        quantile(&mut c_err_valid, 1.0),
        quantile(&mut a_err_valid, 1.0)
    );
    ok &= wrong == 0 && cmax <= 1.0 && amax <= 2.0 && n == args.placements;
    Ok(ok)
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(true) => std::process::ExitCode::SUCCESS,
        Ok(false) => {
            println!("a target was missed");
            std::process::ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("pair_accuracy: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
