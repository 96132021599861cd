//! The trash of a scene: specks of one to three discs, 45 % of them above
//! the threshold (foreground, kept clear of the fibres and of the isolated
//! fibres' clear zone, so no blob is part speck) and the rest well below it.
//! With `local_contrast` (the hard preset) a speck is above, or below, the
//! threshold both over the local background and in absolute grey levels, so
//! that its verdict does not depend on how the analysis reads the light.

use rand::Rng;

use super::generate::{disc_peak, Gen};
use super::{background_at, illumination, quantise, Role, Speck, APART};
use crate::synth::geom::boxes_near;

impl Gen<'_> {
    /// Scatters the trash of a scene of `n_fibres` fibres.
    pub(super) fn scatter_trash(&mut self, n_fibres: usize) {
        let n = self.rng.gen_range(10..=25 + n_fibres);
        let blur = self.spec.blur_sigma_px;
        let bg = self.layout.background.level;
        let d_min = self.spec.params.d_min_um * self.px_per_um;
        for _ in 0..n {
            let visible = self.rng.gen_bool(0.45);
            let parts = match self.rng.gen_range(0..100) {
                0..=59 => 1,
                60..=84 => 2,
                _ => 3,
            };
            let centre = if self.rng.gen_bool(0.85) {
                self.random_point()
            } else {
                [
                    self.rng.gen_range(0.0..self.layout.width as f64),
                    self.rng.gen_range(0.0..self.layout.height as f64),
                ]
            };
            let big = self.rng.gen_range((0.7f64).ln()..(9.0f64).ln()).exp();
            let mut discs = Vec::new();
            for k in 0..parts {
                let r = if k == 0 {
                    big
                } else {
                    big * self.rng.gen_range(0.4..0.9)
                };
                let r = if visible { r.max(1.2) } else { r };
                let off = if k == 0 { 0.0 } else { big * 0.8 };
                let a = self.rng.gen_range(0.0..std::f64::consts::TAU);
                let c = [centre[0] + off * a.cos(), centre[1] + off * a.sin()];
                let illum = illumination(&self.layout, c);
                let amplitude = if visible {
                    let mut need = ((self.threshold + 25.0) / illum - bg) / disc_peak(r, blur);
                    if self.spec.local_contrast {
                        // Above the threshold both over the local background
                        // and in absolute grey levels: trash either way.
                        let local = background_at(&self.layout, c);
                        let contrast =
                            (self.threshold - bg + 25.0).max(self.threshold + 25.0 - local);
                        need = contrast / illum / disc_peak(r, blur);
                    }
                    self.rng.gen_range(90.0..220.0f64).max(need)
                } else {
                    let mut most = (self.threshold - 20.0) / illum - bg;
                    if self.spec.local_contrast {
                        // Below it both ways: invisible to any reading.
                        let local = background_at(&self.layout, c);
                        let contrast =
                            (self.threshold - bg - 20.0).min(self.threshold - 20.0 - local);
                        most = contrast / illum;
                    }
                    self.rng.gen_range(3.0..most.max(4.0))
                };
                discs.push(Speck {
                    center: quantise(c),
                    radius: r,
                    amplitude,
                    visible,
                });
            }
            if visible {
                // Visible trash keeps clear of fibres, so no blob is part speck.
                let near = discs.iter().any(|d| {
                    self.wides.iter().zip(&self.boxes).any(|(wp, b)| {
                        let bb = [
                            d.center[0] - d.radius,
                            d.center[1] - d.radius,
                            d.center[0] + d.radius,
                            d.center[1] + d.radius,
                        ];
                        boxes_near(bb, *b, APART + 1.0)
                            && wp.edge_distance(d.center, d.radius + APART).is_some()
                    })
                }) || discs.iter().any(|d| {
                    // ... and out of the isolated fibres' clear zone.
                    self.layout.fibres.iter().zip(&self.wides).any(|(f, wp)| {
                        f.role == Role::Isolated
                            && wp
                                .edge_distance(d.center, d.radius + 1.3 * d_min + 2.0)
                                .is_some()
                    })
                });
                if near {
                    continue;
                }
            }
            self.layout.specks.extend(discs);
        }
    }
}
