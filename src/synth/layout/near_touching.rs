//! Near-touching pairs, a hard case of the hard preset: a fibre laid
//! alongside a placed one with an edge-to-edge gap of 0.5–3 px over a
//! stretch, then leaving it. Everywhere else the generator keeps gaps out of
//! the band `TOUCH..APART`, where blur and threshold decide whether two
//! shapes merge; these pairs lie in it on purpose. In truth they are two
//! fibres that do not touch, each too close to the other; in the image they
//! may merge, and an analysis must then at least not call the blob graspable.
//! The base is a fibre that touches no other; the pair is recorded in
//! `Layout::near_touching`, and no fibre placed later crosses either.

use rand::Rng;

use super::generate::{normal, tangent, Gen};
use super::{quantise, FibreKind, FibreShape, Role, APART};
use crate::geom::dist;

/// Smallest edge-to-edge gap of a pair (px).
pub(crate) const NEAR_GAP_MIN: f64 = 0.5;
/// Largest smallest gap of a pair (px); along the stretch the gap varies
/// between the pair's smallest and this.
pub(crate) const NEAR_GAP_MAX: f64 = 3.0;

impl Gen<'_> {
    /// Lays one near-touching pair against a random, straight or gently
    /// curved fibre that stands in no pair yet (or places a random fibre
    /// when there is none). Both fibres are within L_min..L_max, so that the
    /// verdict on each is `too_close`, not `too_short` or `too_long`.
    pub(super) fn place_near_touching(&mut self) {
        let l_min = self.spec.params.l_min_um * self.px_per_um;
        let l_max = self.spec.params.l_max_um * self.px_per_um;
        let candidates: Vec<usize> = (0..self.layout.fibres.len())
            .filter(|&i| {
                let f = &self.layout.fibres[i];
                f.role == Role::Random
                    && matches!(f.kind, FibreKind::Straight | FibreKind::Curved)
                    && !self.taken.contains(&i)
                    && length(&f.points) < 0.95 * l_max
                    && self.touches_none(i)
            })
            .collect();
        if candidates.is_empty() {
            let kind = self.random_kind();
            return self.place_random(kind, Role::Random);
        }
        for _ in 0..100 {
            let a = candidates[self.rng.gen_range(0..candidates.len())];
            let base = self.layout.fibres[a].clone();
            let mut f = self.alongside(&base);
            for p in &mut f.points {
                *p = quantise(*p);
            }
            let l = length(&f.points);
            if l < 1.1 * l_min || l > 0.95 * l_max {
                continue;
            }
            let wp = f.wide();
            if self.roi_gap(&wp) < APART || !self.clear_of_others(&wp, Some(a)) {
                continue;
            }
            let g = self.gap(&wp, wp.bbox(), a, APART + 10.0);
            if g.is_some_and(|g| (NEAR_GAP_MIN..=NEAR_GAP_MAX).contains(&g)) {
                self.push(f, Role::NearTouching);
                let b = self.layout.fibres.len() - 1;
                self.layout.near_touching.push([a, b]);
                self.taken.extend([a, b]);
                return;
            }
        }
    }

    /// Whether placed fibre `i` touches no other (random placement lets
    /// fibres cross): the pair should be two fibres, each on its own.
    fn touches_none(&self, i: usize) -> bool {
        (0..self.wides.len())
            .all(|j| j == i || self.gap(&self.wides[i], self.boxes[i], j, APART).is_none())
    }

    /// A fibre following `base` on one side over at least half its length,
    /// its edge 0.5–3 px from the base's (the gap swinging slowly), with a
    /// free tail turning away from it.
    fn alongside(&mut self, base: &FibreShape) -> FibreShape {
        let n = base.points.len();
        let thin = self.spec.thin_share;
        let r = &mut self.rng;
        let s0 = r.gen_range(0..n / 4 + 1);
        let s1 = r.gen_range((3 * n / 4).min(n - 1)..n);
        let w_um = if thin > 0.0 && r.gen_bool(thin) {
            r.gen_range(16.0..22.0)
        } else {
            (35.0 + 9.0 * normal(r)).clamp(16.0, 70.0)
        };
        let hw_b = w_um / 2.0 * self.px_per_um;
        let side = if r.gen() { 1.0 } else { -1.0 };
        let gap0 = r.gen_range(NEAR_GAP_MIN + 0.05..NEAR_GAP_MAX - 0.05);
        let swing = r.gen_range(0.0..NEAR_GAP_MAX - 0.05 - gap0);
        let period = r.gen_range(80.0..300.0) * 11.0 * self.px_per_um;
        let phase = r.gen_range(0.0..std::f64::consts::TAU);
        let mut pts = Vec::new();
        let mut hws = Vec::new();
        for i in s0..=s1 {
            let t = tangent(&base.points, i) + std::f64::consts::FRAC_PI_2;
            let u = 0.5 + 0.5 * (std::f64::consts::TAU * i as f64 / period + phase).sin();
            let o = side * (base.half_widths[i] + hw_b + gap0 + swing * u);
            pts.push([
                base.points[i][0] + o * t.cos(),
                base.points[i][1] + o * t.sin(),
            ]);
            hws.push(hw_b);
        }
        // The tail turns away from the base, so the gap only grows there.
        let extra = r.gen_range(0.1..0.5) * pts.len() as f64;
        let last = pts.len() - 1;
        let dir = tangent(&pts, last) + side * r.gen_range(4f64..12.0).to_radians();
        for k in 1..=extra as usize {
            pts.push([
                pts[last][0] + k as f64 * dir.cos(),
                pts[last][1] + k as f64 * dir.sin(),
            ]);
            hws.push(hw_b);
        }
        let mut cum = vec![0.0; pts.len()];
        for i in 1..pts.len() {
            cum[i] = cum[i - 1] + dist(pts[i - 1], pts[i]);
        }
        let len = *cum.last().unwrap();
        for (i, &s) in cum.iter().enumerate() {
            hws[i] = super::round_tip(hws[i], s.min(len - s));
        }
        FibreShape {
            kind: base.kind,
            role: Role::NearTouching,
            points: pts,
            half_widths: hws,
            amplitude: Vec::new(),
            dim: Vec::new(),
            kinks: Vec::new(),
        }
    }
}

/// Length of a polyline (px).
fn length(points: &[[f64; 2]]) -> f64 {
    points.windows(2).map(|w| dist(w[0], w[1])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::Status;
    use crate::synth::{generate, render_layout, SceneSpec};

    #[test]
    fn near_touching_pairs_lie_half_a_pixel_to_3_px_apart_as_two_fibres_each_too_close() {
        let spec = SceneSpec {
            width: 1400,
            height: 1100,
            ring: false,
            fibres_min: 12,
            fibres_max: 20,
            ..SceneSpec::hard()
        };
        let mut pairs = 0;
        for seed in 1..=4 {
            let layout = generate(&spec, seed);
            let t = render_layout(&spec, &layout, seed, seed).truth;
            assert_eq!(t.near_touching.len(), layout.near_touching.len());
            for p in &t.near_touching {
                let [a, b] = p.fibres.map(|i| &t.fibres[i as usize]);
                assert!(
                    (NEAR_GAP_MIN - 0.05..=NEAR_GAP_MAX + 0.05).contains(&p.gap_px),
                    "{p:?}"
                );
                assert_eq!(b.role, Role::NearTouching);
                // Apart: two blobs, neither touching anything.
                assert_ne!(a.blob, b.blob, "{p:?}");
                assert!(a.overlaps.is_empty() && b.overlaps.is_empty(), "{p:?}");
                for f in [a, b] {
                    assert!(f.clearance_um < spec.params.d_min_um, "{p:?}");
                    if f.oracle.object {
                        assert_eq!(f.oracle.status, Some(Status::TooClose), "{p:?}");
                    }
                }
                pairs += 1;
            }
        }
        assert!(pairs >= 4, "{pairs}");
        // The default preset draws none, and its truth says nothing of them.
        let t = crate::synth::render(
            &SceneSpec {
                hard_cases: true,
                ..spec_default()
            },
            1,
        )
        .truth;
        assert!(t.near_touching.is_empty());
        assert!(!serde_json::to_string(&t).unwrap().contains("near_touching"));
    }

    fn spec_default() -> SceneSpec {
        SceneSpec {
            width: 1400,
            height: 1100,
            ring: false,
            fibres_min: 12,
            fibres_max: 20,
            ..SceneSpec::default()
        }
    }

    #[test]
    fn a_pair_laid_by_hand_below_the_touching_gap_is_still_two_fibres() {
        // 1 px apart, 3 px wide: below the 1.5 px at which shapes touch.
        let spec = spec_default();
        let mut layout = crate::synth::Layout::empty(&spec);
        for y in [500.0, 504.0] {
            layout.fibres.push(FibreShape::along(
                FibreKind::Straight,
                &[[300.0, y], [500.0, y]],
                3.0,
                150.0,
            ));
        }
        let touching = render_layout(&spec, &layout, 0, 0).truth;
        assert_eq!(touching.fibres[0].blob, touching.fibres[1].blob);
        layout.near_touching.push([0, 1]);
        let t = render_layout(&spec, &layout, 0, 0).truth;
        assert_ne!(t.fibres[0].blob, t.fibres[1].blob);
        assert_eq!(t.near_touching[0].fibres, [0, 1]);
        assert!(
            (t.near_touching[0].gap_px - 1.0).abs() < 0.01,
            "{:?}",
            t.near_touching
        );
        assert_eq!(t.near_touching_gap(1, 0), Some(t.near_touching[0].gap_px));
        assert_eq!(t.fibres[0].oracle.status, Some(Status::TooClose));
        assert_eq!(t.fibres[1].oracle.status, Some(Status::TooClose));
    }
}
