//! The frame's own single fibre (beyond the paper): the width its single
//! fibres have and the blur its optics add, measured on the objects of the
//! frame whose skeleton has no branch point, which the width rules then
//! judge every object against (`frame_widths.rs`).
//!
//! Fixed limits in µm hold only for the fibres they were chosen on: hair
//! (90–110 µm) is "too wide" for a limit written for paper fibres (16–70
//! µm), and a pair of thin fibres under a blur of σ 1.3 px measures barely
//! wider than one. The frame's single fibres say what one fibre looks like
//! here.
//!
//! The reference width is the main mode of the objects' median
//! half-maximum widths (weighted by their length, on a log scale, so that
//! the objects of two fibres side by side, twice as wide, and the odd wide
//! one do not pull it), then the weighted median of the objects within a
//! fifth of it. The blur is the median of the objects' own blur (each the
//! median over profiles across it, `blur.rs`). Where fewer than
//! `reference_min_fibres` objects give either, the configured value is
//! used, and the result says so.

use crate::contract::{ReferenceSource, WidthReference};

/// What one object with no branch point gives the frame's reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleFibre {
    /// Its median half-maximum width (px).
    pub width_px: f64,
    /// Its length along the centreline (px): its weight.
    pub length_px: f64,
    /// The median blur σ (px) of the profiles across it, when enough of
    /// them had clean edges.
    pub blur_px: Option<f64>,
}

/// The frame's reference, in pixels, as the width rules use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameReference {
    /// The single fibre's half-maximum width (px).
    pub width_px: f64,
    /// How many objects it came from (0: configured).
    pub width_fibres: u32,
    /// Whether it was measured on the frame.
    pub width_measured: bool,
    /// What it was measured on.
    pub width_source: ReferenceSource,
    /// σ of the blur (px).
    pub blur_px: f64,
    /// How many objects it came from.
    pub blur_fibres: u32,
    /// Whether it was measured on the frame.
    pub blur_measured: bool,
}

impl FrameReference {
    /// The result's record of it, in µm at `um_per_px`.
    pub fn to_contract(&self, um_per_px: f64) -> WidthReference {
        WidthReference {
            reference_width_um: self.width_px * um_per_px,
            reference_fibres: self.width_fibres,
            reference_measured: self.width_measured,
            reference_source: Some(self.width_source),
            blur_px: self.blur_px,
            blur_fibres: self.blur_fibres,
            blur_measured: self.blur_measured,
        }
    }
}

/// How far (ln of width) the kernel of the mode reaches: about 12 %.
const MODE_BANDWIDTH: f64 = 0.12;
/// Objects within this factor of the mode make the reference.
const MODE_SPREAD: f64 = 1.2;

/// The reference of a frame whose objects with no branch point are
/// `fibres`: measured where at least `min_fibres` give it, else the
/// configured `width_px` and `blur_px`.
///
/// ```
/// use fibregrasp::analysis::reference_width::{estimate, SingleFibre};
/// let one = |w: f64| SingleFibre { width_px: w, length_px: 200.0, blur_px: Some(1.1) };
/// // Six single fibres about 13 px wide and two pairs side by side.
/// let frame = [one(12.5), one(13.0), one(13.4), one(12.8), one(26.0), one(13.1), one(25.0), one(12.9)];
/// let r = estimate(&frame, 3, 4.0, 0.9);
/// assert!(r.width_measured && (r.width_px - 12.95).abs() < 0.2, "{r:?}");
/// assert_eq!((r.width_fibres, r.blur_px, r.blur_measured), (6, 1.1, true));
/// // Too few: the configured values.
/// let r = estimate(&frame[..2], 3, 4.0, 0.9);
/// assert_eq!((r.width_px, r.width_measured, r.blur_px, r.blur_measured), (4.0, false, 0.9, false));
/// ```
pub fn estimate(
    fibres: &[SingleFibre],
    min_fibres: u32,
    width_px: f64,
    blur_px: f64,
) -> FrameReference {
    let usable: Vec<&SingleFibre> = fibres
        .iter()
        .filter(|f| f.width_px > 0.0 && f.length_px > 0.0 && f.width_px.is_finite())
        .collect();
    let enough = |n: usize| n >= min_fibres.max(1) as usize;
    let (width, width_fibres) = if enough(usable.len()) {
        let mode = main_mode(&usable);
        let near: Vec<(f64, f64)> = usable
            .iter()
            .filter(|f| f.width_px <= mode * MODE_SPREAD && f.width_px * MODE_SPREAD >= mode)
            .map(|f| (f.width_px, f.length_px))
            .collect();
        (weighted_median(&near), near.len())
    } else {
        (None, 0)
    };
    let blurs: Vec<f64> = usable.iter().filter_map(|f| f.blur_px).collect();
    let blur = enough(blurs.len())
        .then(|| crate::stats::median(&blurs))
        .flatten();
    FrameReference {
        width_px: width.unwrap_or(width_px),
        width_fibres: if width.is_some() {
            width_fibres as u32
        } else {
            0
        },
        width_measured: width.is_some(),
        width_source: if width.is_some() {
            ReferenceSource::SingleFibres
        } else {
            ReferenceSource::Configured
        },
        blur_px: blur.unwrap_or(blur_px),
        blur_fibres: if blur.is_some() {
            blurs.len() as u32
        } else {
            0
        },
        blur_measured: blur.is_some(),
    }
}

/// The width (px) at the highest point of the length-weighted kernel
/// density of the objects' log widths, evaluated at each object's width.
fn main_mode(fibres: &[&SingleFibre]) -> f64 {
    let logs: Vec<(f64, f64)> = fibres
        .iter()
        .map(|f| (f.width_px.ln(), f.length_px))
        .collect();
    let density = |x: f64| -> f64 {
        logs.iter()
            .map(|&(l, w)| {
                let z = (x - l) / MODE_BANDWIDTH;
                w * (-0.5 * z * z).exp()
            })
            .sum()
    };
    logs.iter()
        .map(|&(l, _)| (density(l), l))
        .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)))
        .map_or(0.0, |(_, l)| l.exp())
}

/// The weighted median of `(value, weight)` pairs; `None` if empty.
fn weighted_median(v: &[(f64, f64)]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = s.iter().map(|p| p.1).sum();
    if s.is_empty() || total <= 0.0 {
        return None;
    }
    let mut acc = 0.0;
    for (i, &(x, w)) in s.iter().enumerate() {
        acc += w;
        if acc >= total / 2.0 {
            // Exactly half: between this one and the next.
            if (acc - total / 2.0).abs() < 1e-9 * total && i + 1 < s.len() {
                return Some((x + s[i + 1].0) / 2.0);
            }
            return Some(x);
        }
    }
    s.last().map(|p| p.0)
}
