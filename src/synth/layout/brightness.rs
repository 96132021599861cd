//! The brightness of every fibre along its length, designed around the
//! threshold T the analysis will apply: birefringence makes it depend on the
//! angle to the polarisers, it varies slowly and dims in twisted stretches.
//!
//! By default the centre level is kept at least 22 grey levels above T in
//! absolute terms, wherever the fibre lies. With `local_contrast` (the hard
//! preset) the design is against the local background instead (light ×
//! level + gradient): the centre stands at least `(T − b0) + 22` above it,
//! b0 the background's level, which is what T asks at the centre of the
//! light; faint fibres only `(T − b0) + 4`, so that where the light is low or
//! the gradient negative, and with the noise, a global threshold loses them
//! in places while a local one need not. Dim stretches are set against the
//! same local background, and their recorded level is then the noise-free
//! grey level actually drawn at their dimmest point.

use rand::Rng;

use super::generate::{bar_peak, tangent, window, Gen};
use super::{background_at, illumination, FibreKind};
use crate::geom::dist;
use crate::synth::noise::Wiggle;

/// Grey levels above what the threshold needs at an ordinary fibre's centre.
const MARGIN: f64 = 22.0;
/// The same for a faint fibre: with read noise σ 7 its centre falls below
/// the threshold in places.
const FAINT_MARGIN: f64 = 4.0;
/// Widest fibre (µm, at its widest vertex) that counts as thin when faint
/// fibres are chosen: the thin draw of 16–22 µm with its slow variation.
const THIN_UM: f64 = 22.0 * 1.25;

impl Gen<'_> {
    /// Sets every fibre's amplitude along its centreline.
    pub(super) fn assign_brightness(&mut self) {
        let pol = self.rng.gen_range(0.0..std::f64::consts::PI);
        let blur = self.spec.blur_sigma_px;
        let bg = self.layout.background.level;
        let t = self.threshold;
        let local = self.spec.local_contrast;
        let (p_thin, p_other) = self.faint_odds();
        for i in 0..self.layout.fibres.len() {
            let base = self.rng.gen_range(110.0..220.0);
            let var = Wiggle::new(&mut self.rng, 3, 40.0, 250.0);
            let faint = self.spec.faint_share > 0.0 && {
                let f = &self.layout.fibres[i];
                let widest = f.half_widths.iter().copied().fold(0.0, f64::max);
                let thin = 2.0 * widest / self.px_per_um <= THIN_UM;
                f.kind != FibreKind::Fine && self.rng.gen_bool(if thin { p_thin } else { p_other })
            };
            let margin = if faint { FAINT_MARGIN } else { MARGIN };
            let f = &self.layout.fibres[i];
            let mut cum = vec![0.0; f.points.len()];
            for k in 1..f.points.len() {
                cum[k] = cum[k - 1] + dist(f.points[k - 1], f.points[k]);
            }
            let len = *cum.last().unwrap_or(&0.0);
            let hw_full: Vec<f64> = f.half_widths.clone();
            let mut amp = Vec::with_capacity(f.points.len());
            // Per vertex, with local contrast: (background, light × peak).
            let mut seen = Vec::new();
            for k in 0..f.points.len() {
                let th = tangent(&f.points, k);
                let bire = 0.55 + 0.45 * (2.0 * (th - pol)).sin().powi(2);
                let mut a = base * bire * (1.0 + 0.15 * var.at(cum[k]));
                let illum = illumination(&self.layout, f.points[k]);
                // Away from the tips (whose rounding makes them thin), keep
                // the centre level at least `margin` above what T needs.
                let d_end = cum[k].min(len - cum[k]);
                let hw = if d_end < 3.0 {
                    hw_full[k].max(1.0)
                } else {
                    hw_full[k]
                };
                if local {
                    let peak = bar_peak(hw, blur);
                    let b = background_at(&self.layout, f.points[k]);
                    let floor = (t - bg + margin) / illum / peak;
                    // Thin fibres in low light need more than 240 to reach
                    // their contrast; the cap only keeps the centre unsaturated.
                    let cap = 240f64.max((235.0 - b) / (illum * peak));
                    a = a.max(floor).min(cap);
                    for d in &f.dim {
                        let g = window(cum[k], d.from, d.to);
                        if g > 0.0 {
                            let target = ((d.level - bg) / illum / peak).max(0.0);
                            a = a.min(a * (1.0 - g) + target * g);
                        }
                    }
                    seen.push((b, illum * peak));
                } else {
                    let floor = ((t + margin) / illum - bg) / bar_peak(hw, blur);
                    a = a.max(floor).min(240.0);
                    for d in &f.dim {
                        let g = window(cum[k], d.from, d.to);
                        if g > 0.0 {
                            let target = ((d.level / illum - bg) / bar_peak(hw, blur)).max(0.0);
                            a = a.min(a * (1.0 - g) + target * g);
                        }
                    }
                }
                amp.push(a);
            }
            if local {
                // The level drawn at each dim stretch's dimmest point.
                let levels: Vec<Option<f64>> = f
                    .dim
                    .iter()
                    .map(|d| {
                        (0..amp.len())
                            .filter(|&k| window(cum[k], d.from, d.to) >= 1.0)
                            .map(|k| seen[k].0 + seen[k].1 * amp[k])
                            .min_by(f64::total_cmp)
                    })
                    .collect();
                for (d, l) in self.layout.fibres[i].dim.iter_mut().zip(levels) {
                    if let Some(l) = l {
                        d.level = l;
                    }
                }
            }
            self.layout.fibres[i].amplitude = amp;
        }
    }

    /// Chances that a thin fibre and any other is made faint: thin ones
    /// twice the share, the others what makes the whole `faint_share`.
    fn faint_odds(&self) -> (f64, f64) {
        let share = self.spec.faint_share.clamp(0.0, 1.0);
        let thin = self.spec.thin_share.clamp(0.0, 1.0);
        let p_thin = (2.0 * share).min(1.0);
        let p_other = if thin < 1.0 {
            ((share - thin * p_thin) / (1.0 - thin)).clamp(0.0, 1.0)
        } else {
            p_thin
        };
        (p_thin, p_other)
    }
}
