//! The layout of a scene (its types): where the ring, the fibres and the
//! trash are, and how bright and wide each fibre is along its length.
//! Everything is in pixels.
//!
//! A [`Layout`] is pure geometry and brightness, drawn by the rasteriser and
//! judged by the oracle. Its fields are public so that sequences can be made
//! by moving fibres and rendering again ([`Layout::moved`]). The generator
//! that draws a random layout, [`generate`](super::generate), is in
//! `layout/generate.rs`.

use serde::{Deserialize, Serialize};

use super::geom::WidePolyline;
use super::noise::value_noise;
use super::spec::SceneSpec;
use crate::geom::dist;

mod brightness;
pub(super) mod generate;
mod near_touching;
mod trash;

/// The shape family a fibre was drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FibreKind {
    /// Nearly straight.
    Straight,
    /// Gently curved.
    Curved,
    /// Strongly curved, possibly wavy.
    Curly,
    /// Mostly straight with one or two sharp bends.
    Kinked,
    /// A fine: a short fragment below 1 mm.
    Fine,
}

/// Why a fibre is where it is: the deliberate hard cases of the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Placed at random.
    Random,
    /// Laid across another fibre.
    Crossing,
    /// Laid nearly parallel along another fibre, touching it (entangled pair).
    Entangled,
    /// Laid parallel to another fibre, closer than d_min but not touching.
    NearPair,
    /// Laid alongside another fibre with an edge gap of 0.5–3 px over a
    /// stretch: not touching, though blur may merge the two in the image.
    NearTouching,
    /// Laid across the ring's inner border.
    RingTouch,
    /// Laid across the image border (scenes without a ring).
    BorderTouch,
    /// A straight fibre with nothing within d_min.
    Isolated,
    /// A fine, placed at random.
    Fine,
}

/// A stretch of a fibre made dim (a twist seen edge-on), in arc length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DimSpan {
    /// Start, px of arc length from the first vertex.
    pub from: f64,
    /// End, px of arc length.
    pub to: f64,
    /// Designed noise-free grey level on the centreline at the dimmest point
    /// (before inversion for dark polarity); below the threshold the fibre is cut.
    pub level: f64,
}

/// One fibre: a sub-pixel centreline from tip to tip, sampled about every
/// pixel, with a half-width and a brightness at every vertex.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FibreShape {
    /// Shape family.
    pub kind: FibreKind,
    /// Hard case it stands for.
    pub role: Role,
    /// Centreline vertices `[x, y]`, tip to tip.
    pub points: Vec<[f64; 2]>,
    /// Half-width at each vertex (px); goes to 0 at the rounded tips.
    pub half_widths: Vec<f64>,
    /// Signal above the background at full coverage, at each vertex (grey levels).
    pub amplitude: Vec<f64>,
    /// Dim stretches.
    pub dim: Vec<DimSpan>,
    /// The kinks drawn into the centreline, in arc length (none for most).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub kinks: Vec<DrawnKink>,
}

/// A kink drawn into a centreline: a turn whose curvature is a Gaussian
/// bump along the arc, so its position, angle and sharpness are known.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DrawnKink {
    /// Where the turn is centred, px of arc length from the first vertex.
    pub at: f64,
    /// The turn (radians, signed: positive turns from +x towards +y).
    pub angle: f64,
    /// σ of the curvature's bump (px): its sharpness.
    pub spread: f64,
}

/// The half-width `d_end` px from a fibre's nearer tip, where it is `hw`
/// px half-wide further in: a round tip whose apex is the centreline's end.
///
/// The rasteriser draws each vertex as a disc of its half-width (and the
/// segments between as the discs' hulls), so the drawn tip reaches
/// `max(hw(d) − d)` beyond the end: the half-width may be at most the
/// distance to the end, and `min(hw, d)` makes the disc at `d = hw` the
/// tip. (A half-width of `hw·√(u(2−u))`, `u = d/hw`, the profile of a
/// round tip under a swept line, drew discs reaching `0.41·hw` beyond the
/// end: every fibre longer than its truth by 0.41 of its width.)
///
/// ```
/// use fibregrasp::synth::layout::round_tip;
/// assert_eq!(round_tip(6.0, 0.0), 0.0);
/// assert_eq!(round_tip(6.0, 2.5), 2.5);
/// assert_eq!(round_tip(6.0, 40.0), 6.0);
/// ```
pub fn round_tip(hw: f64, d_end: f64) -> f64 {
    hw.min(d_end.max(0.0))
}

impl FibreShape {
    /// A fibre along the polyline `centreline` (resampled about every pixel),
    /// `width` px wide with rounded tips, of uniform brightness `amplitude`
    /// (signal above the background). For hand-made scenes and tests.
    pub fn along(
        kind: FibreKind,
        centreline: &[[f64; 2]],
        width: f64,
        amplitude: f64,
    ) -> FibreShape {
        let mut points = Vec::new();
        for w in centreline.windows(2) {
            let n = dist(w[0], w[1]).ceil().max(1.0) as usize;
            for k in 0..n {
                let t = k as f64 / n as f64;
                points.push(quantise([
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ]));
            }
        }
        if let Some(last) = centreline.last() {
            points.push(quantise(*last));
        }
        let mut cum = vec![0.0; points.len()];
        for i in 1..points.len() {
            cum[i] = cum[i - 1] + dist(points[i - 1], points[i]);
        }
        let len = cum.last().copied().unwrap_or(0.0);
        let hw = width / 2.0;
        let half_widths = cum.iter().map(|&s| round_tip(hw, s.min(len - s))).collect();
        FibreShape {
            kind,
            role: Role::Random,
            amplitude: vec![amplitude; points.len()],
            points,
            half_widths,
            dim: Vec::new(),
            kinks: Vec::new(),
        }
    }

    /// The shape moved rigidly: rotated by `rot_deg` about `about`, then shifted.
    pub fn transformed(&self, dx: f64, dy: f64, rot_deg: f64, about: [f64; 2]) -> FibreShape {
        let mut f = self.clone();
        let (s, c) = rot_deg.to_radians().sin_cos();
        for p in &mut f.points {
            let (x, y) = (p[0] - about[0], p[1] - about[1]);
            *p = quantise([about[0] + c * x - s * y + dx, about[1] + s * x + c * y + dy]);
        }
        f
    }

    fn wide(&self) -> WidePolyline {
        WidePolyline::new(&self.points, &self.half_widths)
    }
}

/// The plastic ring: a bright annulus whose inner border wobbles slightly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RingShape {
    /// Centre `[x, y]` (px).
    pub center: [f64; 2],
    /// Mean radius of the inner border (px).
    pub inner_radius: f64,
    /// Radius of the outer border (px).
    pub outer_radius: f64,
    /// Wobble of the inner border: `(amplitude px, harmonic, phase rad)`.
    pub wobble: Vec<(f64, u32, f64)>,
}

impl RingShape {
    /// Radius of the inner border in the direction of `p`.
    pub fn inner_radius_towards(&self, p: [f64; 2]) -> f64 {
        let a = (p[1] - self.center[1]).atan2(p[0] - self.center[0]);
        self.inner_radius
            + self
                .wobble
                .iter()
                .map(|&(amp, k, ph)| amp * (k as f64 * a + ph).sin())
                .sum::<f64>()
    }

    /// Signed distance from `p` to the inner border, positive inside the well.
    pub fn inside_by(&self, p: [f64; 2]) -> f64 {
        self.inner_radius_towards(p) - dist(p, self.center)
    }
}

/// A disc of trash.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Speck {
    /// Centre `[x, y]` (px).
    pub center: [f64; 2],
    /// Radius (px).
    pub radius: f64,
    /// Signal above the background at full coverage (grey levels).
    pub amplitude: f64,
    /// Whether it is designed to be above the threshold (foreground).
    pub visible: bool,
}

/// Background light: level, vignetting and slow unevenness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Background {
    /// Grey level of the background leak through the crossed polarisers.
    pub level: f64,
    /// Relative fall-off of the illumination at the frame's corners.
    pub vignetting: f64,
    /// Centre of the illumination.
    pub center: [f64; 2],
    /// Amplitude of the slow unevenness (grey levels).
    pub unevenness: f64,
    /// A slow additive gradient (grey levels per px, `[x, y]`), zero at the
    /// frame's centre and added after the illumination: stray light that is
    /// stronger on one side.
    #[serde(default)]
    pub gradient: [f64; 2],
}

/// Everything in one scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// Frame width (px).
    pub width: u32,
    /// Frame height (px).
    pub height: u32,
    /// The ring, if the scene has one.
    pub ring: Option<RingShape>,
    /// The fibres; a fibre's index is its id in the ground truth.
    pub fibres: Vec<FibreShape>,
    /// The trash.
    pub specks: Vec<Speck>,
    /// The light.
    pub background: Background,
    /// Seed of the ring's and background's textures.
    pub texture_seed: u64,
    /// Pairs of fibres (indices) laid alongside each other closer than the
    /// touching gap but apart: the truth keeps them separate.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub near_touching: Vec<[usize; 2]>,
}

impl Layout {
    /// A scene of `spec`'s size and light with nothing in it but the ring
    /// (centred, when `spec.ring`): a canvas for hand-made scenes.
    pub fn empty(spec: &SceneSpec) -> Layout {
        let (w, h) = (spec.width.max(16), spec.height.max(16));
        let centre = [(w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0];
        let inner = spec.ring_inner_diameter_um / 2.0 / spec.um_per_px;
        Layout {
            width: w,
            height: h,
            ring: spec.ring.then(|| RingShape {
                center: centre,
                inner_radius: inner,
                outer_radius: inner + 2800.0 / spec.um_per_px,
                wobble: Vec::new(),
            }),
            fibres: Vec::new(),
            specks: Vec::new(),
            background: Background {
                level: 14.0,
                vignetting: 0.15,
                center: centre,
                unevenness: 2.0,
                gradient: [0.0, 0.0],
            },
            texture_seed: 0,
            near_touching: Vec::new(),
        }
    }

    /// The same scene with every fibre and speck moved rigidly: rotated by
    /// `rot_deg` about the frame's centre, then shifted by (`dx`, `dy`). The
    /// ring and the light stay, as on the bench when the liquid drifts.
    pub fn moved(&self, dx: f64, dy: f64, rot_deg: f64) -> Layout {
        let about = [
            (self.width as f64 - 1.0) / 2.0,
            (self.height as f64 - 1.0) / 2.0,
        ];
        let mut l = self.clone();
        l.fibres = self
            .fibres
            .iter()
            .map(|f| f.transformed(dx, dy, rot_deg, about))
            .collect();
        let (s, c) = rot_deg.to_radians().sin_cos();
        for sp in &mut l.specks {
            let (x, y) = (sp.center[0] - about[0], sp.center[1] - about[1]);
            sp.center = [about[0] + c * x - s * y + dx, about[1] + s * x + c * y + dy];
        }
        l
    }
}

/// Rounds a coordinate to 1/256 px, so the ground truth's numbers are exactly
/// the geometry that was drawn.
fn quantise(p: [f64; 2]) -> [f64; 2] {
    [
        (p[0] * 256.0).round() / 256.0,
        (p[1] * 256.0).round() / 256.0,
    ]
}

/// Gap below which two shapes count as touching, and the band of gaps the
/// generator avoids: between `TOUCH` and `APART` px, blur, threshold and the
/// closing decide whether two blobs merge, so no verdict can be exact there.
pub(crate) const TOUCH: f64 = -1.0;
pub(crate) const APART: f64 = 4.0;

/// Relative illumination at `p` (1 at the centre of the light). The floor
/// only guards points far outside the frame: within it, the light's centre
/// being at most 5 % off the frame's, `d² / r²` stays below 1.21, so a
/// fall-off of 0.6 still leaves 0.27 in the farthest corner.
pub(crate) fn illumination(l: &Layout, p: [f64; 2]) -> f64 {
    let b = &l.background;
    let r2 = ((l.width as f64).powi(2) + (l.height as f64).powi(2)) / 4.0;
    let d2 = (p[0] - b.center[0]).powi(2) + (p[1] - b.center[1]).powi(2);
    (1.0 - b.vignetting * d2 / r2).max(0.1)
}

/// The background gradient's value at `p` (grey levels, added after the light).
pub(crate) fn gradient_at(l: &Layout, p: [f64; 2]) -> f64 {
    let g = l.background.gradient;
    let c = [(l.width as f64 - 1.0) / 2.0, (l.height as f64 - 1.0) / 2.0];
    g[0] * (p[0] - c[0]) + g[1] * (p[1] - c[1])
}

/// The noise-free grey level of the bare background at `p`: light × (leak
/// + unevenness) + gradient, as the rasteriser draws it.
pub(crate) fn background_at(l: &Layout, p: [f64; 2]) -> f64 {
    let b = &l.background;
    let level = b.level + b.unevenness * value_noise(l.texture_seed ^ 0xB6, p[0], p[1], 350.0);
    illumination(l, p) * level + gradient_at(l, p)
}
