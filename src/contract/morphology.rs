//! The morphology of a single fibre as fibre analysts define it: lengths,
//! curl, kinks and widths (the result contract's "Morphology (single
//! fibres)"). The analysis fills it in [`crate::analysis::morphology`]; the
//! definitions, their formulas and their sources are in the guide's
//! "Fibre morphology" page.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The morphology of one single fibre (statuses 3–6), in µm and degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Morphology {
    /// Contour length: the object's `length_um`, L(n) of the centreline.
    pub contour_um: f64,
    /// Projected length: F_max, the long side of the fibre's minimum-area
    /// rectangle, as in `curl` (never more than `contour_um`).
    pub projected_um: f64,
    /// Jordan & Page's curl index, `contour_um / projected_um − 1`: equal
    /// to the object's `curl`.
    pub curl_index: f64,
    /// The shape factor some analysers report instead of the curl index:
    /// `100 · projected_um / contour_um`.
    pub shape_factor_pct: f64,
    /// Every kink: an abrupt change of the centreline's direction by at
    /// least 10° within the kink arc (three fibre widths, see the guide),
    /// in order along the `skeleton_px`.
    pub kinks: Vec<Kink>,
    /// How many kinks fall in each of the usual angle classes.
    pub kink_classes: KinkClasses,
    /// Kibblewhite's kink index, `(2·N(21–45) + 3·N(46–90) + 4·N(91–180)) /
    /// (contour_um / 1000)`, per mm of fibre.
    pub kink_index_per_mm: f64,
    /// The half-maximum width along the centreline (its tapering tips left
    /// out): median and the 10th and 90th percentiles.
    pub width_um: WidthSpread,
}

/// One kink of a fibre's centreline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Kink {
    /// Where it is centred, `[x, y]` image pixels on the centreline.
    pub at_px: [f64; 2],
    /// The angle between the directions of the straight stretches before
    /// and after it (0–180°), the smooth bend of the fibre between them
    /// taken out.
    pub angle_deg: f64,
    /// The arc of the centreline it takes (µm).
    pub arc_um: f64,
}

/// Kink counts by angle class, the angle rounded to whole degrees.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct KinkClasses {
    /// 10–20°: counted, not weighted in the kink index.
    #[serde(rename = "10-20")]
    pub from_10_to_20: u32,
    /// 21–45°, weight 2 in the kink index.
    #[serde(rename = "21-45")]
    pub from_21_to_45: u32,
    /// 46–90°, weight 3.
    #[serde(rename = "46-90")]
    pub from_46_to_90: u32,
    /// 91–180°, weight 4.
    #[serde(rename = "91-180")]
    pub from_91_to_180: u32,
}

/// The spread of a fibre's width along its centreline (µm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WidthSpread {
    /// The median: the object's `width_um`.
    pub median: f64,
    /// The 10th percentile.
    pub p10: f64,
    /// The 90th percentile.
    pub p90: f64,
}

impl KinkClasses {
    /// The counts of kinks of `angles_deg`: each rounded to whole degrees
    /// and counted in its class; angles below 10° are no kinks and are left
    /// out.
    ///
    /// ```
    /// use fibregrasp::contract::KinkClasses;
    /// let c = KinkClasses::of([9.4, 10.0, 20.4, 20.6, 45.0, 90.4, 90.6, 179.0]);
    /// assert_eq!((c.from_10_to_20, c.from_21_to_45, c.from_46_to_90, c.from_91_to_180), (2, 2, 1, 2));
    /// assert_eq!(c.weighted(), 2 * 2 + 3 + 4 * 2);
    /// ```
    pub fn of(angles_deg: impl IntoIterator<Item = f64>) -> KinkClasses {
        let mut c = KinkClasses::default();
        for a in angles_deg {
            match a.round() as i64 {
                10..=20 => c.from_10_to_20 += 1,
                21..=45 => c.from_21_to_45 += 1,
                46..=90 => c.from_46_to_90 += 1,
                91.. => c.from_91_to_180 += 1,
                _ => {}
            }
        }
        c
    }

    /// Kibblewhite's weighted count, `2·N(21–45) + 3·N(46–90) +
    /// 4·N(91–180)`: the kink index times the length in mm.
    pub fn weighted(&self) -> u32 {
        2 * self.from_21_to_45 + 3 * self.from_46_to_90 + 4 * self.from_91_to_180
    }
}
