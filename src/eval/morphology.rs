//! The morphology's figures against the truth (the fibre analysts'
//! measures of `analysis::morphology`): kinks found against kinks drawn,
//! false kinks on fibres drawn without, the curl index's error and the
//! population's length-weighted mean length, with the project's targets.
//!
//! Only fibres the analysis saw whole and alone count: a true single fibre
//! (not a fine) whose primary object it owns, not cut, reported as a single
//! fibre with its morphology. A found kink matches a drawn one within
//! [`KINK_MATCH_WIDTHS`] fibre widths (nearest pairs first, each once).

use serde::Serialize;

use super::matching::match_scene;
use crate::contract::AnalysisResult;
use crate::geom::dist;
use crate::stats::median;
use crate::synth::{FibreKind, GroundTruth};

/// A found kink is a drawn one's when within this many fibre widths of it.
pub const KINK_MATCH_WIDTHS: f64 = 3.0;

/// The kinks the recall, precision and angle targets are about (degrees
/// and more): smaller ones are counted, not held to them.
pub const TARGET_KINK_DEG: f64 = 20.0;

/// What the morphology of one or more scenes came to.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MorphologyTally {
    /// Fibres counted (seen whole and alone).
    pub fibres: usize,
    /// Drawn kinks of [`TARGET_KINK_DEG`] or more.
    pub drawn: usize,
    /// Of those, found.
    pub drawn_found: usize,
    /// Found kinks of [`TARGET_KINK_DEG`] or more.
    pub found: usize,
    /// Of those, drawn.
    pub found_drawn: usize,
    /// |found − drawn| angle (degrees) of every drawn kink of
    /// [`TARGET_KINK_DEG`] or more that was found.
    pub angle_err_deg: Vec<f64>,
    /// Kinks found on curly fibres drawn without kinks.
    pub curly_false: usize,
    /// The length of those fibres (mm).
    pub curly_mm: f64,
    /// Kinks found on any fibre drawn without kinks.
    pub unkinked_false: usize,
    /// The length of those fibres (mm).
    pub unkinked_mm: f64,
    /// Measured − true curl index of every fibre.
    pub curl_index_err: Vec<f64>,
    /// `(true, measured)` length (µm) of every fibre.
    pub lengths_um: Vec<[f64; 2]>,
}

impl MorphologyTally {
    /// Adds another tally's counts.
    pub fn merge(&mut self, o: MorphologyTally) {
        self.fibres += o.fibres;
        self.drawn += o.drawn;
        self.drawn_found += o.drawn_found;
        self.found += o.found;
        self.found_drawn += o.found_drawn;
        self.angle_err_deg.extend(o.angle_err_deg);
        self.curly_false += o.curly_false;
        self.curly_mm += o.curly_mm;
        self.unkinked_false += o.unkinked_false;
        self.unkinked_mm += o.unkinked_mm;
        self.curl_index_err.extend(o.curl_index_err);
        self.lengths_um.extend(o.lengths_um);
    }
}

/// The morphology of `result` (in the truth's coordinates) against `truth`.
pub fn tally_morphology(truth: &GroundTruth, result: &AnalysisResult) -> MorphologyTally {
    let sm = match_scene(truth, result);
    let um = truth.um_per_px;
    let mut t = MorphologyTally::default();
    for (f, m) in truth.fibres.iter().zip(&sm.fibres) {
        let alone = f.oracle.object && f.blob_fibres == 1 && !f.is_fine();
        let Some(o) = m
            .primary
            .filter(|_| alone && m.owns_primary && m.detected && !m.cut)
        else {
            continue;
        };
        let obj = &result.objects[o];
        let Some(morph) = obj
            .morphology
            .as_ref()
            .filter(|_| obj.status.is_single_fibre())
        else {
            continue;
        };
        t.fibres += 1;
        t.curl_index_err.push(morph.curl_index - f.curl);
        t.lengths_um.push([f.length_um, morph.contour_um]);
        let mm = f.length_um / 1000.0;
        if f.kinks.is_empty() {
            t.unkinked_false += morph.kinks.len();
            t.unkinked_mm += mm;
            if f.kind == FibreKind::Curly {
                t.curly_false += morph.kinks.len();
                t.curly_mm += mm;
            }
        }
        // Nearest pairs first, each kink once.
        let tol = KINK_MATCH_WIDTHS * f.width_um / um;
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (i, d) in f.kinks.iter().enumerate() {
            for (j, k) in morph.kinks.iter().enumerate() {
                let e = dist(d.at_px, k.at_px);
                if e <= tol {
                    pairs.push((e, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut drawn_of = vec![None; f.kinks.len()];
        let mut found_of = vec![None; morph.kinks.len()];
        for (_, i, j) in pairs {
            if drawn_of[i].is_none() && found_of[j].is_none() {
                drawn_of[i] = Some(j);
                found_of[j] = Some(i);
            }
        }
        for (d, hit) in f.kinks.iter().zip(&drawn_of) {
            if d.angle_deg >= TARGET_KINK_DEG {
                t.drawn += 1;
                if let Some(j) = *hit {
                    t.drawn_found += 1;
                    t.angle_err_deg
                        .push((morph.kinks[j].angle_deg - d.angle_deg).abs());
                }
            }
        }
        for (k, hit) in morph.kinks.iter().zip(&found_of) {
            if k.angle_deg >= TARGET_KINK_DEG {
                t.found += 1;
                t.found_drawn += hit.is_some() as usize;
            }
        }
    }
    t
}

/// The morphology's figures and whether each meets its target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MorphologyReport {
    /// Fibres counted.
    pub fibres: usize,
    /// Drawn kinks of 20° or more, and found ones.
    pub kinks_drawn: usize,
    /// Found kinks of 20° or more.
    pub kinks_found: usize,
    /// Share of drawn kinks of 20° or more found (target ≥ 0.95).
    pub kink_recall: Option<f64>,
    /// Share of found kinks of 20° or more that were drawn (target ≥ 0.95).
    pub kink_precision: Option<f64>,
    /// Median |angle error| of the found ones (degrees; target ≤ 5).
    pub kink_angle_err_median_deg: Option<f64>,
    /// Kinks found per 10 mm of curly fibre drawn without (target ≤ 1).
    pub curly_false_per_10mm: Option<f64>,
    /// Kinks found per 10 mm of any fibre drawn without.
    pub unkinked_false_per_10mm: Option<f64>,
    /// Median |curl index error| (target ≤ 0.005).
    pub curl_index_err_median: Option<f64>,
    /// The true population's length-weighted mean length L_l = Σl²/Σl (µm).
    pub l_l_true_um: Option<f64>,
    /// The measured one, over the same fibres (µm).
    pub l_l_measured_um: Option<f64>,
    /// Its error (%; target within ±1).
    pub l_l_err_pct: Option<f64>,
    /// Every target missed, by name; empty when all are met.
    pub missed: Vec<String>,
}

impl MorphologyReport {
    /// The figures of `t` against the targets.
    pub fn new(t: &MorphologyTally) -> MorphologyReport {
        let share = |a: usize, b: usize| (b > 0).then(|| a as f64 / b as f64);
        let per_10mm = |n: usize, mm: f64| (mm > 0.0).then(|| 10.0 * n as f64 / mm);
        let abs: Vec<f64> = t.curl_index_err.iter().map(|e| e.abs()).collect();
        let l_l = |k: usize| {
            let (s1, s2) = t
                .lengths_um
                .iter()
                .fold((0.0, 0.0), |(a, b), l| (a + l[k], b + l[k] * l[k]));
            (s1 > 0.0).then(|| s2 / s1)
        };
        let (lt, lm) = (l_l(0), l_l(1));
        let mut r = MorphologyReport {
            fibres: t.fibres,
            kinks_drawn: t.drawn,
            kinks_found: t.found,
            kink_recall: share(t.drawn_found, t.drawn),
            kink_precision: share(t.found_drawn, t.found),
            kink_angle_err_median_deg: median(&t.angle_err_deg),
            curly_false_per_10mm: per_10mm(t.curly_false, t.curly_mm),
            unkinked_false_per_10mm: per_10mm(t.unkinked_false, t.unkinked_mm),
            curl_index_err_median: median(&abs),
            l_l_true_um: lt,
            l_l_measured_um: lm,
            l_l_err_pct: lt.zip(lm).map(|(a, b)| 100.0 * (b - a) / a),
            missed: Vec::new(),
        };
        let checks = [
            ("kink_recall", r.kink_recall.is_none_or(|v| v >= 0.95)),
            ("kink_precision", r.kink_precision.is_none_or(|v| v >= 0.95)),
            (
                "kink_angle_err_median_deg",
                r.kink_angle_err_median_deg.is_none_or(|v| v <= 5.0),
            ),
            (
                "curly_false_per_10mm",
                r.curly_false_per_10mm.is_none_or(|v| v <= 1.0),
            ),
            (
                "curl_index_err_median",
                r.curl_index_err_median.is_none_or(|v| v <= 0.005),
            ),
            ("l_l_err_pct", r.l_l_err_pct.is_none_or(|v| v.abs() <= 1.0)),
        ];
        r.missed = checks
            .iter()
            .filter(|c| !c.1)
            .map(|c| c.0.to_string())
            .collect();
        r
    }
}

impl std::fmt::Display for MorphologyReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
        writeln!(
            f,
            "Morphology ({} fibres seen whole and alone)",
            self.fibres
        )?;
        writeln!(
            f,
            "  kinks >= 20°: {} drawn, {} found; recall {} (>= 0.95), precision {} (>= 0.95)",
            self.kinks_drawn,
            self.kinks_found,
            o(self.kink_recall, 3),
            o(self.kink_precision, 3)
        )?;
        writeln!(
            f,
            "  kink angle error, median: {}° (<= 5)",
            o(self.kink_angle_err_median_deg, 2)
        )?;
        writeln!(
            f,
            "  false kinks per 10 mm: curly fibres {} (<= 1), all fibres without kinks {}",
            o(self.curly_false_per_10mm, 2),
            o(self.unkinked_false_per_10mm, 2)
        )?;
        writeln!(
            f,
            "  curl index error, median |e|: {} (<= 0.005)",
            o(self.curl_index_err_median, 4)
        )?;
        writeln!(
            f,
            "  L_l: true {} µm, measured {} µm, error {} % (within 1)",
            o(self.l_l_true_um, 1),
            o(self.l_l_measured_um, 1),
            o(self.l_l_err_pct, 2)
        )?;
        if self.missed.is_empty() {
            writeln!(f, "  all morphology targets met")
        } else {
            writeln!(f, "  missed: {}", self.missed.join(", "))
        }
    }
}
