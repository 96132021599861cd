//! The generator of random layouts: [`generate`] places the ring, the
//! fibres (at random and in the deliberate hard cases: crossings, entangled
//! pairs, fibres closer than d_min, fibres touching the ring, isolated
//! fibres), the fines and the trash; the trash is scattered in `trash.rs`,
//! each fibre's brightness is designed around the threshold in
//! `brightness.rs`, and the near-touching pairs of the hard preset are laid
//! in `near_touching.rs`, all on this generator's state. One concept in one file: every placement draws
//! from the one seeded random stream in a fixed order (that order is what
//! makes a seed reproduce its scene byte for byte), and each hard case
//! places its fibres against those already placed, so the steps share the
//! stream and the growing layout rather than standing apart.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{
    quantise, Background, DimSpan, DrawnKink, FibreKind, FibreShape, Layout, RingShape, Role,
    APART, TOUCH,
};
use crate::analysis::params::Threshold;
use crate::geom::dist;
use crate::synth::geom::{boxes_near, WidePolyline};
use crate::synth::noise::Wiggle;
use crate::synth::spec::SceneSpec;

/// Error function (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
pub(crate) fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-x * x).exp();
    if x >= 0.0 {
        y
    } else {
        -y
    }
}

/// Fraction of a bar's full signal left at its centre after the optics blur.
pub(crate) fn bar_peak(half_width: f64, blur: f64) -> f64 {
    if blur <= 0.0 {
        return 1.0;
    }
    erf(half_width / (blur * std::f64::consts::SQRT_2)).max(0.05)
}

/// Fraction of a disc's full signal left at its centre after the blur.
pub(crate) fn disc_peak(radius: f64, blur: f64) -> f64 {
    if blur <= 0.0 {
        return 1.0;
    }
    (1.0 - (-radius * radius / (2.0 * blur * blur)).exp()).max(0.02)
}

/// The threshold the renderer designs its contrasts around.
pub(crate) fn design_threshold(spec: &SceneSpec) -> f64 {
    match spec.params.threshold {
        Threshold::Fixed(t) => t as f64,
        Threshold::Auto | Threshold::Triangle => 60.0,
    }
}

/// The generator's state: the one random stream and the growing layout,
/// with the placed fibres' outlines for the gap checks.
pub(super) struct Gen<'a> {
    pub(super) spec: &'a SceneSpec,
    pub(super) rng: ChaCha8Rng,
    pub(super) px_per_um: f64,
    pub(super) layout: Layout,
    pub(super) wides: Vec<WidePolyline>,
    pub(super) boxes: Vec<[f64; 4]>,
    pub(super) threshold: f64,
    /// Fibres that already stand in a near-touching pair: no other partner
    /// is laid against them, so the pair stays the case it was made for.
    pub(super) taken: Vec<usize>,
}

/// Generates the random scene of `spec` for `seed`.
pub fn generate(spec: &SceneSpec, seed: u64) -> Layout {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (spec.width.max(16), spec.height.max(16));
    let px_per_um = 1.0 / spec.um_per_px;
    let ring = spec.ring.then(|| {
        let inner = spec.ring_inner_diameter_um / 2.0 * px_per_um;
        let width_um = rng.gen_range(2200.0..3500.0);
        let n_wobble = 3;
        RingShape {
            center: quantise([
                (w as f64 - 1.0) / 2.0 + rng.gen_range(-0.02..0.02) * w as f64,
                (h as f64 - 1.0) / 2.0 + rng.gen_range(-0.02..0.02) * h as f64,
            ]),
            inner_radius: inner,
            outer_radius: inner + width_um * px_per_um,
            wobble: (0..n_wobble)
                .map(|_| {
                    (
                        rng.gen_range(0.1..0.5),
                        rng.gen_range(2..10),
                        rng.gen_range(0.0..std::f64::consts::TAU),
                    )
                })
                .collect(),
        }
    });
    let background = Background {
        level: rng.gen_range(10.0..18.0),
        vignetting: rng.gen_range(0.12..0.25),
        center: [
            (w as f64 - 1.0) / 2.0 + rng.gen_range(-0.05..0.05) * w as f64,
            (h as f64 - 1.0) / 2.0 + rng.gen_range(-0.05..0.05) * h as f64,
        ],
        unevenness: rng.gen_range(1.0..4.0),
        gradient: [0.0, 0.0],
    };
    let texture_seed = rng.gen();
    let mut background = background;
    if let Some(v) = spec.vignetting {
        background.vignetting = v;
    }
    if spec.background_gradient > 0.0 {
        // ±amplitude at the frame's farthest points along a random direction.
        let a: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let (s, c) = a.sin_cos();
        let reach = (w as f64 - 1.0) / 2.0 * c.abs() + (h as f64 - 1.0) / 2.0 * s.abs();
        let k = spec.background_gradient / reach.max(1.0);
        background.gradient = [k * c, k * s];
    }
    let mut g = Gen {
        spec,
        rng,
        px_per_um,
        layout: Layout {
            width: w,
            height: h,
            ring,
            fibres: Vec::new(),
            specks: Vec::new(),
            background,
            texture_seed,
            near_touching: Vec::new(),
        },
        wides: Vec::new(),
        boxes: Vec::new(),
        threshold: design_threshold(spec),
        taken: Vec::new(),
    };
    g.populate();
    g.layout
}

impl Gen<'_> {
    fn populate(&mut self) {
        let (lo, hi) = (
            self.spec.fibres_min.min(self.spec.fibres_max),
            self.spec.fibres_max.max(self.spec.fibres_min),
        );
        let n = self.rng.gen_range(lo..=hi) as usize;
        let mut left = n;
        let hard = self.spec.hard_cases;
        // The deliberate cases first, each a share of the budget.
        fn take(k: usize, left: &mut usize) -> usize {
            let k = k.min(*left);
            *left -= k;
            k
        }
        let (n_iso, n_ring, n_pair, n_cross, n_near) = if hard {
            let f = n as f64;
            let n_iso = take(1 + (f / 20.0) as usize, &mut left);
            let n_ring = take(1 + (f / 25.0) as usize, &mut left);
            let n_pair = take((f / 12.0).round() as usize, &mut left);
            let n_cross = take((f / 12.0).round() as usize, &mut left);
            let n_near = take((f / 10.0).round() as usize, &mut left);
            (n_iso, n_ring, n_pair, n_cross, n_near)
        } else {
            (0, 0, 0, 0, 0)
        };
        let n_touch = if self.spec.near_touching_share > 0.0 {
            take(
                ((n as f64 * self.spec.near_touching_share).round() as usize).max(1),
                &mut left,
            )
        } else {
            0
        };
        // Partners count as fibres of the scene: a pair is one random fibre
        // plus its partner.
        for _ in 0..left {
            let kind = self.random_kind();
            self.place_random(kind, Role::Random);
        }
        for _ in 0..n_touch {
            self.place_near_touching();
        }
        for _ in 0..n_pair {
            self.place_partner(Role::Entangled);
        }
        for _ in 0..n_cross {
            self.place_partner(Role::Crossing);
        }
        for _ in 0..n_near {
            self.place_partner(Role::NearPair);
        }
        for _ in 0..n_ring {
            self.place_edge_toucher();
        }
        if self.spec.fines {
            let n_fines = (n as f64 * self.rng.gen_range(0.15..0.4)).round() as usize;
            for _ in 0..n_fines {
                self.place_random(FibreKind::Fine, Role::Fine);
            }
        }
        for _ in 0..n_iso {
            self.place_isolated();
        }
        if self.spec.trash {
            self.scatter_trash(n);
        }
        self.assign_brightness();
    }

    pub(super) fn random_kind(&mut self) -> FibreKind {
        if self.spec.morphology_set {
            return match self.rng.gen_range(0..100) {
                0..=24 => FibreKind::Straight,
                25..=44 => FibreKind::Curved,
                45..=69 => FibreKind::Curly,
                _ => FibreKind::Kinked,
            };
        }
        match self.rng.gen_range(0..100) {
            0..=34 => FibreKind::Straight,
            35..=69 => FibreKind::Curved,
            70..=81 => FibreKind::Curly,
            _ => FibreKind::Kinked,
        }
    }

    fn random_length_um(&mut self, kind: FibreKind) -> f64 {
        if kind == FibreKind::Fine {
            return self.rng.gen_range(150.0..900.0);
        }
        // Mostly within L_min..L_max, a few longer (single too_long fibres).
        if self.rng.gen_bool(0.05) {
            self.rng.gen_range(4200.0..4800.0)
        } else {
            // Skewed towards shorter fibres, as in pulp.
            let u: f64 = self.rng.gen();
            1050.0 + (3900.0 - 1050.0) * u.powf(1.6)
        }
    }

    /// A centreline from the origin, direction +x, with its half-widths and
    /// dim stretches; `None` if it folds back onto itself.
    fn make_curve(&mut self, kind: FibreKind, length_um: f64) -> Option<FibreShape> {
        let k = self.px_per_um;
        let len = length_um * k;
        let r = &mut self.rng;
        let (c0, amp, wl) = match kind {
            FibreKind::Straight => (
                r.gen_range(-1.0..1.0) / 4000.0,
                1.0 / 3000.0,
                (150.0, 600.0),
            ),
            FibreKind::Curved | FibreKind::Fine => {
                (r.gen_range(-1.0..1.0) / 600.0, 1.0 / 450.0, (100.0, 500.0))
            }
            FibreKind::Curly => (r.gen_range(-1.0..1.0) / 200.0, 1.0 / 110.0, (50.0, 220.0)),
            FibreKind::Kinked => (
                r.gen_range(-1.0..1.0) / 2500.0,
                1.0 / 1500.0,
                (150.0, 600.0),
            ),
        };
        // Wavelengths are physical: scale them with the pixel size.
        let wig = Wiggle::new(r, 3, wl.0 * 11.0 * k, wl.1 * 11.0 * k);
        let scale = 11.0 * k;
        let mut kinks = Vec::new();
        if kind == FibreKind::Kinked && self.spec.morphology_set {
            kinks = morphology_kinks(r, len, k);
        } else if kind == FibreKind::Kinked {
            for _ in 0..r.gen_range(1..=2) {
                let at = r.gen_range(0.15..0.85) * len;
                let angle =
                    r.gen_range(25f64..75.0).to_radians() * if r.gen() { 1.0 } else { -1.0 };
                let spread = r.gen_range(1.5..4.0);
                kinks.push((at, angle, spread));
            }
        }
        let curvature = |s: f64| -> f64 {
            let mut kappa = (c0 + amp * wig.at(s)) / scale;
            for &(at, angle, spread) in &kinks {
                let z = (s - at) / spread;
                kappa += angle * (-0.5 * z * z).exp() / (spread * (std::f64::consts::TAU).sqrt());
            }
            kappa
        };
        let n = len.ceil() as usize;
        let mut pts = Vec::with_capacity(n + 1);
        let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
        pts.push([0.0, 0.0]);
        let sub = 4;
        for i in 0..n {
            let step = if i + 1 == n { len - i as f64 } else { 1.0 };
            let ds = step / sub as f64;
            for j in 0..sub {
                let s = i as f64 + (j as f64 + 0.5) * ds;
                th += curvature(s) * ds;
                x += th.cos() * ds;
                y += th.sin() * ds;
            }
            pts.push([x, y]);
        }
        // Width: a base value with a slow variation, rounded at the tips.
        let w_um: f64 = if kind == FibreKind::Fine {
            (24.0 + 6.0 * normal(r)).clamp(14.0, 45.0)
        } else if let Some(w) = self.spec.draw_width(r) {
            w
        } else {
            (35.0 + 9.0 * normal(r)).clamp(16.0, 70.0)
        };
        let w_um = if kind != FibreKind::Fine
            && self.spec.thin_share > 0.0
            && r.gen_bool(self.spec.thin_share)
        {
            r.gen_range(16.0..22.0)
        } else {
            w_um
        };
        let wvar = Wiggle::new(r, 3, 60.0 * 11.0 * k, 300.0 * 11.0 * k);
        let mut cum = vec![0.0; pts.len()];
        for i in 1..pts.len() {
            cum[i] = cum[i - 1] + dist(pts[i - 1], pts[i]);
        }
        let hw0 = w_um / 2.0 * k;
        let (hw_lo, hw_hi) = self.spec.half_width_clamp_um();
        let mut hws: Vec<f64> = cum
            .iter()
            .map(|&s| (hw0 * (1.0 + 0.12 * wvar.at(s))).clamp(hw_lo * k, hw_hi * k))
            .collect();
        // Dim twisted stretches: narrower and darker.
        let mut dim = Vec::new();
        if r.gen_bool(0.3) {
            let span = r.gen_range(6.0..25.0) * 11.0 * k;
            let at_tip = r.gen_bool(0.6);
            let centre = if at_tip {
                let d = r.gen_range(span / 2.0 + 2.0..(0.12 * len).max(span / 2.0 + 3.0));
                if r.gen() {
                    d
                } else {
                    len - d
                }
            } else {
                r.gen_range(0.15..0.85) * len
            };
            // Near the tips a twist may cut deep; inside the fibre it dims
            // down to the threshold but not below, or short fibres would
            // often fall into two pieces of trash, far more often than the
            // paper's 0.3 % of fibres missed (noise still cuts a few).
            let delta = if at_tip {
                r.gen_range(-20.0..30.0)
            } else {
                r.gen_range(0.0..30.0)
            };
            let narrow = r.gen_range(0.55..0.85);
            let (from, to) = (centre - span / 2.0, centre + span / 2.0);
            for (i, &s) in cum.iter().enumerate() {
                let g = window(s, from, to);
                hws[i] *= 1.0 - (1.0 - narrow) * g;
            }
            dim.push(DimSpan {
                from: from.max(0.0),
                to: to.min(len),
                level: self.threshold + delta,
            });
        }
        for (i, &s) in cum.iter().enumerate() {
            hws[i] = super::round_tip(hws[i], s.min(len - s));
        }
        // Reject shapes that come back onto themselves (loops are a different
        // kind of object: the oracle would have to call them overlapping).
        if matches!(
            kind,
            FibreKind::Curly | FibreKind::Kinked | FibreKind::Curved
        ) {
            for i in 0..pts.len() {
                for j in (i + 1)..pts.len() {
                    let sep = cum[j] - cum[i];
                    let reach = hws[i] + hws[j] + APART + 2.0;
                    if sep > 2.0 * reach + 8.0 && dist(pts[i], pts[j]) < reach {
                        return None;
                    }
                }
            }
        }
        Some(FibreShape {
            kind,
            role: Role::Random,
            points: pts,
            half_widths: hws,
            amplitude: Vec::new(),
            dim,
            kinks: kinks
                .iter()
                .map(|&(at, angle, spread)| DrawnKink { at, angle, spread })
                .collect(),
        })
    }

    /// A curve of `kind`, retried until it does not fold onto itself.
    pub(super) fn curve(&mut self, kind: FibreKind, length_um: Option<f64>) -> FibreShape {
        for _ in 0..50 {
            let l = length_um.unwrap_or_else(|| self.random_length_um(kind));
            if let Some(c) = self.make_curve(kind, l) {
                return c;
            }
        }
        let l = length_um.unwrap_or(1500.0);
        self.make_curve(FibreKind::Straight, l)
            .expect("straight fibres never fold")
    }

    /// A random point of the region where fibres lie.
    pub(super) fn random_point(&mut self) -> [f64; 2] {
        let (w, h) = (self.layout.width as f64, self.layout.height as f64);
        for _ in 0..1000 {
            let p = [self.rng.gen_range(0.0..w), self.rng.gen_range(0.0..h)];
            match &self.layout.ring {
                Some(r) if r.inside_by(p) < 20.0 => continue,
                _ => return p,
            }
        }
        [w / 2.0, h / 2.0]
    }

    /// Smallest gap from the shape's edge to the region's edge (ring's inner
    /// border, or the frame less the border margin without a ring).
    pub(super) fn roi_gap(&self, wp: &WidePolyline) -> f64 {
        let (w, h) = (self.layout.width as f64, self.layout.height as f64);
        let margin = if self.layout.ring.is_some() {
            0.0
        } else {
            (self.spec.params.border_margin_um * self.px_per_um).ceil()
        };
        let mut g = f64::INFINITY;
        for (p, hw) in wp.points().iter().zip(wp.half_widths()) {
            let frame = p[0].min(p[1]).min(w - 1.0 - p[0]).min(h - 1.0 - p[1]) - hw - margin;
            g = g.min(frame);
            if let Some(r) = &self.layout.ring {
                g = g.min(r.inside_by(*p) - hw);
            }
        }
        g
    }

    /// Gap between a candidate and placed fibre `j`, if below `cap`.
    pub(super) fn gap(&self, wp: &WidePolyline, bbox: [f64; 4], j: usize, cap: f64) -> Option<f64> {
        if !boxes_near(bbox, self.boxes[j], cap) {
            return None;
        }
        let other = &self.wides[j];
        let mut best: Option<f64> = None;
        for (p, hw) in wp.points().iter().zip(wp.half_widths()) {
            if let Some(e) = other.edge_distance(*p, cap + hw) {
                let g = e - hw;
                if best.is_none_or(|b| g < b) {
                    best = Some(g);
                }
            }
        }
        best
    }

    /// Whether the candidate keeps out of the ambiguous band of gaps with
    /// every placed fibre except `partner`, and off the fibres of
    /// near-touching pairs altogether (crossing them would spoil the case).
    pub(super) fn clear_of_others(&self, wp: &WidePolyline, partner: Option<usize>) -> bool {
        let bbox = wp.bbox();
        (0..self.wides.len()).all(|j| {
            Some(j) == partner
                || match self.gap(wp, bbox, j, APART) {
                    Some(g) => (g <= TOUCH && !self.taken.contains(&j)) || g >= APART,
                    None => true,
                }
        })
    }

    pub(super) fn push(&mut self, mut f: FibreShape, role: Role) {
        f.role = role;
        for p in &mut f.points {
            *p = quantise(*p);
        }
        let wp = f.wide();
        self.boxes.push(wp.bbox());
        self.wides.push(wp);
        self.layout.fibres.push(f);
    }

    pub(super) fn place_random(&mut self, kind: FibreKind, role: Role) {
        let curve = self.curve(kind, None);
        for _ in 0..200 {
            let at = self.random_point();
            let dir = self.rng.gen_range(0.0..std::f64::consts::TAU);
            let mid = curve.points.len() / 2;
            let f = pose(&curve, mid, at, dir);
            let wp = f.wide();
            if self.roi_gap(&wp) >= APART && self.clear_of_others(&wp, None) {
                self.push(f, role);
                return;
            }
        }
    }

    /// A partner for a random placed fibre: crossing it, entangled with it, or
    /// parallel to it closer than d_min.
    fn place_partner(&mut self, role: Role) {
        let candidates: Vec<usize> = (0..self.layout.fibres.len())
            .filter(|&i| {
                self.layout.fibres[i].role == Role::Random
                    && self.layout.fibres[i].kind != FibreKind::Curly
                    && !self.taken.contains(&i)
            })
            .collect();
        if candidates.is_empty() {
            let kind = self.random_kind();
            return self.place_random(kind, Role::Random);
        }
        let d_min = self.spec.params.d_min_um * self.px_per_um;
        for _ in 0..100 {
            let a = candidates[self.rng.gen_range(0..candidates.len())];
            let base = self.layout.fibres[a].clone();
            let na = base.points.len();
            let ia = self
                .rng
                .gen_range(na * 3 / 10..(na * 7 / 10).max(na * 3 / 10 + 1));
            let ta = tangent(&base.points, ia);
            let f = match role {
                Role::Crossing => {
                    let kind = if self.rng.gen() {
                        FibreKind::Straight
                    } else {
                        FibreKind::Curved
                    };
                    let c = self.curve(kind, None);
                    let ib = self
                        .rng
                        .gen_range(c.points.len() / 4..c.points.len() * 3 / 4 + 1);
                    let turn = self.rng.gen_range(25f64..90.0).to_radians()
                        * if self.rng.gen() { 1.0 } else { -1.0 };
                    pose(&c, ib, base.points[ia], ta + turn)
                }
                Role::Entangled => self.entangled_with(&base),
                Role::NearPair => {
                    let c = self.curve(FibreKind::Straight, None);
                    let ib = c.points.len() / 2;
                    let normal = ta + std::f64::consts::FRAC_PI_2;
                    let hw_a = base.half_widths[ia];
                    let hw_b = c.half_widths[ib];
                    let gap = self
                        .rng
                        .gen_range(APART + 2.0..(0.9 * d_min).max(APART + 3.0));
                    let off = (hw_a + hw_b + gap) * if self.rng.gen() { 1.0 } else { -1.0 };
                    let at = [
                        base.points[ia][0] + off * normal.cos(),
                        base.points[ia][1] + off * normal.sin(),
                    ];
                    let tilt = self.rng.gen_range(-6f64..6.0).to_radians();
                    pose(&c, ib, at, ta + tilt)
                }
                _ => unreachable!("not a partner role"),
            };
            let wp = f.wide();
            if self.roi_gap(&wp) < APART || !self.clear_of_others(&wp, Some(a)) {
                continue;
            }
            let g = self.gap(&wp, wp.bbox(), a, d_min.max(APART) + 10.0);
            let ok = match (role, g) {
                (Role::Crossing | Role::Entangled, Some(g)) => g <= TOUCH,
                (Role::NearPair, Some(g)) => g >= APART && g < d_min,
                _ => false,
            };
            if ok {
                self.push(f, role);
                return;
            }
        }
    }

    /// A fibre lying along `base` and touching it: either side by side
    /// (edges overlapping by 1–1.5 px, so the pair is about twice as wide as
    /// one fibre), or twisted round it, crossing it again and again with open
    /// eyes between the crossings. Pairs lying exactly on top of each other
    /// along their whole length are not drawn: no image shows them.
    fn entangled_with(&mut self, base: &FibreShape) -> FibreShape {
        let n = base.points.len();
        let r = &mut self.rng;
        let s0 = r.gen_range(0..n / 3 + 1);
        let s1 = r.gen_range((2 * n / 3).min(n - 1)..n);
        let w_um = match self.spec.draw_width(r) {
            Some(w) => w,
            None => (35.0 + 9.0 * normal(r)).clamp(16.0, 70.0),
        };
        let hw_b = w_um / 2.0 * self.px_per_um;
        let side = if r.gen() { 1.0 } else { -1.0 };
        let twisted = r.gen_bool(0.5);
        let overlap = r.gen_range(1.0..1.5);
        let amp = r.gen_range(1.3..2.2);
        let period = r.gen_range(60.0..200.0) * 11.0 * self.px_per_um;
        let phase = r.gen_range(0.0..std::f64::consts::TAU);
        let mut pts = Vec::new();
        let mut hws = Vec::new();
        for i in s0..=s1 {
            let t = tangent(&base.points, i) + std::f64::consts::FRAC_PI_2;
            let sum = base.half_widths[i].max(0.5 * hw_b) + hw_b;
            let o = if twisted {
                amp * sum * (std::f64::consts::TAU * i as f64 / period + phase).sin()
            } else {
                side * (sum - overlap).max(0.0)
            };
            pts.push([
                base.points[i][0] + o * t.cos(),
                base.points[i][1] + o * t.sin(),
            ]);
            hws.push(hw_b);
        }
        // A free tail leaving at a small angle.
        let extra = r.gen_range(0.0..0.4) * pts.len() as f64;
        let last = pts.len() - 1;
        let dir = tangent(&pts, last) + r.gen_range(-8f64..8.0).to_radians();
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
            kind: FibreKind::Curved,
            role: Role::Entangled,
            points: pts,
            half_widths: hws,
            amplitude: Vec::new(),
            dim: Vec::new(),
            kinks: Vec::new(),
        }
    }

    /// A fibre lying across the ring's inner border (or, without a ring, the
    /// image border): part of the ring, not an object.
    fn place_edge_toucher(&mut self) {
        let (w, h) = (self.layout.width as f64, self.layout.height as f64);
        for _ in 0..200 {
            let kind = self.random_kind();
            let c = self.curve(kind, None);
            let n = c.points.len();
            let i = self.rng.gen_range(n / 10..(n * 3 / 10).max(n / 10 + 1));
            let (at, inward) = match &self.layout.ring {
                Some(r) => {
                    let a = self.rng.gen_range(0.0..std::f64::consts::TAU);
                    let p = [r.center[0] + a.cos(), r.center[1] + a.sin()];
                    let rad = r.inner_radius_towards(p);
                    (
                        [r.center[0] + rad * a.cos(), r.center[1] + rad * a.sin()],
                        a + std::f64::consts::PI,
                    )
                }
                None => match self.rng.gen_range(0..4) {
                    0 => ([0.0, self.rng.gen_range(0.2..0.8) * h], 0.0),
                    1 => (
                        [w - 1.0, self.rng.gen_range(0.2..0.8) * h],
                        std::f64::consts::PI,
                    ),
                    2 => (
                        [self.rng.gen_range(0.2..0.8) * w, 0.0],
                        std::f64::consts::FRAC_PI_2,
                    ),
                    _ => (
                        [self.rng.gen_range(0.2..0.8) * w, h - 1.0],
                        -std::f64::consts::FRAC_PI_2,
                    ),
                },
            };
            let dir = inward + self.rng.gen_range(-1.0..1.0);
            let f = pose(&c, i, at, dir);
            let wp = f.wide();
            let inside_frame = f
                .points
                .iter()
                .all(|p| p[0] >= 2.0 && p[1] >= 2.0 && p[0] <= w - 3.0 && p[1] <= h - 3.0);
            if (self.layout.ring.is_some() && !inside_frame) || self.roi_gap(&wp) > TOUCH {
                continue;
            }
            if self.clear_of_others(&wp, None) {
                let role = if self.layout.ring.is_some() {
                    Role::RingTouch
                } else {
                    Role::BorderTouch
                };
                self.push(f, role);
                return;
            }
        }
    }

    /// A straight fibre with nothing closer than 1.3·d_min.
    fn place_isolated(&mut self) {
        let d_min = self.spec.params.d_min_um * self.px_per_um;
        let want = 1.3 * d_min + 2.0;
        for _ in 0..300 {
            let l = self.rng.gen_range(1800.0..3600.0);
            let c = self.curve(FibreKind::Straight, Some(l));
            let at = self.random_point();
            let dir = self.rng.gen_range(0.0..std::f64::consts::TAU);
            let f = pose(&c, c.points.len() / 2, at, dir);
            let wp = f.wide();
            if self.roi_gap(&wp) < want {
                continue;
            }
            let bbox = wp.bbox();
            if (0..self.wides.len()).all(|j| self.gap(&wp, bbox, j, want).is_none()) {
                self.push(f, Role::Isolated);
                return;
            }
        }
    }
}

/// The kinks of a kinked fibre of the morphology set, `len` px long at
/// `px_per_um`: one to three, each turning by 10–120° either way with a
/// sharpness σ of 0.5–3 px, at least 0.6 mm apart and 0.4 mm (or a tenth
/// of the length) from the tips, as `(at px, angle rad, σ px)`.
fn morphology_kinks<R: Rng>(r: &mut R, len: f64, px_per_um: f64) -> Vec<(f64, f64, f64)> {
    let margin = (400.0 * px_per_um).max(0.1 * len);
    let apart = 600.0 * px_per_um;
    let mut kinks: Vec<(f64, f64, f64)> = Vec::new();
    if len <= 2.0 * margin {
        return kinks;
    }
    for _ in 0..r.gen_range(1..=3) {
        let at = r.gen_range(margin..len - margin);
        let angle = r.gen_range(10f64..120.0).to_radians() * if r.gen() { 1.0 } else { -1.0 };
        let spread = r.gen_range(0.5..3.0);
        if kinks.iter().all(|k| (k.0 - at).abs() >= apart) {
            kinks.push((at, angle, spread));
        }
    }
    kinks
}

/// Raised-cosine window: 1 on the middle half of `from..to`, falling to 0 at its ends.
pub(super) fn window(s: f64, from: f64, to: f64) -> f64 {
    if s <= from || s >= to {
        return 0.0;
    }
    let q = (to - from) / 4.0;
    if s < from + q {
        0.5 - 0.5 * (std::f64::consts::PI * (s - from) / q).cos()
    } else if s > to - q {
        0.5 - 0.5 * (std::f64::consts::PI * (to - s) / q).cos()
    } else {
        1.0
    }
}

/// Direction (radians) of the centreline at vertex `i`.
pub(super) fn tangent(pts: &[[f64; 2]], i: usize) -> f64 {
    let a = pts[i.saturating_sub(2)];
    let b = pts[(i + 2).min(pts.len() - 1)];
    (b[1] - a[1]).atan2(b[0] - a[0])
}

/// The shape moved so that vertex `anchor` sits at `at` with its tangent
/// pointing along `dir` (radians).
pub(super) fn pose(f: &FibreShape, anchor: usize, at: [f64; 2], dir: f64) -> FibreShape {
    let cur = tangent(&f.points, anchor);
    let rot = dir - cur;
    let (s, c) = rot.sin_cos();
    let o = f.points[anchor];
    let mut g = f.clone();
    for p in &mut g.points {
        let (x, y) = (p[0] - o[0], p[1] - o[1]);
        *p = [at[0] + c * x - s * y, at[1] + s * x + c * y];
    }
    g
}

pub(super) fn normal<R: Rng>(r: &mut R) -> f64 {
    use rand_distr::Distribution;
    rand_distr::StandardNormal.sample(r)
}
