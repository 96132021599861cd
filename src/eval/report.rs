//! The report of an evaluation: a [`Tally`] summarised into the paper's
//! figures ([`Report::new`]), the project's targets checked against them,
//! and the report printed as a table.

use serde::{Deserialize, Serialize};

use super::metrics::{percent, AbsQuantiles, Confusion, MeanSd};
use super::tally::{Case, Tally};

/// The schema tag of an evaluation report.
pub const REPORT_SCHEMA: &str = "fibregrasp.eval/1";

/// A yes/no decision's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The counts.
    pub confusion: Confusion,
    /// TP / (TP + FN).
    pub sensitivity: Option<f64>,
    /// TN / (TN + FP).
    pub specificity: Option<f64>,
}

impl From<Confusion> for Decision {
    fn from(c: Confusion) -> Self {
        Decision {
            confusion: c,
            sensitivity: c.sensitivity(),
            specificity: c.specificity(),
        }
    }
}

/// Table 2's fibre detection figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Expected fibres not detected (%).
    pub not_detected_pct: f64,
    /// Expected fibres of 1 mm or more not detected (%): fines (below L_min,
    /// trash on their own) left out, as the paper counts fibres.
    pub not_detected_long_pct: f64,
    /// Expected fibres cut (%).
    pub cut_pct: f64,
    /// Expected fibres cut near their ends only (%).
    pub cut_in_tip_pct: f64,
    /// Expected fibres fused with fibres they do not touch (%).
    pub fused_pct: f64,
    /// Counts behind the percentages.
    pub not_detected: usize,
    /// Count of cut fibres.
    pub cut: usize,
    /// Count of fibres cut in the tip.
    pub cut_in_tip: usize,
    /// Count of fused fibres.
    pub fused: usize,
    /// Expected fibres fused only with fibres too close to divide in the
    /// image (a noise-free valley below 0.1 of the lower peak,
    /// `eval::separable`), counted apart from `fused` (%).
    #[serde(default)]
    pub fused_shallow_pct: f64,
    /// Count of those.
    #[serde(default)]
    pub fused_shallow: usize,
}

/// Fig. 7 and Table 4's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rotation {
    /// Fibres graspable in at least one orientation.
    pub fibres: usize,
    /// How many have confidence 0.25, 0.50, 0.75 and 1.00.
    pub histogram: [usize; 4],
    /// Share with confidence 1.00.
    pub share_full: Option<f64>,
    /// Algorithm–algorithm distance between grasp points of the same end (µm).
    pub grasp_points_um: MeanSd,
}

/// The ring's circle against the truth's, over the scenes with a ring.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RingFit {
    /// Scenes with a ring in the truth.
    pub scenes: usize,
    /// Of those, scenes where the analysis found no ring.
    pub missed: usize,
    /// Distance of the found centre from the true one (px), largest.
    pub center_err_max_px: f64,
    /// ... and mean.
    pub center_err_mean_px: f64,
    /// |found − true| inner radius (px), largest.
    pub radius_err_max_px: f64,
    /// ... and mean.
    pub radius_err_mean_px: f64,
    /// Mean signed inner radius error (px): negative for a circle too small.
    pub radius_bias_px: f64,
}

impl RingFit {
    fn of(t: &Tally) -> RingFit {
        let max = |v: &[f64]| v.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let mean = |v: &[f64]| MeanSd::of(&v.iter().map(|x| x.abs()).collect::<Vec<_>>()).mean;
        RingFit {
            scenes: t.ring_center_err_px.len() + t.ring_missed,
            missed: t.ring_missed,
            center_err_max_px: max(&t.ring_center_err_px),
            center_err_mean_px: mean(&t.ring_center_err_px),
            radius_err_max_px: max(&t.ring_radius_err_px),
            radius_err_mean_px: mean(&t.ring_radius_err_px),
            radius_bias_px: MeanSd::of(&t.ring_radius_err_px).mean,
        }
    }

    /// A figure of the scenes with a ring: `None` when one found none.
    fn figure(&self, v: f64) -> Option<f64> {
        (self.missed == 0).then_some(v)
    }
}

/// A target of the project and whether it is met.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetCheck {
    /// The figure.
    pub figure: String,
    /// What the paper reports.
    pub paper: String,
    /// The bound, e.g. "<= 0.3".
    pub target: String,
    /// The figure measured (`None` when undefined, e.g. no positives).
    pub value: Option<f64>,
    /// Whether `value` meets the bound.
    pub met: bool,
}

/// The evaluation of a set of scenes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Always [`REPORT_SCHEMA`].
    pub schema: String,
    /// Scenes evaluated.
    pub scenes: usize,
    /// True fibres, fines included.
    pub fibres: usize,
    /// True fibres of 1 mm or more.
    pub long_fibres: usize,
    /// True fibres whose blob is an object (the denominators of Table 2).
    pub expected_objects: usize,
    /// Table 2, fibre detection.
    pub detection: Detection,
    /// Table 2, overlap detection.
    pub overlap: Decision,
    /// Table 6, against the oracle.
    pub graspability: Decision,
    /// Graspable objects made of two or more fibres that the image shows
    /// as two (a partner's edge 0.5 px beyond its host's along l_min).
    pub multi_fibre_graspable: usize,
    /// Graspable objects made of two or more fibres that the image cannot
    /// show as more than one, counted apart.
    #[serde(default)]
    pub multi_fibre_graspable_invisible: usize,
    /// Graspable objects that are no expected fibre.
    pub spurious_graspable: usize,
    /// Distance of grasp points to the oracle's (µm), fibres graspable in both.
    pub grasp_points_um: MeanSd,
    /// Length error (%), fibres graspable in both.
    pub length_error_pct: AbsQuantiles,
    /// Curl error, fibres graspable in both.
    pub curl_error: AbsQuantiles,
    /// The rotation study, when run.
    pub rotation: Option<Rotation>,
    /// The ring's circle, over the scenes with a ring.
    #[serde(default)]
    pub ring: RingFit,
    /// The targets.
    pub targets: Vec<TargetCheck>,
    /// Every case behind a figure that is not perfect.
    pub cases: Vec<Case>,
}

/// How strict [`Report::new`] checks the targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strictness {
    /// The targets as stated (for the evaluation set).
    Targets,
    /// The targets with a small margin, for the test suite's few scenes,
    /// whose figures rest on fewer fibres.
    SmallSet,
}

impl Report {
    /// Summarises a tally and checks the targets.
    pub fn new(t: Tally, strictness: Strictness) -> Report {
        let e = t.expected;
        let rotation = t.rotation.as_ref().map(|r| {
            let n: usize = r.histogram.iter().sum();
            Rotation {
                fibres: n,
                histogram: r.histogram,
                share_full: (n > 0).then(|| r.histogram[3] as f64 / n as f64),
                grasp_points_um: MeanSd::of(&r.dist_um),
            }
        });
        let mut report = Report {
            schema: REPORT_SCHEMA.to_string(),
            scenes: t.scenes,
            fibres: t.fibres,
            long_fibres: t.long_fibres,
            expected_objects: e,
            detection: Detection {
                not_detected_pct: percent(t.not_detected, e),
                not_detected_long_pct: percent(t.not_detected_long, t.expected_long),
                cut_pct: percent(t.cut, e),
                cut_in_tip_pct: percent(t.cut_in_tip, e),
                fused_pct: percent(t.fused, e),
                not_detected: t.not_detected,
                cut: t.cut,
                cut_in_tip: t.cut_in_tip,
                fused: t.fused,
                fused_shallow_pct: percent(t.fused_shallow, e),
                fused_shallow: t.fused_shallow,
            },
            overlap: t.overlap.into(),
            graspability: t.graspability.into(),
            multi_fibre_graspable: t.multi_fibre_graspable,
            multi_fibre_graspable_invisible: t.multi_fibre_graspable_invisible,
            spurious_graspable: t.spurious_graspable,
            grasp_points_um: MeanSd::of(&t.grasp_dist_um),
            length_error_pct: AbsQuantiles::of(&t.length_err_pct),
            curl_error: AbsQuantiles::of(&t.curl_err),
            rotation,
            ring: RingFit::of(&t),
            targets: Vec::new(),
            cases: t.cases,
        };
        report.targets = report.check(strictness);
        report
    }

    /// Whether every target is met.
    pub fn all_met(&self) -> bool {
        self.targets.iter().all(|t| t.met)
    }

    fn check(&self, s: Strictness) -> Vec<TargetCheck> {
        let small = s == Strictness::SmallSet;
        let grasp_mean = (self.grasp_points_um.n > 0).then_some(self.grasp_points_um.mean);
        let rot = self.rotation.as_ref();
        let rows = [
            Target {
                figure: "not detected %",
                paper: "0.3",
                value: Some(self.detection.not_detected_pct),
                at_most: true,
                bound: 0.3,
                small_set_bound: 1.0,
            },
            Target {
                figure: "fused %",
                paper: "0.5",
                value: Some(self.detection.fused_pct),
                at_most: true,
                bound: 0.5,
                small_set_bound: 1.0,
            },
            Target {
                figure: "overlap sensitivity",
                paper: "0.80",
                value: self.overlap.sensitivity,
                at_most: false,
                bound: 0.95,
                small_set_bound: 0.92,
            },
            Target {
                figure: "overlap specificity",
                paper: "1.00",
                value: self.overlap.specificity,
                at_most: false,
                bound: 0.99,
                small_set_bound: 0.98,
            },
            Target {
                figure: "graspability sensitivity",
                paper: "0.83 (vs a human)",
                value: self.graspability.sensitivity,
                at_most: false,
                bound: 0.97,
                small_set_bound: 0.92,
            },
            Target {
                figure: "graspability specificity",
                paper: "0.92 (vs a human)",
                value: self.graspability.specificity,
                at_most: false,
                bound: 0.995,
                small_set_bound: 0.95,
            },
            Target {
                figure: "graspable objects of two or more fibres",
                paper: "-",
                value: Some(self.multi_fibre_graspable as f64),
                at_most: true,
                bound: 0.0,
                small_set_bound: 0.0,
            },
            Target {
                figure: "grasp points vs oracle, mean µm",
                paper: "220 ± 90 (vs a human)",
                value: grasp_mean,
                at_most: true,
                bound: 10.0,
                small_set_bound: 12.0,
            },
            Target {
                figure: "rotation: share with confidence 1.00",
                paper: "> 0.90",
                value: rot.and_then(|r| r.share_full),
                at_most: false,
                bound: 0.97,
                small_set_bound: 0.95,
            },
            Target {
                figure: "rotation: grasp point distance, mean µm",
                paper: "65 ± 40",
                value: rot
                    .and_then(|r| (r.grasp_points_um.n > 0).then_some(r.grasp_points_um.mean)),
                at_most: true,
                bound: 5.0,
                small_set_bound: 6.0,
            },
            Target {
                figure: "length error, median |%|",
                paper: "-",
                value: (self.length_error_pct.n > 0).then_some(self.length_error_pct.median_abs),
                at_most: true,
                bound: 1.0,
                small_set_bound: 1.2,
            },
            Target {
                figure: "curl error, median |Δ|",
                paper: "-",
                value: (self.curl_error.n > 0).then_some(self.curl_error.median_abs),
                at_most: true,
                bound: 0.005,
                small_set_bound: 0.006,
            },
            Target {
                figure: "ring: centre error, max px",
                paper: "-",
                value: self.ring.figure(self.ring.center_err_max_px),
                at_most: true,
                bound: 0.5,
                small_set_bound: 0.5,
            },
            Target {
                figure: "ring: inner radius error, max px",
                paper: "-",
                value: self.ring.figure(self.ring.radius_err_max_px),
                at_most: true,
                bound: 0.5,
                small_set_bound: 0.5,
            },
        ];
        rows.into_iter()
            .filter(|t| rot.is_some() || !t.figure.starts_with("rotation"))
            .filter(|t| self.ring.scenes > 0 || !t.figure.starts_with("ring"))
            .map(|t| {
                let bound = if small { t.small_set_bound } else { t.bound };
                let met = t
                    .value
                    .is_some_and(|v| if t.at_most { v <= bound } else { v >= bound });
                TargetCheck {
                    figure: t.figure.to_string(),
                    paper: t.paper.to_string(),
                    target: format!("{} {}", if t.at_most { "<=" } else { ">=" }, bound),
                    value: t.value,
                    met,
                }
            })
            .collect()
    }
}

/// One target of the project, before it is checked: a row of the table
/// [`Report::check`] turns into a [`TargetCheck`].
struct Target {
    /// The figure's name, as the report prints it; rows of the rotation
    /// study start with "rotation" and are left out when it was not run.
    figure: &'static str,
    /// What the paper reports for the figure, for comparison in the table.
    paper: &'static str,
    /// The figure measured; `None` when undefined (e.g. no positives),
    /// which never meets the target.
    value: Option<f64>,
    /// Whether the bound is an upper one (errors, misses) rather than a
    /// lower one (sensitivities, shares).
    at_most: bool,
    /// The bound for the evaluation set ([`Strictness::Targets`]).
    bound: f64,
    /// The bound for the test suite's few scenes ([`Strictness::SmallSet`]),
    /// whose figures rest on fewer fibres.
    small_set_bound: f64,
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

/// `n` and the noun, singular for one: "1 scene", "3 scenes".
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{}, {} ({} of 1 mm or more), {}",
            count(self.scenes, "scene", "scenes"),
            count(self.fibres, "fibre", "fibres"),
            self.long_fibres,
            count(self.expected_objects, "expected object", "expected objects")
        )?;
        let d = &self.detection;
        writeln!(f, "\nFibre detection (Table 2)")?;
        writeln!(
            f,
            "  not detected   {:6.2} %  ({}); fibres of 1 mm or more only: {:.2} %",
            d.not_detected_pct, d.not_detected, d.not_detected_long_pct
        )?;
        writeln!(f, "  cut            {:6.2} %  ({})", d.cut_pct, d.cut)?;
        writeln!(
            f,
            "  cut in the tip {:6.2} %  ({})",
            d.cut_in_tip_pct, d.cut_in_tip
        )?;
        writeln!(
            f,
            "  fused          {:6.2} %  ({}); and {:.2} % ({}) too close to divide in the image",
            d.fused_pct, d.fused, d.fused_shallow_pct, d.fused_shallow
        )?;
        let dec = |f: &mut std::fmt::Formatter<'_>, name: &str, x: &Decision| {
            let c = x.confusion;
            writeln!(
                f,
                "  {name:<26} sensitivity {}  specificity {}  (TP {} FN {} TN {} FP {})",
                opt(x.sensitivity, 3),
                opt(x.specificity, 3),
                c.tp,
                c.fn_,
                c.tn,
                c.fp
            )
        };
        dec(f, "overlap detection", &self.overlap)?;
        writeln!(f, "\nGraspability against the oracle (Table 6)")?;
        dec(f, "graspable", &self.graspability)?;
        writeln!(
            f,
            "  graspable objects of two or more fibres: {} (and {} the image cannot show as two)",
            self.multi_fibre_graspable, self.multi_fibre_graspable_invisible
        )?;
        writeln!(
            f,
            "  graspable objects that are no expected fibre: {}",
            self.spurious_graspable
        )?;
        let g = &self.grasp_points_um;
        writeln!(
            f,
            "  grasp points vs oracle: {:.1} ± {:.1} µm (n = {})",
            g.mean, g.sd, g.n
        )?;
        let l = &self.length_error_pct;
        writeln!(
            f,
            "  length error: median {:.2} %, 95th percentile {:.2} % (n = {})",
            l.median_abs, l.p95_abs, l.n
        )?;
        let c = &self.curl_error;
        writeln!(
            f,
            "  curl error: median {:.4}, 95th percentile {:.4} (n = {})",
            c.median_abs, c.p95_abs, c.n
        )?;
        let r = &self.ring;
        if r.scenes > 0 {
            writeln!(
                f,
                "\nRing ({} scenes with a ring, {} without one found)",
                r.scenes, r.missed
            )?;
            writeln!(
                f,
                "  centre error: max {:.3} px, mean {:.3} px; inner radius error: max {:.3} px, mean {:.3} px (mean signed {:+.3} px)",
                r.center_err_max_px,
                r.center_err_mean_px,
                r.radius_err_max_px,
                r.radius_err_mean_px,
                r.radius_bias_px
            )?;
        }
        if let Some(r) = &self.rotation {
            writeln!(
                f,
                "\nRotation study (Fig. 7, Table 4): {} fibres graspable at least once",
                r.fibres
            )?;
            writeln!(
                f,
                "  confidence 0.25: {}  0.50: {}  0.75: {}  1.00: {}  (share 1.00: {})",
                r.histogram[0],
                r.histogram[1],
                r.histogram[2],
                r.histogram[3],
                opt(r.share_full, 3)
            )?;
            let g = &r.grasp_points_um;
            writeln!(
                f,
                "  algorithm-algorithm grasp points: {:.1} ± {:.1} µm (n = {})",
                g.mean, g.sd, g.n
            )?;
        }
        writeln!(
            f,
            "\n  {:<42} {:>22} {:>10} {:>10}",
            "target", "paper", "bound", "measured"
        )?;
        for t in &self.targets {
            writeln!(
                f,
                "  {:<42} {:>22} {:>10} {:>10} {}",
                t.figure,
                t.paper,
                t.target,
                t.value.map_or("n/a".to_string(), |v| format!("{v:.3}")),
                match (t.value, t.met) {
                    // Nothing to measure (no overlap in the set, no graspable
                    // fibre in both): not a miss.
                    (None, _) => "(nothing to measure)",
                    (Some(_), true) => "ok",
                    (Some(_), false) => "MISSED",
                }
            )?;
        }
        Ok(())
    }
}
