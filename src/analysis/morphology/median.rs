//! One fibre's morphology over several frames: each measure's median over
//! the frames, so that one noisy frame (a pixel step that reads as a small
//! kink, a blur that widens the fibre) does not decide what is recorded of
//! it. The population counts each tracked fibre by the median over its
//! clearest frames, and the record of an attempt keeps the median over the
//! frames before the grasp.
//!
//! Every number (contour and projected length, curl index, shape factor,
//! kink index, the width's median and percentiles) is that number's own
//! median, so that the medians of `curl_index` and of `shape_factor_pct`
//! need not follow from the medians of the two lengths exactly. The kinks
//! themselves (where they are, their angles) and their classes are those of
//! the median frame by kink count: among the frames with the median number
//! of kinks (the lower one of an even count), the one whose contour is
//! nearest the median contour.
//!
//! ```
//! use fibregrasp::analysis::morphology::median::median_summary;
//! use fibregrasp::analysis::morphology::population::FibreSummary;
//! let f = |l: f64, k: f64| FibreSummary { contour_um: l, curl_index: 0.1, kink_index_per_mm: k, width_um: 30.0 };
//! // One frame read a kink where the others read none: the median has none.
//! let m = median_summary(&[f(1000.0, 0.0), f(1010.0, 2.0), f(990.0, 0.0)]).unwrap();
//! assert_eq!((m.contour_um, m.kink_index_per_mm), (1000.0, 0.0));
//! assert_eq!(median_summary(&[]), None);
//! ```

use super::population::FibreSummary;
use crate::contract::{Morphology, WidthSpread};
use crate::stats::median;

/// The median of `g` over `frames` (0 for none: callers have at least one).
fn median_of<T>(frames: &[T], g: impl Fn(&T) -> f64) -> f64 {
    let v: Vec<f64> = frames.iter().map(g).collect();
    median(&v).unwrap_or(0.0)
}

/// Each measure's median over `frames`; `None` for no frame.
pub fn median_summary(frames: &[FibreSummary]) -> Option<FibreSummary> {
    (!frames.is_empty()).then(|| FibreSummary {
        contour_um: median_of(frames, |f| f.contour_um),
        curl_index: median_of(frames, |f| f.curl_index),
        kink_index_per_mm: median_of(frames, |f| f.kink_index_per_mm),
        width_um: median_of(frames, |f| f.width_um),
    })
}

/// The morphology over `frames` (the module's rule); `None` for no frame.
///
/// ```
/// use fibregrasp::analysis::morphology::median::median_morphology;
/// use fibregrasp::contract::{Kink, KinkClasses, Morphology, WidthSpread};
/// let m = |l: f64, kinks: usize| Morphology {
///     contour_um: l, projected_um: l / 1.1, curl_index: 0.1, shape_factor_pct: 100.0 / 1.1,
///     kinks: vec![Kink { at_px: [1.0, 2.0], angle_deg: 30.0, arc_um: 50.0 }; kinks],
///     kink_classes: KinkClasses { from_21_to_45: kinks as u32, ..KinkClasses::default() },
///     kink_index_per_mm: 2.0 * kinks as f64 / (l / 1000.0),
///     width_um: WidthSpread { median: 30.0, p10: 25.0, p90: 35.0 },
/// };
/// let over = median_morphology(&[m(2000.0, 1), m(2020.0, 0), m(1990.0, 1)]).unwrap();
/// assert_eq!(over.contour_um, 2000.0);
/// assert_eq!(over.kinks.len(), 1); // two frames of three saw the kink
/// assert_eq!(over.kink_classes.from_21_to_45, 1);
/// assert_eq!(over.kink_index_per_mm, 1.0);
/// ```
pub fn median_morphology(frames: &[Morphology]) -> Option<Morphology> {
    if frames.is_empty() {
        return None;
    }
    let contour_um = median_of(frames, |m| m.contour_um);
    let mut counts: Vec<usize> = frames.iter().map(|m| m.kinks.len()).collect();
    counts.sort_unstable();
    let kinks_median = counts[(counts.len() - 1) / 2];
    let median_frame = frames
        .iter()
        .filter(|m| m.kinks.len() == kinks_median)
        .min_by(|a, b| {
            (a.contour_um - contour_um)
                .abs()
                .total_cmp(&(b.contour_um - contour_um).abs())
        })
        .expect("the median count is some frame's");
    Some(Morphology {
        contour_um,
        projected_um: median_of(frames, |m| m.projected_um),
        curl_index: median_of(frames, |m| m.curl_index),
        shape_factor_pct: median_of(frames, |m| m.shape_factor_pct),
        kinks: median_frame.kinks.clone(),
        kink_classes: median_frame.kink_classes,
        kink_index_per_mm: median_of(frames, |m| m.kink_index_per_mm),
        width_um: WidthSpread {
            median: median_of(frames, |m| m.width_um.median),
            p10: median_of(frames, |m| m.width_um.p10),
            p90: median_of(frames, |m| m.width_um.p90),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::{Kink, KinkClasses};

    fn frame(l: f64, angles: &[f64]) -> Morphology {
        Morphology {
            contour_um: l,
            projected_um: l / 1.05,
            curl_index: 0.05,
            shape_factor_pct: 100.0 / 1.05,
            kinks: angles
                .iter()
                .map(|&a| Kink {
                    at_px: [l, a],
                    angle_deg: a,
                    arc_um: 40.0,
                })
                .collect(),
            kink_classes: KinkClasses::of(angles.iter().copied()),
            kink_index_per_mm: 0.0,
            width_um: WidthSpread {
                median: l / 100.0,
                p10: 1.0,
                p90: 2.0,
            },
        }
    }

    #[test]
    fn the_kinks_come_from_the_median_frame_nearest_the_median_contour() {
        // Counts 0, 2, 2, 3: the lower median of four is 2; of the two frames
        // with two kinks the one of 1500 µm is nearer the median 1505.
        let frames = [
            frame(1500.0, &[30.0, 60.0]),
            frame(1490.0, &[]),
            frame(1510.0, &[30.0, 60.0, 100.0]),
            frame(1530.0, &[31.0, 61.0]),
        ];
        let m = median_morphology(&frames).unwrap();
        assert_eq!(m.contour_um, 1505.0);
        assert_eq!(m.kinks, frames[0].kinks);
        assert_eq!(m.kink_classes, frames[0].kink_classes);
        assert_eq!(m.width_um.median, 15.05);
        assert_eq!(median_morphology(&[]), None);
        // One frame is itself.
        assert_eq!(median_morphology(&frames[2..3]).as_ref(), Some(&frames[2]));
    }
}
