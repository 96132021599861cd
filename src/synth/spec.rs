//! What a synthetic scene is to show ([`SceneSpec`]): its size, optics,
//! fibres and trash, with the presets and their validation.

use serde::{Deserialize, Serialize};

use crate::analysis::params::{AnalysisParams, Polarity};
use crate::validate::{check, finite_within, is_positive, ParamError};

/// What to draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SceneSpec {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Scale (µm per px); all physical sizes are converted with it.
    pub um_per_px: f64,
    /// Fewest fibres of 1 mm or more (fines come on top).
    pub fibres_min: u32,
    /// Most fibres of 1 mm or more.
    pub fibres_max: u32,
    /// Draw the plastic ring (inner diameter `ring_inner_diameter_um`).
    pub ring: bool,
    /// Inner diameter of the ring (µm); the paper's sticker has 16 mm.
    pub ring_inner_diameter_um: f64,
    /// Bright fibres on dark (polarised backlight) or the inverse.
    pub polarity: Polarity,
    /// Add fines (fragments below 1 mm).
    pub fines: bool,
    /// Add trash specks.
    pub trash: bool,
    /// Add the deliberate hard cases: crossings, entangled pairs, fibres
    /// closer than d_min, fibres touching the ring, isolated straight fibres.
    pub hard_cases: bool,
    /// σ of the optics blur (px).
    pub blur_sigma_px: f64,
    /// When set, each scene's blur σ is drawn from `blur_sigma_px` up to
    /// this (px), by its seed: a set of frames from optics that differ.
    pub blur_sigma_px_max: Option<f64>,
    /// When set, the fibres of 1 mm or more (and the partners of entangled
    /// pairs) are drawn this wide (µm, `[lo, hi]`, evenly), instead of
    /// paper fibres' 35 ± 9 µm within 16–70 µm: other species.
    pub fibre_width_um: Option<[f64; 2]>,
    /// σ of the sensor's read noise (grey levels).
    pub noise_sigma: f64,
    /// Relative fall-off of the illumination at the frame's corners, fixed;
    /// `None` draws it within 0.12–0.25 (a well-centred lamp). 0.6 leaves
    /// the corners 40 % of the centre's light, as at the edge of the well.
    pub vignetting: Option<f64>,
    /// Amplitude (grey levels) of a slow additive background gradient, from
    /// −this to +this across the frame in a random direction (uneven stray
    /// light); 0 draws none.
    pub background_gradient: f64,
    /// Share of the fibres of 1 mm or more drawn thin, 16–22 µm wide: they
    /// lose most of their peak to the blur.
    pub thin_share: f64,
    /// Near-touching pairs, as a share of the fibre budget: a fibre laid
    /// alongside another with an edge gap of 0.5–3 px over a stretch, two
    /// separate fibres (each too close), where the image may merge them.
    pub near_touching_share: f64,
    /// Design the fibres' contrast against the local background
    /// (illumination × level + gradient) rather than in absolute grey levels,
    /// so that a global threshold sees them fade where the light is low.
    pub local_contrast: bool,
    /// Share of the fibres of 1 mm or more made faint (thin ones twice as
    /// often): their centre stands only 4 grey levels above what the
    /// threshold needs instead of 22, so noise takes it below in places.
    pub faint_share: f64,
    /// The morphology set: more curly fibres (a quarter, without kinks) and
    /// kinked ones (three in ten), whose one to three kinks turn by 10–120°
    /// with a sharpness σ of 0.5–3 px, at least 0.6 mm apart and 0.4 mm
    /// from the tips. Every fibre's kinks are in the truth either way.
    pub morphology_set: bool,
    /// The parameters the oracle applies (its `um_per_px` is replaced by the
    /// scene's). The renderer designs its contrasts around their threshold.
    pub params: AnalysisParams,
}

impl Default for SceneSpec {
    /// A full Manta G-504B frame at 11 µm/px with the ring and 4–55 fibres.
    fn default() -> Self {
        SceneSpec {
            width: 2452,
            height: 2056,
            um_per_px: 11.0,
            fibres_min: 4,
            fibres_max: 55,
            ring: true,
            ring_inner_diameter_um: 16_000.0,
            polarity: Polarity::Bright,
            fines: true,
            trash: true,
            hard_cases: true,
            blur_sigma_px: 0.9,
            blur_sigma_px_max: None,
            fibre_width_um: None,
            noise_sigma: 2.5,
            vignetting: None,
            background_gradient: 0.0,
            thin_share: 0.0,
            near_touching_share: 0.0,
            local_contrast: false,
            faint_share: 0.0,
            morphology_set: false,
            params: AnalysisParams::default(),
        }
    }
}

impl SceneSpec {
    /// The hard preset: frames as the bench sees them at the edge of its
    /// range. Blur σ 1.3 px, read noise σ 7, the corners at 40 % of the
    /// centre's light, a background gradient of ±15 grey levels, 40 % of the
    /// fibres thin (16–22 µm), near-touching pairs, and contrasts designed
    /// against the local background with a quarter of the fibres faint.
    /// Everything else is the default's.
    pub fn hard() -> Self {
        SceneSpec {
            blur_sigma_px: 1.3,
            noise_sigma: 7.0,
            vignetting: Some(0.6),
            background_gradient: 15.0,
            thin_share: 0.4,
            near_touching_share: 1.0 / 12.0,
            local_contrast: true,
            faint_share: 0.25,
            ..SceneSpec::default()
        }
    }

    /// The morphology set: the default's frames with `morphology_set`, more
    /// curly and kinked fibres and kinks of 10–120° in the truth, for the
    /// kink detector and the curl index.
    pub fn morphology() -> Self {
        SceneSpec {
            morphology_set: true,
            ..SceneSpec::default()
        }
    }

    /// Wide fibres, as hair or softwood: 60–110 µm at 7.6 µm/px, blur σ
    /// 0.8–1.5 px by scene, no ring (a 16 mm ring does not fit a frame at
    /// that scale). Everything else is the default's.
    pub fn wide() -> Self {
        SceneSpec {
            um_per_px: 7.6,
            ring: false,
            blur_sigma_px: 0.8,
            blur_sigma_px_max: Some(1.5),
            fibre_width_um: Some([60.0, 110.0]),
            ..SceneSpec::default()
        }
    }

    /// Narrow fibres, as hardwood: 15–25 µm at 11 µm/px, blur σ 0.8–1.5 px
    /// by scene. Everything else is the default's.
    pub fn narrow() -> Self {
        SceneSpec {
            blur_sigma_px: 0.8,
            blur_sigma_px_max: Some(1.5),
            fibre_width_um: Some([15.0, 25.0]),
            ..SceneSpec::default()
        }
    }

    /// The spec of the scene of `seed`: the blur σ drawn within
    /// `blur_sigma_px..=blur_sigma_px_max` when that is set (by the seed
    /// alone, so the layout's draws are those of a fixed blur).
    pub fn for_seed(&self, seed: u64) -> SceneSpec {
        let mut spec = self.clone();
        if let Some(max) = self.blur_sigma_px_max {
            use rand::{Rng, SeedableRng};
            let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xb1_u64.rotate_left(40));
            let lo = self.blur_sigma_px.min(max);
            spec.blur_sigma_px = lo + r.gen::<f64>() * (max.max(lo) - lo);
            spec.blur_sigma_px_max = None;
        }
        spec
    }

    /// A fibre's width (µm) from `fibre_width_um`, or `None` to draw it
    /// the paper fibres' way.
    pub(crate) fn draw_width(&self, r: &mut impl rand::Rng) -> Option<f64> {
        self.fibre_width_um
            .map(|[lo, hi]| if hi > lo { r.gen_range(lo..hi) } else { lo })
    }

    /// The bounds (µm) of a fibre's half-width along it: paper fibres'
    /// 7–37 µm, widened to hold `fibre_width_um` and its variation along
    /// the fibre.
    pub(crate) fn half_width_clamp_um(&self) -> (f64, f64) {
        match self.fibre_width_um {
            None => (7.0, 37.0),
            Some([lo, hi]) => ((lo / 2.0 * 0.85).min(7.0), (hi / 2.0 * 1.15).max(37.0)),
        }
    }

    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        check((16..=16_384).contains(&self.width), "width", || {
            format!("must be within 16..=16384, got {}", self.width)
        })?;
        check((16..=16_384).contains(&self.height), "height", || {
            format!("must be within 16..=16384, got {}", self.height)
        })?;
        check(
            finite_within(self.um_per_px, 0.5..=100.0),
            "um_per_px",
            || format!("must be within 0.5..=100, got {}", self.um_per_px),
        )?;
        check(self.fibres_min <= self.fibres_max, "fibres", || {
            format!("range {}..{} is empty", self.fibres_min, self.fibres_max)
        })?;
        check(self.fibres_max <= 1000, "fibres", || {
            format!("at most 1000 fibres, got {}", self.fibres_max)
        })?;
        check(
            is_positive(self.ring_inner_diameter_um),
            "ring_inner_diameter_um",
            || "must be a positive number".into(),
        )?;
        check(
            finite_within(self.blur_sigma_px, 0.0..=10.0),
            "blur_sigma_px",
            || "must be within 0..=10".into(),
        )?;
        if let Some(max) = self.blur_sigma_px_max {
            check(
                finite_within(max, self.blur_sigma_px..=10.0),
                "blur_sigma_px_max",
                || format!("must be within blur_sigma_px..=10, got {max}"),
            )?;
        }
        if let Some([lo, hi]) = self.fibre_width_um {
            check(
                finite_within(lo, 1.0..=1000.0) && finite_within(hi, lo..=1000.0),
                "fibre_width_um",
                || format!("must be [lo, hi] within 1..=1000 µm, lo ≤ hi, got [{lo}, {hi}]"),
            )?;
        }
        check(
            finite_within(self.noise_sigma, 0.0..=50.0),
            "noise_sigma",
            || "must be within 0..=50".into(),
        )?;
        if let Some(v) = self.vignetting {
            check(finite_within(v, 0.0..=0.8), "vignetting", || {
                format!("must be within 0..=0.8, got {v}")
            })?;
        }
        check(
            finite_within(self.background_gradient, 0.0..=100.0),
            "background_gradient",
            || "must be within 0..=100".into(),
        )?;
        for (share, key) in [
            (self.thin_share, "thin_share"),
            (self.near_touching_share, "near_touching_share"),
            (self.faint_share, "faint_share"),
        ] {
            check(finite_within(share, 0.0..=1.0), key, || {
                format!("must be within 0..=1, got {share}")
            })?;
        }
        self.oracle_params().validate()
    }

    /// The oracle's parameters: `params` at the scene's scale and polarity.
    pub fn oracle_params(&self) -> AnalysisParams {
        AnalysisParams {
            um_per_px: self.um_per_px,
            polarity: self.polarity,
            ring: self.ring,
            ..self.params.clone()
        }
    }
}
