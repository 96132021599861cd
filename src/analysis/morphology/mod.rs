//! A single fibre's morphology by the fibre analysts' definitions (the
//! result contract's "Morphology (single fibres)"): contour and projected
//! length, Jordan & Page's curl index and the shape factor, the kinks
//! (`kinks.rs`) with their angle classes and Kibblewhite's kink index,
//! and the spread of the width along the centreline (`width.rs`); one
//! fibre's morphology over several frames (`median.rs`); and the
//! statistics of a population of fibres (`population.rs`), with its
//! distributions in bins (`histogram.rs`).
//!
//! Pure: the inspection's measurements of one fibre in, the contract's
//! [`Morphology`] out. The definitions, their formulas and sources, and
//! how they differ from a flow-cell analyser's, are in the guide's
//! "Fibre morphology" page.
//!
//! ```
//! use fibregrasp::analysis::morphology::{morphology, FibreMeasures};
//! // A fibre of 200 px in two straight legs meeting at 60°, 3 px wide, at 11 µm/px.
//! let (c, s) = (60f64.to_radians().cos(), 60f64.to_radians().sin());
//! let mut centre: Vec<[f64; 2]> = (0..=100).map(|i| [i as f64, 0.0]).collect();
//! centre.extend((1..=100).map(|i| [100.0 + i as f64 * c, i as f64 * s]));
//! let m = morphology(&FibreMeasures {
//!     centreline_px: &centre, contour_px: 200.0, f_max_px: 173.2,
//!     widths_px: &[2.8, 3.0, 3.0, 3.2], um_per_px: 11.0,
//! });
//! assert_eq!(m.contour_um, 2200.0);
//! assert!((m.curl_index - (200.0 / 173.2 - 1.0)).abs() < 1e-12);
//! assert!((m.shape_factor_pct - 86.6).abs() < 1e-9);
//! assert_eq!(m.kinks.len(), 1);
//! assert_eq!(m.kink_classes.from_46_to_90, 1);
//! assert!((m.kink_index_per_mm - 3.0 / 2.2).abs() < 1e-12);
//! assert_eq!((m.width_um.p10, m.width_um.median, m.width_um.p90), (2.8 * 11.0, 33.0, 3.2 * 11.0));
//! ```

use crate::contract::{Kink, KinkClasses, Morphology};

pub mod histogram;
pub mod kinks;
pub mod median;
pub mod population;
pub mod width;

/// What the inspection measured of one single fibre, in pixels.
#[derive(Debug, Clone, Copy)]
pub struct FibreMeasures<'a> {
    /// The sub-pixel centreline across the fibre (the intensity centroid),
    /// tip to tip, for the kinks.
    pub centreline_px: &'a [[f64; 2]],
    /// L(n), the length of the centreline extended to the tips (px).
    pub contour_px: f64,
    /// F_max, the long side of the fibre's minimum-area rectangle (px).
    pub f_max_px: f64,
    /// The half-maximum widths along the centreline, the tapering tips
    /// left out (px).
    pub widths_px: &'a [f64],
    /// The scale (µm per px).
    pub um_per_px: f64,
}

/// The morphology of the fibre measured as `m`. The projected length is
/// F_max but never more than the contour (on a straight fibre the outline's
/// rectangle can come out a hair longer), so that the curl index is the
/// result's `curl`, which is never negative.
pub fn morphology(m: &FibreMeasures) -> Morphology {
    let um = m.um_per_px;
    let contour = m.contour_px.max(0.0);
    let projected = m.f_max_px.min(contour).max(0.0);
    let (curl_index, shape_factor_pct) = if projected > 0.0 && contour > 0.0 {
        (contour / projected - 1.0, 100.0 * projected / contour)
    } else {
        (0.0, 100.0)
    };
    let width = width::spread(m.widths_px);
    let found = kinks::find_kinks(m.centreline_px, width.median);
    let kinks: Vec<Kink> = found
        .iter()
        .map(|k| Kink {
            at_px: k.at,
            angle_deg: k.angle_deg,
            arc_um: k.arc_px * um,
        })
        .collect();
    let kink_classes = KinkClasses::of(kinks.iter().map(|k| k.angle_deg));
    let contour_mm = contour * um / 1000.0;
    let kink_index_per_mm = if contour_mm > 0.0 {
        kink_classes.weighted() as f64 / contour_mm
    } else {
        0.0
    };
    Morphology {
        contour_um: contour * um,
        projected_um: projected * um,
        curl_index,
        shape_factor_pct,
        kinks,
        kink_classes,
        kink_index_per_mm,
        width_um: width.scaled(um),
    }
}
