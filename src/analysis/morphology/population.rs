//! Population statistics of single fibres, each counted once, as fibre
//! analysts report them: the number of fibres N, the arithmetic and the
//! length-weighted mean length (TAPPI T 232: L_n = Σl/N and L_l = Σl²/Σl,
//! over the fibres at or above a stated lower cut-off), the share of fines
//! (shorter than a stated length), the mean curl index and kink index, and
//! the spread of the fibres' widths.
//!
//! ```
//! use fibregrasp::analysis::morphology::population::{population, FibreSummary, PopulationRule};
//! let f = |l: f64, curl: f64| FibreSummary { contour_um: l, curl_index: curl, kink_index_per_mm: 0.5, width_um: 30.0 };
//! let p = population(&[f(1000.0, 0.1), f(3000.0, 0.3), f(150.0, 0.0)], &PopulationRule::default());
//! assert_eq!((p.n, p.counted), (3, 3));
//! assert!((p.l_n_um.unwrap() - 4150.0 / 3.0).abs() < 1e-9);
//! assert!((p.l_l_um.unwrap() - (1e6 + 9e6 + 22500.0) / 4150.0).abs() < 1e-9);
//! assert!((p.fines_share.unwrap() - 1.0 / 3.0).abs() < 1e-12); // below 200 µm
//! // With a lower cut-off of 200 µm the fine is left out of the means.
//! let p = population(&[f(1000.0, 0.1), f(3000.0, 0.3), f(150.0, 0.0)],
//!                    &PopulationRule { lower_cut_off_um: 200.0, ..PopulationRule::default() });
//! assert_eq!(p.counted, 2);
//! assert_eq!(p.l_l_um, Some(2500.0));
//! assert!((p.curl_index_mean.unwrap() - 0.2).abs() < 1e-12);
//! ```

use serde::{Deserialize, Serialize};

use super::width::spread;
use crate::contract::{Morphology, WidthSpread};

/// The cut-offs a population is reported with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PopulationRule {
    /// Fibres shorter than this (µm) are left out of the means (TAPPI
    /// T 232 asks for the cut-off to be stated); 0 counts every fibre.
    pub lower_cut_off_um: f64,
    /// Fibres shorter than this (µm) are fines, counted in `fines_share`.
    pub fines_below_um: f64,
}

impl Default for PopulationRule {
    /// No lower cut-off; fines below 200 µm, as the analysers count them.
    fn default() -> Self {
        PopulationRule {
            lower_cut_off_um: 0.0,
            fines_below_um: 200.0,
        }
    }
}

/// What a population needs of one fibre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FibreSummary {
    /// Contour length (µm).
    pub contour_um: f64,
    /// Jordan & Page's curl index.
    pub curl_index: f64,
    /// Kibblewhite's kink index (per mm).
    pub kink_index_per_mm: f64,
    /// Median width (µm).
    pub width_um: f64,
}

impl From<&Morphology> for FibreSummary {
    fn from(m: &Morphology) -> FibreSummary {
        FibreSummary {
            contour_um: m.contour_um,
            curl_index: m.curl_index,
            kink_index_per_mm: m.kink_index_per_mm,
            width_um: m.width_um.median,
        }
    }
}

/// A population's statistics; `None` where no fibre counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Population {
    /// The cut-offs they were taken with.
    pub rule: PopulationRule,
    /// Every fibre, fines included.
    pub n: usize,
    /// The fibres at or above the lower cut-off: those of the means.
    pub counted: usize,
    /// The arithmetic mean length Σl/N of the counted fibres (µm).
    pub l_n_um: Option<f64>,
    /// The length-weighted mean length Σl²/Σl of the counted fibres (µm).
    pub l_l_um: Option<f64>,
    /// The share of all fibres shorter than `rule.fines_below_um`.
    pub fines_share: Option<f64>,
    /// The counted fibres' mean curl index.
    pub curl_index_mean: Option<f64>,
    /// Their mean kink index (per mm).
    pub kink_index_mean_per_mm: Option<f64>,
    /// The spread of their median widths (µm).
    pub width_um: Option<WidthSpread>,
}

/// The statistics of `fibres` by `rule`.
pub fn population(fibres: &[FibreSummary], rule: &PopulationRule) -> Population {
    let n = fibres.len();
    let counted: Vec<&FibreSummary> = fibres
        .iter()
        .filter(|f| f.contour_um >= rule.lower_cut_off_um)
        .collect();
    let k = counted.len();
    let mean = |g: &dyn Fn(&FibreSummary) -> f64| {
        (k > 0).then(|| counted.iter().map(|f| g(f)).sum::<f64>() / k as f64)
    };
    let sum_l: f64 = counted.iter().map(|f| f.contour_um).sum();
    let sum_l2: f64 = counted.iter().map(|f| f.contour_um * f.contour_um).sum();
    let widths: Vec<f64> = counted.iter().map(|f| f.width_um).collect();
    Population {
        rule: *rule,
        n,
        counted: k,
        l_n_um: mean(&|f| f.contour_um),
        l_l_um: (sum_l > 0.0).then(|| sum_l2 / sum_l),
        fines_share: (n > 0).then(|| {
            fibres
                .iter()
                .filter(|f| f.contour_um < rule.fines_below_um)
                .count() as f64
                / n as f64
        }),
        curl_index_mean: mean(&|f| f.curl_index),
        kink_index_mean_per_mm: mean(&|f| f.kink_index_per_mm),
        width_um: (k > 0).then(|| spread(&widths)),
    }
}
