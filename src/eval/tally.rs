//! The tally of an evaluation: what one scene's result is compared with its
//! truth into ([`tally_scene`], [`tally_rotation`]) and what tallies of many
//! scenes add up to ([`Tally::merge`]): counts, samples of errors, and the
//! list of cases behind every figure that is not perfect.

use serde::{Deserialize, Serialize};

use super::matching::{self, match_scene, SceneMatch};
use super::metrics::Confusion;
use crate::contract::{AnalysisResult, Rule, Status};
use crate::synth::GroundTruth;

/// Grasp points farther than this from the oracle's are listed as cases (µm).
pub const FAR_GRASP_UM: f64 = 30.0;
/// Length errors above this are listed as cases (%).
pub const LENGTH_OFF_PCT: f64 = 3.0;

/// What went wrong with one fibre or object, for the list of cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseKind {
    /// An expected object not detected.
    Missed,
    /// Fused with a fibre it does not touch.
    Fused,
    /// Overlapping in truth, not reported so.
    OverlapMissed,
    /// Reported overlapping, single in truth.
    OverlapFalse,
    /// Graspable by the oracle, not by the analysis.
    GraspableMissed,
    /// Graspable by the analysis, not by the oracle.
    GraspableFalse,
    /// A graspable object made of two or more fibres.
    MultiFibreGraspable,
    /// A graspable object that is no expected fibre.
    SpuriousGraspable,
    /// Grasp points farther than [`FAR_GRASP_UM`] from the oracle's.
    GraspFar,
    /// Length off by more than [`LENGTH_OFF_PCT`].
    LengthOff,
    /// Graspable in some orientations only.
    RotationUnstable,
}

/// One case, for finding out why a figure is what it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Scene name (file stem).
    pub scene: String,
    /// What went wrong.
    pub kind: CaseKind,
    /// The true fibre, if the case is about one.
    pub fibre: Option<u32>,
    /// The object's `id` in the unrotated result, if any.
    pub object: Option<u32>,
    /// The oracle's status.
    pub truth: Option<Status>,
    /// The analysis' status.
    pub analysis: Option<Status>,
    /// The rule that decided the analysis' status (its reason's code), so a
    /// case says which test to look at.
    #[serde(default)]
    pub rule: Option<Rule>,
    /// Figures of the case.
    pub detail: String,
}

/// Accumulated counts and samples of one or more scenes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tally {
    /// Scenes.
    pub scenes: usize,
    /// True fibres, fines included.
    pub fibres: usize,
    /// True fibres of 1 mm or more (not fines).
    pub long_fibres: usize,
    /// True fibres whose blob the analysis should report (oracle `object`).
    pub expected: usize,
    /// Expected fibres not detected.
    pub not_detected: usize,
    /// Expected fibres of 1 mm or more (not fines).
    pub expected_long: usize,
    /// Of those, not detected.
    pub not_detected_long: usize,
    /// Expected fibres cut.
    pub cut: usize,
    /// Expected fibres cut near their ends only.
    pub cut_in_tip: usize,
    /// Expected fibres fused with a fibre of another true blob that the
    /// image could divide it from (`separable`: a valley of at least
    /// `SEPARABLE_DEPTH` without noise).
    pub fused: usize,
    /// Expected fibres fused only with fibres the image leaves too
    /// shallow a valley to divide them from: counted apart.
    pub fused_shallow: usize,
    /// Overlap detection.
    pub overlap: Confusion,
    /// Graspability against the oracle.
    pub graspability: Confusion,
    /// Graspable objects made of two or more fibres, some two of which
    /// the image shows as two (`synth::visible`).
    pub multi_fibre_graspable: usize,
    /// Graspable objects made of two or more fibres that the image cannot
    /// show as more than one: counted apart.
    pub multi_fibre_graspable_invisible: usize,
    /// Graspable objects whose owner is no expected fibre.
    pub spurious_graspable: usize,
    /// Distance of each grasp point to the oracle's (µm), fibres graspable in both.
    pub grasp_dist_um: Vec<f64>,
    /// Signed length error (%), fibres graspable in both.
    pub length_err_pct: Vec<f64>,
    /// Signed curl error, fibres graspable in both.
    pub curl_err: Vec<f64>,
    /// The rotation study, when run.
    pub rotation: Option<RotationTally>,
    /// Scenes with a ring in the truth: the ring's centre error (px) in each
    /// where the analysis found one.
    pub ring_center_err_px: Vec<f64>,
    /// ... and its signed inner radius error (px).
    pub ring_radius_err_px: Vec<f64>,
    /// ... and how many found none.
    pub ring_missed: usize,
    /// Everything that went wrong.
    pub cases: Vec<Case>,
}

/// The rotation study's counts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RotationTally {
    /// Fibres graspable in 1, 2, 3 and 4 of the 4 orientations.
    pub histogram: [usize; 4],
    /// Distances between grasp points of the same fibre end in two
    /// orientations where the fibre is graspable in both (µm).
    pub dist_um: Vec<f64>,
}

impl Tally {
    /// Adds another tally.
    pub fn merge(&mut self, o: Tally) {
        let first = self.scenes == 0;
        self.scenes += o.scenes;
        self.fibres += o.fibres;
        self.long_fibres += o.long_fibres;
        self.expected += o.expected;
        self.not_detected += o.not_detected;
        self.expected_long += o.expected_long;
        self.not_detected_long += o.not_detected_long;
        self.cut += o.cut;
        self.cut_in_tip += o.cut_in_tip;
        self.fused += o.fused;
        self.fused_shallow += o.fused_shallow;
        self.overlap.merge(&o.overlap);
        self.graspability.merge(&o.graspability);
        self.multi_fibre_graspable += o.multi_fibre_graspable;
        self.multi_fibre_graspable_invisible += o.multi_fibre_graspable_invisible;
        self.spurious_graspable += o.spurious_graspable;
        self.grasp_dist_um.extend(o.grasp_dist_um);
        self.length_err_pct.extend(o.length_err_pct);
        self.curl_err.extend(o.curl_err);
        self.ring_center_err_px.extend(o.ring_center_err_px);
        self.ring_radius_err_px.extend(o.ring_radius_err_px);
        self.ring_missed += o.ring_missed;
        match (&mut self.rotation, o.rotation) {
            (Some(a), Some(b)) => {
                for k in 0..4 {
                    a.histogram[k] += b.histogram[k];
                }
                a.dist_um.extend(b.dist_um);
            }
            (None, Some(b)) if first => self.rotation = Some(b),
            (s, _) => *s = None,
        }
        self.cases.extend(o.cases);
    }
}

/// Distances between the points of two grasps, end to end, paired the way
/// that makes them closest (a grasp's points have no inherent order).
///
/// ```
/// use fibregrasp::eval::paired_distances;
/// let d = paired_distances([[0.0, 0.0], [10.0, 0.0]], [[10.0, 1.0], [0.0, 2.0]]);
/// assert_eq!(d, [2.0, 1.0]);
/// ```
pub fn paired_distances(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [f64; 2] {
    let d = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    let same = [d(a[0], b[0]), d(a[1], b[1])];
    let swap = [d(a[0], b[1]), d(a[1], b[0])];
    if same[0] + same[1] <= swap[0] + swap[1] {
        same
    } else {
        swap
    }
}

/// The status the analysis gave a fibre: that of its primary object, if it
/// owns it (otherwise the fibre was not reported on its own).
fn own_status(m: &matching::FibreMatch, r: &AnalysisResult) -> Option<Status> {
    m.primary
        .filter(|_| m.owns_primary)
        .map(|o| r.objects[o].status)
}

/// Compares one scene's result (in the truth's coordinates) with its truth.
pub fn tally_scene(scene: &str, truth: &GroundTruth, result: &AnalysisResult) -> Tally {
    let sm: SceneMatch = match_scene(truth, result);
    let um = truth.um_per_px;
    let mut t = Tally {
        scenes: 1,
        fibres: truth.fibres.len(),
        long_fibres: truth.fibres.iter().filter(|f| !f.is_fine()).count(),
        ..Tally::default()
    };
    let case = |kind, fibre: Option<u32>, object: Option<usize>, tr, an, detail: String| Case {
        scene: scene.to_string(),
        kind,
        fibre,
        object: object.map(|o| result.objects[o].id),
        truth: tr,
        analysis: an,
        rule: object.and_then(|o| result.objects[o].reason.as_ref().map(|r| r.rule)),
        detail,
    };
    match (&truth.ring, &result.ring) {
        (Some(tr), Some(r)) => {
            t.ring_center_err_px
                .push(crate::geom::dist(r.center_px, tr.center_px));
            t.ring_radius_err_px
                .push(r.inner_radius_px - tr.inner_radius_px);
        }
        (Some(_), None) => t.ring_missed += 1,
        (None, _) => {}
    }
    for (f, m) in truth.fibres.iter().zip(&sm.fibres) {
        if !f.oracle.object {
            continue;
        }
        t.expected += 1;
        let long = !f.is_fine();
        t.expected_long += long as usize;
        let truth_status = f.oracle.status;
        let primary_status = m.primary.map(|o| result.objects[o].status);
        if !m.detected {
            t.not_detected += 1;
            t.not_detected_long += long as usize;
            t.cases.push(case(
                CaseKind::Missed,
                Some(f.id),
                m.primary,
                truth_status,
                primary_status,
                format!("{:.0}% of the centreline covered", 100.0 * m.covered),
            ));
        }
        if m.cut {
            t.cut += 1;
            if m.cut_in_tip {
                t.cut_in_tip += 1;
            }
        }
        if !m.fused_with.is_empty() {
            // Fused with a fibre the image could divide it from counts;
            // with none such (a valley shallower than SEPARABLE_DEPTH to
            // every partner), apart.
            let separable = m
                .fused_with
                .iter()
                .any(|&g| super::separable::pair_separable(truth, f.id, g));
            let detail = if separable {
                t.fused += 1;
                format!("fused with fibres {:?}", m.fused_with)
            } else {
                t.fused_shallow += 1;
                format!(
                    "fused with fibres {:?}, too shallow a valley to divide (below {} of the lower peak without noise)",
                    m.fused_with,
                    super::separable::SEPARABLE_DEPTH
                )
            };
            t.cases.push(case(
                CaseKind::Fused,
                Some(f.id),
                m.primary,
                truth_status,
                primary_status,
                detail,
            ));
        }
        // Overlap detection, on inspected blobs (too_long is decided first);
        // a near-touching pair allowed to stay one object is left out.
        if m.detected
            && m.merged_with.is_empty()
            && truth_status != Some(Status::TooLong)
            && primary_status.is_some_and(|s| s != Status::TooLong)
        {
            let is = truth_status == Some(Status::Overlapping);
            let said = primary_status == Some(Status::Overlapping);
            t.overlap.add(is, said);
            if is != said {
                t.cases.push(case(
                    if is {
                        CaseKind::OverlapMissed
                    } else {
                        CaseKind::OverlapFalse
                    },
                    Some(f.id),
                    m.primary,
                    truth_status,
                    primary_status,
                    format!("blob of {} fibres", f.blob_fibres),
                ));
            }
        }
        // Graspability.
        let is = truth_status == Some(Status::Graspable);
        let said = own_status(m, result) == Some(Status::Graspable);
        t.graspability.add(is, said);
        if is != said {
            t.cases.push(case(
                if is {
                    CaseKind::GraspableMissed
                } else {
                    CaseKind::GraspableFalse
                },
                Some(f.id),
                m.primary,
                truth_status,
                primary_status,
                match (f.clearance_um.is_finite(), f.oracle.margin_deg) {
                    // An annotation knows neither.
                    (false, None) => format!("length {:.0} µm", f.length_um),
                    _ => format!(
                        "clearance {:.0} µm, length {:.0} µm, margin {:?}°",
                        f.clearance_um,
                        f.length_um,
                        f.oracle.margin_deg.map(|x| (x * 10.0).round() / 10.0)
                    ),
                },
            ));
        }
        if is && said {
            let o = &result.objects[m.primary.unwrap()];
            if let (Some(tg), Some(ag)) = (&f.oracle.grasp, &o.grasp) {
                let d = paired_distances(tg.points_px, ag.points_px).map(|x| x * um);
                t.grasp_dist_um.extend(d);
                if d[0].max(d[1]) > FAR_GRASP_UM {
                    t.cases.push(case(
                        CaseKind::GraspFar,
                        Some(f.id),
                        m.primary,
                        truth_status,
                        primary_status,
                        format!("{:.0} and {:.0} µm from the oracle's", d[0], d[1]),
                    ));
                }
            }
            if let Some(l) = o.length_um {
                let e = 100.0 * (l - f.length_um) / f.length_um;
                t.length_err_pct.push(e);
                if e.abs() > LENGTH_OFF_PCT {
                    t.cases.push(case(
                        CaseKind::LengthOff,
                        Some(f.id),
                        m.primary,
                        truth_status,
                        primary_status,
                        format!("{l:.0} µm measured, {:.0} µm true ({e:+.1}%)", f.length_um),
                    ));
                }
            }
            if let Some(c) = o.curl {
                t.curl_err.push(c - f.curl);
            }
        }
    }
    // Graspable objects made of several fibres, or of no expected fibre.
    for (oi, o) in result.objects.iter().enumerate() {
        if o.status != Status::Graspable {
            continue;
        }
        let multi = sm.multi_fibre(oi, truth);
        if multi.len() >= 2 {
            let visible = crate::synth::visible::any_pair_visible(truth, &multi);
            if visible {
                t.multi_fibre_graspable += 1;
            } else {
                t.multi_fibre_graspable_invisible += 1;
            }
            t.cases.push(case(
                CaseKind::MultiFibreGraspable,
                sm.owner[oi],
                Some(oi),
                sm.owner[oi]
                    .and_then(|f| sm.fibre(truth, f))
                    .and_then(|f| f.oracle.status),
                Some(o.status),
                if visible {
                    format!("covers fibres {multi:?}")
                } else {
                    format!("covers fibres {multi:?}, a pair the image cannot show (along l_min neither an edge 0.5 px beyond the other's nor an overlap brighter than the noise)")
                },
            ));
        }
        let expected_owner = sm.owner[oi]
            .and_then(|f| sm.fibre(truth, f))
            .is_some_and(|f| f.oracle.object);
        if !expected_owner {
            t.spurious_graspable += 1;
            t.cases.push(case(
                CaseKind::SpuriousGraspable,
                sm.owner[oi],
                Some(oi),
                None,
                Some(o.status),
                format!("bbox {:?}", o.bbox_px),
            ));
        }
    }
    t
}

/// The rotation study of one scene: `results[k]` is the analysis of the
/// scene rotated by k·90°, mapped back to the original's coordinates.
pub fn tally_rotation(
    scene: &str,
    truth: &GroundTruth,
    results: &[AnalysisResult],
) -> (RotationTally, Vec<Case>) {
    let matches: Vec<SceneMatch> = results.iter().map(|r| match_scene(truth, r)).collect();
    let mut rt = RotationTally::default();
    let mut cases = Vec::new();
    // `match_scene` keeps the truth's order: a fibre's match is at its index.
    for (fi, f) in truth.fibres.iter().enumerate() {
        if !f.oracle.object {
            continue;
        }
        let grasps: Vec<Option<[[f64; 2]; 2]>> = matches
            .iter()
            .zip(results)
            .map(|(m, r)| {
                let fm = &m.fibres[fi];
                (own_status(fm, r) == Some(Status::Graspable))
                    .then(|| {
                        r.objects[fm.primary.unwrap()]
                            .grasp
                            .as_ref()
                            .map(|g| g.points_px)
                    })
                    .flatten()
            })
            .collect();
        let k = grasps.iter().filter(|g| g.is_some()).count();
        if k == 0 {
            continue;
        }
        rt.histogram[k - 1] += 1;
        if k < results.len() {
            cases.push(Case {
                scene: scene.to_string(),
                kind: CaseKind::RotationUnstable,
                fibre: Some(f.id),
                object: None,
                truth: f.oracle.status,
                analysis: None,
                rule: None,
                detail: format!(
                    "graspable at {:?}°",
                    grasps
                        .iter()
                        .enumerate()
                        .filter(|(_, g)| g.is_some())
                        .map(|(i, _)| i * 90)
                        .collect::<Vec<_>>()
                ),
            });
        }
        for a in 0..grasps.len() {
            for b in a + 1..grasps.len() {
                if let (Some(p), Some(q)) = (grasps[a], grasps[b]) {
                    rt.dist_um
                        .extend(paired_distances(p, q).map(|x| x * truth.um_per_px));
                }
            }
        }
    }
    (rt, cases)
}

#[cfg(test)]
mod tests;
