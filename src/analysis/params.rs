//! Analysis parameters, in physical units, as the paper's Tables 1 and 3 name them.
//!
//! [`AnalysisParams`] is what a user writes (µm, degrees); [`PixelParams`] is
//! the same in pixels, converted in one place ([`AnalysisParams::to_pixels`])
//! so that no stage of the analysis multiplies by `um_per_px` itself.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::validate::{check, key_of_toml_error, plain_words, within, ParamError, Range, Ranges};

/// Global threshold T of the binarisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Threshold {
    /// A fixed grey level: pixels `>= T` are foreground (after inversion for
    /// dark polarity).
    Fixed(u8),
    /// Chosen per image, `threshold_sigmas` noise σ above the background,
    /// both measured locally (see `analysis::noise_threshold`).
    Auto,
    /// Chosen per image by the triangle method (see `analysis::threshold`):
    /// the knee where one narrow background peak ends.
    Triangle,
}

impl Serialize for Threshold {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Threshold::Fixed(t) => s.serialize_u8(*t),
            Threshold::Auto => s.serialize_str("auto"),
            Threshold::Triangle => s.serialize_str("triangle"),
        }
    }
}

impl JsonSchema for Threshold {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        "Threshold".into()
    }

    fn json_schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "description": "A fixed grey level 1..=255, \"auto\" (threshold_sigmas noise σ above the local background, per image) or \"triangle\" (the triangle method per image).",
            "oneOf": [
                { "type": "integer", "minimum": 1, "maximum": 255 },
                { "const": "auto" },
                { "const": "triangle" }
            ]
        })
    }
}

impl<'de> Deserialize<'de> for Threshold {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ThresholdVisitor)
    }
}

/// Reads a threshold: a whole number 1..=255 or `"auto"`, and says which of
/// the two a wrong value is not.
struct ThresholdVisitor;

impl ThresholdVisitor {
    /// The threshold of a whole number, or the error naming its range.
    fn whole<E: serde::de::Error>(n: i128) -> Result<Threshold, E> {
        match u8::try_from(n) {
            Ok(t) if t >= 1 => Ok(Threshold::Fixed(t)),
            _ => Err(E::custom(format!("threshold {n} is outside 1..=255"))),
        }
    }
}

impl serde::de::Visitor<'_> for ThresholdVisitor {
    type Value = Threshold;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a whole number 1..=255, \"auto\" or \"triangle\"")
    }

    fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<Threshold, E> {
        Self::whole(n.into())
    }

    fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<Threshold, E> {
        Self::whole(n.into())
    }

    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Threshold, E> {
        Err(E::custom(format!(
            "threshold must be a whole number 1..=255 (a grey level), \"auto\" or \"triangle\", not {v}"
        )))
    }

    fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Threshold, E> {
        if s == "auto" {
            Ok(Threshold::Auto)
        } else if s == "triangle" {
            Ok(Threshold::Triangle)
        } else {
            Err(E::custom(format!(
                "threshold must be a whole number 1..=255, \"auto\" or \"triangle\", not {s:?}"
            )))
        }
    }
}

/// Which way round fibres appear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Polarity {
    /// Bright fibres on a dark background: the polarised backlight of the bench.
    Bright,
    /// Dark fibres on a bright background (brightfield): the image is inverted first.
    Dark,
}

/// The parameters of one analysis, in µm and degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisParams {
    /// T: global threshold, or `"auto"` (`threshold_sigmas` noise σ above
    /// the local background), or `"triangle"` (the triangle method).
    pub threshold: Threshold,
    /// For `threshold = "auto"`: T stands this many noise σ above the
    /// brighter parts of the background (and at least 4 grey levels).
    pub threshold_sigmas: f64,
    /// Bright fibres on dark (`bright`), or dark on bright (`dark`).
    pub polarity: Polarity,
    /// Calibration: micrometres per pixel.
    pub um_per_px: f64,
    /// Look for the plastic ring at all.
    pub ring: bool,
    /// The largest blob is taken as the ring only if its Feret diameter is at
    /// least this (µm); otherwise the whole frame is the region of interest.
    pub ring_min_diameter_um: f64,
    /// Without a ring: blobs within this distance of the image border are not
    /// wholly seen and are not objects (µm).
    pub border_margin_um: f64,
    /// Beyond the paper: the ring's inner border (the centre the rotary table
    /// turns the scene about) is measured on the grey image along this many
    /// rays, robust to the fibres touching it, which pull the circle fitted to
    /// the binary border inwards; 0 keeps that circle (the paper's).
    pub ring_edge_rays: u32,
    /// ... looking for the edge this far (µm) on either side of the binary
    /// border's circle: as far as touching fibres may have pulled it.
    pub ring_edge_search_um: f64,
    /// L_min: blobs with a smaller Feret diameter are trash (µm, Table 1).
    pub l_min_um: f64,
    /// L_max: blobs with a larger Feret diameter are clusters, `too_long` (µm, Table 1).
    pub l_max_um: f64,
    /// λ: maximum spur length removed by pruning (µm, Table 1).
    pub lambda_um: f64,
    /// Beyond the paper: a spur shorter than this many times the fibre's
    /// width where it joins it is pruned too, even if longer than λ: a bump
    /// or a speck on the edge of a wide fibre, not a branch; 0 is λ alone.
    pub spur_width_ratio: f64,
    /// Radius of the disc used for the morphological closing (µm).
    pub closing_radius_um: f64,
    /// d_min: minimum distance between the fibre and the closest object (µm, Table 3).
    pub d_min_um: f64,
    /// Clearance is searched up to this distance (µm, at least 2·d_min).
    pub clearance_search_um: f64,
    /// l_min: minimum fibre length between the grippers (µm, Table 3).
    pub grasp_l_min_um: f64,
    /// e_min: minimum ending length (µm, Table 3); also the gripper jaw section.
    pub e_min_um: f64,
    /// e_max: maximum ending length (µm, Table 3).
    pub e_max_um: f64,
    /// α_min: minimum angle within the fibre section to be grasped (degrees, Table 3).
    pub alpha_min_deg: f64,
    /// A stretch this many times wider (or narrower) than the fibre's median
    /// half-maximum width ...
    pub double_width_ratio: f64,
    /// ... and at least this long (µm) marks two fibres side by side: `overlapping`.
    pub double_width_min_um: f64,
    /// ... or two adjacent stretches this long (µm) whose median widths
    /// differ by `double_width_ratio`: one fibre going on alone beside the
    /// pair, wherever the object's median falls; 0 turns this part off.
    pub double_width_step_um: f64,
    /// ... or by this ratio, where the narrower of the two is not dim (a
    /// twisted stretch is narrower and darker).
    pub double_width_step_ratio: f64,
    /// ... or one edge stepping out and staying out while the other goes
    /// straight on, by at least this many times the edges' own noise
    /// (`edge_step.rs`): where a fibre lying along it ends, even when the
    /// pair is too little wider for the ratios; 0 turns this test off.
    pub edge_step_sigmas: f64,
    /// A hard cap: no single fibre is wider than this (µm), whatever the
    /// frame's fibres are: a stretch of at least `double_width_min_um`
    /// wider is two fibres. Generous by default; the frame's own limit is
    /// `fibre_width_max_ratio`.
    pub fibre_width_max_um: f64,
    /// No single fibre is wider than this many times the frame's reference
    /// width (the main mode of its single fibres' widths, or
    /// `fibre_width_um`): a stretch of at least `double_width_min_um` wider
    /// is two fibres.
    pub fibre_width_max_ratio: f64,
    /// The single fibre's half-maximum width (µm) where a frame has fewer
    /// than `reference_min_fibres` objects with no branch point to measure
    /// it on.
    pub fibre_width_um: f64,
    /// σ of the optics' blur (px) where a frame has fewer than
    /// `reference_min_fibres` fibres with clean edges to measure it on.
    pub blur_px: f64,
    /// The fewest single fibres a frame's reference width and blur are
    /// measured from; with fewer, `fibre_width_um` and `blur_px` are used.
    pub reference_min_fibres: u32,
    /// The width rules take the blur out of the half-maximum widths (the
    /// width of the bar that, blurred by the frame's σ, measures so), so
    /// that a pair of fibres thinner than the blur still measures twice
    /// one; false judges the measured widths.
    pub width_deblur: bool,
    /// Beyond the paper: a fibre goes on through a dim (twisted) stretch below
    /// the threshold up to this long (µm) to a cut-off tip; 0 turns it off.
    pub tip_bridge_um: f64,
    /// ... where the dim stretch stays at least this fraction of the way from
    /// the background to the threshold.
    pub tip_bridge_contrast: f64,
    /// Beyond the paper: the background is flattened before thresholding, in
    /// tiles this wide (µm), so that T means the same height above the
    /// background across a gradient or vignetting; 0 keeps the paper's one
    /// global threshold.
    pub background_tile_um: f64,
    /// Beyond the paper: hysteresis. Pixels this fraction of the way from the
    /// background to T join a blob that has pixels ≥ T, so a fibre dipping
    /// below T stays whole; 1 is the paper's single threshold.
    pub hysteresis_low: f64,
    /// Beyond the paper: a blob is divided along a grey-level valley whose
    /// floor lies at least this fraction of the way down from the lower of
    /// the two ridges beside it to the background (two fibres that only
    /// nearly touch); 0 turns it off. 0.1: on the hard synthetic sets it
    /// fuses fewer than half as many pairs, and on the clean ones it
    /// changes nothing.
    pub valley_depth: f64,
    /// ... where two parts lie side by side at least this far (µm); each
    /// part is also at least `l_min_um` long.
    pub valley_min_um: f64,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        AnalysisParams {
            threshold: Threshold::Fixed(60),
            threshold_sigmas: 6.0,
            polarity: Polarity::Bright,
            um_per_px: 11.0,
            ring: true,
            ring_min_diameter_um: 8000.0,
            border_margin_um: 55.0,
            ring_edge_rays: 360,
            ring_edge_search_um: 220.0,
            l_min_um: 1000.0,
            l_max_um: 4000.0,
            lambda_um: 100.0,
            spur_width_ratio: 1.5,
            closing_radius_um: 11.0,
            d_min_um: 500.0,
            clearance_search_um: 1000.0,
            grasp_l_min_um: 750.0,
            e_min_um: 500.0,
            e_max_um: 1500.0,
            alpha_min_deg: 145.0,
            double_width_ratio: 1.5,
            double_width_min_um: 150.0,
            double_width_step_um: 200.0,
            double_width_step_ratio: 1.4,
            edge_step_sigmas: 3.5,
            fibre_width_max_um: 500.0,
            fibre_width_max_ratio: 2.3,
            fibre_width_um: 35.0,
            blur_px: 0.9,
            reference_min_fibres: 3,
            width_deblur: false,
            tip_bridge_um: 300.0,
            tip_bridge_contrast: 0.33,
            background_tile_um: 0.0,
            hysteresis_low: 0.5,
            valley_depth: 0.1,
            valley_min_um: 150.0,
        }
    }
}

/// The parameters converted to pixels, as the analysis stages use them.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelParams {
    /// T, or `None` for automatic.
    pub threshold: Option<u8>,
    /// For automatic T: the triangle method rather than the noise's.
    pub triangle: bool,
    /// For automatic T by the noise: how many σ above the background.
    pub threshold_sigmas: f64,
    /// Invert before thresholding.
    pub invert: bool,
    /// Look for the ring.
    pub ring: bool,
    /// Minimum Feret diameter of the ring (px).
    pub ring_min_diameter: f64,
    /// Border margin without a ring (px, rounded up).
    pub border_margin: u32,
    /// Rays along which the ring's inner border is measured (0: none).
    pub ring_edge_rays: u32,
    /// How far on either side of the binary border's circle (px).
    pub ring_edge_search: f64,
    /// L_min (px).
    pub l_min: f64,
    /// L_max (px).
    pub l_max: f64,
    /// λ (px).
    pub lambda: f64,
    /// Spurs shorter than this many times the fibre's width are pruned.
    pub spur_width_ratio: f64,
    /// Closing disc radius (px, rounded).
    pub closing_radius: u32,
    /// d_min (px).
    pub d_min: f64,
    /// Clearance search radius (px).
    pub clearance_search: f64,
    /// l_min (px).
    pub grasp_l_min: f64,
    /// e_min (px).
    pub e_min: f64,
    /// e_max (px).
    pub e_max: f64,
    /// α_min (degrees; angles are not scaled).
    pub alpha_min_deg: f64,
    /// Double-width ratio (unitless).
    pub double_width_ratio: f64,
    /// Minimum double-width stretch (px).
    pub double_width_min: f64,
    /// Adjacent stretches of the step test (px).
    pub double_width_step: f64,
    /// The step test's ratio where the narrow stretch is not dim.
    pub double_width_step_ratio: f64,
    /// The one-edge step's least multiple of the edges' noise; 0: off.
    pub edge_step_sigmas: f64,
    /// Widest single fibre, the hard cap (px).
    pub fibre_width_max: f64,
    /// Widest single fibre, as a multiple of the frame's reference width.
    pub fibre_width_max_ratio: f64,
    /// The reference width without enough single fibres (px).
    pub fibre_width: f64,
    /// The blur σ without enough single fibres (px).
    pub blur: f64,
    /// Fewest single fibres the reference is measured from.
    pub reference_min_fibres: u32,
    /// Whether the width rules take the blur out of the widths.
    pub width_deblur: bool,
    /// Longest dim stretch bridged to a cut-off tip (px).
    pub tip_bridge: f64,
    /// Its least contrast, as a fraction of the threshold's above background.
    pub tip_bridge_contrast: f64,
    /// Tile of the background flattening (px, rounded; 0: off).
    pub background_tile: u32,
    /// The hysteresis level, as a fraction from the background to T.
    pub hysteresis_low: f64,
    /// Least depth of a dividing valley, as a fraction of the lower ridge's
    /// height above the background; 0: no division.
    pub valley_depth: f64,
    /// Shortest dividing valley, and shortest piece that seeds a part (px).
    pub valley_min: f64,
}

impl AnalysisParams {
    /// Every numeric key's range, as [`validate`](Self::validate) checks it
    /// (and the configuration reference shows it). Some keys are also held
    /// to another (`l_max_um` above `l_min_um`, `e_max_um` at least
    /// `e_min_um`, `clearance_search_um` at least 2·`d_min_um`) or to a
    /// number of pixels; those checks say so when they refuse a value.
    pub const RANGES: Ranges = &[
        ("um_per_px", Range::AboveUpTo(0.0, 1000.0)),
        ("threshold_sigmas", Range::Within(1.0, 50.0)),
        ("ring_min_diameter_um", Range::Within(0.0, 100_000.0)),
        ("border_margin_um", Range::Within(0.0, 10_000.0)),
        ("ring_edge_rays", Range::ZeroOrWithin(12.0, 4096.0)),
        ("ring_edge_search_um", Range::AboveUpTo(0.0, 10_000.0)),
        ("l_min_um", Range::AboveUpTo(0.0, 100_000.0)),
        ("l_max_um", Range::AboveUpTo(0.0, 100_000.0)),
        ("lambda_um", Range::Within(0.0, 10_000.0)),
        ("spur_width_ratio", Range::Within(0.0, 10.0)),
        ("closing_radius_um", Range::Within(0.0, 1000.0)),
        ("d_min_um", Range::Within(0.0, 10_000.0)),
        ("clearance_search_um", Range::AboveUpTo(0.0, 20_000.0)),
        ("grasp_l_min_um", Range::AboveUpTo(0.0, 100_000.0)),
        ("e_min_um", Range::AboveUpTo(0.0, 10_000.0)),
        ("e_max_um", Range::AboveUpTo(0.0, 100_000.0)),
        ("alpha_min_deg", Range::Within(90.0, 180.0)),
        ("double_width_ratio", Range::AboveUpTo(1.0, 10.0)),
        ("double_width_min_um", Range::Within(0.0, 10_000.0)),
        ("double_width_step_um", Range::Within(0.0, 10_000.0)),
        ("double_width_step_ratio", Range::AboveUpTo(1.0, 10.0)),
        ("edge_step_sigmas", Range::Within(0.0, 1000.0)),
        ("fibre_width_max_um", Range::AboveUpTo(0.0, 1000.0)),
        ("fibre_width_max_ratio", Range::AboveUpTo(1.0, 100.0)),
        ("fibre_width_um", Range::AboveUpTo(0.0, 1000.0)),
        ("blur_px", Range::Within(0.0, 10.0)),
        ("reference_min_fibres", Range::Within(1.0, 10_000.0)),
        ("tip_bridge_um", Range::Within(0.0, 10_000.0)),
        ("tip_bridge_contrast", Range::Within(0.0, 1.0)),
        ("background_tile_um", Range::Within(0.0, 100_000.0)),
        ("hysteresis_low", Range::Within(0.0, 1.0)),
        ("valley_depth", Range::Within(0.0, 1.0)),
        ("valley_min_um", Range::Within(0.0, 10_000.0)),
    ];

    /// `key`'s declared range.
    pub fn range(key: &str) -> Option<Range> {
        Self::RANGES
            .iter()
            .find(|(k, _)| *k == key)
            .map(|(_, r)| *r)
    }

    /// Checks every value, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        // Each key within its range first (no NaN or infinity passes one),
        // then the checks between keys.
        let doc = serde_json::to_value(self).expect("parameters serialise");
        for (key, range) in Self::RANGES {
            let v = doc
                .get(*key)
                .and_then(serde_json::Value::as_f64)
                .unwrap_or(f64::NAN);
            if *key == "ring_edge_rays" {
                within(key, self.ring_edge_rays, *range, "")?;
            } else {
                within(key, v, *range, "")?;
            }
        }
        check(
            self.ring_edge_search_um <= 100.0 * self.um_per_px,
            "ring_edge_search_um",
            || "must be at most 100 pixels".into(),
        )?;
        check(self.l_max_um > self.l_min_um, "l_max_um", || {
            format!(
                "must exceed l_min_um ({} <= {})",
                self.l_max_um, self.l_min_um
            )
        })?;
        check(
            self.closing_radius_um <= 20.0 * self.um_per_px,
            "closing_radius_um",
            || "must be at most 20 pixels".into(),
        )?;
        check(
            self.clearance_search_um >= 2.0 * self.d_min_um,
            "clearance_search_um",
            || format!("must be at least 2·d_min_um = {}", 2.0 * self.d_min_um),
        )?;
        check(self.e_max_um >= self.e_min_um, "e_max_um", || {
            format!(
                "must be at least e_min_um ({} < {})",
                self.e_max_um, self.e_min_um
            )
        })?;
        check(
            self.double_width_step_ratio <= self.double_width_ratio,
            "double_width_step_ratio",
            || {
                format!(
                    "must be at most double_width_ratio ({}), got {}",
                    self.double_width_ratio, self.double_width_step_ratio
                )
            },
        )?;
        check(
            self.background_tile_um == 0.0 || self.background_tile_um >= 16.0 * self.um_per_px,
            "background_tile_um",
            || "must be 0 (off) or at least 16 pixels".into(),
        )
    }

    /// These parameters with the keys of `change` (a partial `[analysis]`
    /// table as JSON, `{"threshold": 70}`) set, validated as a whole. A key
    /// that is unknown or of the wrong type is named with what is wrong,
    /// and a value out of range with its range.
    ///
    /// ```
    /// use fibregrasp::analysis::params::{AnalysisParams, Threshold};
    /// let p = AnalysisParams::default();
    /// let change = |j: &str| serde_json::from_str::<serde_json::Map<_, _>>(j).unwrap();
    /// let e = p.with_changes(&change(r#"{"polarity":"sideways"}"#)).unwrap_err();
    /// assert_eq!(e.key, "polarity");
    /// let e = p.with_changes(&change(r#"{"lambda_um":1e30}"#)).unwrap_err();
    /// assert_eq!(e.to_string(), "parameter `lambda_um`: must be within 0..=10000, got 1000000000000000000000000000000");
    /// assert_eq!(p.with_changes(&change(r#"{"threshold":70}"#)).unwrap().threshold, Threshold::Fixed(70));
    /// ```
    pub fn with_changes(
        &self,
        change: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<AnalysisParams, ParamError> {
        let base = serde_json::to_value(self).expect("parameters serialise");
        let read = |doc: serde_json::Value, key: &str| {
            serde_json::from_value::<AnalysisParams>(doc).map_err(|e| {
                let message = plain_words(&e.to_string());
                match Self::range(key) {
                    Some(range) if !message.contains("unknown field") => {
                        ParamError::new(key, format!("{message}; it takes {range}"))
                    }
                    _ => ParamError::new(key, message),
                }
            })
        };
        // Each key alone first, so that an error names the key it is about.
        for (k, v) in change {
            let mut doc = base.clone();
            doc[k] = v.clone();
            read(doc, k)?;
        }
        let mut doc = base;
        for (k, v) in change {
            doc[k] = v.clone();
        }
        let new = read(doc, "")?;
        new.validate()?;
        Ok(new)
    }

    /// The same parameters in pixels. Call [`validate`](Self::validate) first.
    pub fn to_pixels(&self) -> PixelParams {
        let px = |um: f64| um / self.um_per_px;
        PixelParams {
            threshold: match self.threshold {
                Threshold::Fixed(t) => Some(t),
                Threshold::Auto | Threshold::Triangle => None,
            },
            triangle: self.threshold == Threshold::Triangle,
            threshold_sigmas: self.threshold_sigmas,
            invert: self.polarity == Polarity::Dark,
            ring: self.ring,
            ring_min_diameter: px(self.ring_min_diameter_um),
            border_margin: px(self.border_margin_um).ceil() as u32,
            ring_edge_rays: self.ring_edge_rays,
            ring_edge_search: px(self.ring_edge_search_um),
            l_min: px(self.l_min_um),
            l_max: px(self.l_max_um),
            lambda: px(self.lambda_um),
            spur_width_ratio: self.spur_width_ratio,
            closing_radius: px(self.closing_radius_um).round() as u32,
            d_min: px(self.d_min_um),
            clearance_search: px(self.clearance_search_um),
            grasp_l_min: px(self.grasp_l_min_um),
            e_min: px(self.e_min_um),
            e_max: px(self.e_max_um),
            alpha_min_deg: self.alpha_min_deg,
            double_width_ratio: self.double_width_ratio,
            double_width_min: px(self.double_width_min_um),
            double_width_step: px(self.double_width_step_um),
            double_width_step_ratio: self.double_width_step_ratio,
            edge_step_sigmas: self.edge_step_sigmas,
            fibre_width_max: px(self.fibre_width_max_um),
            fibre_width_max_ratio: self.fibre_width_max_ratio,
            fibre_width: px(self.fibre_width_um),
            blur: self.blur_px,
            reference_min_fibres: self.reference_min_fibres,
            width_deblur: self.width_deblur,
            tip_bridge: px(self.tip_bridge_um),
            tip_bridge_contrast: self.tip_bridge_contrast,
            background_tile: px(self.background_tile_um).round() as u32,
            hysteresis_low: self.hysteresis_low,
            valley_depth: self.valley_depth,
            valley_min: px(self.valley_min_um),
        }
    }

    /// Parses parameters from a TOML table's text, then validates them.
    pub fn from_toml_str(text: &str) -> Result<Self, ParamError> {
        let p: AnalysisParams = toml::from_str(text)
            .map_err(|e| ParamError::new(key_of_toml_error(&e), e.message().to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// The `params` document of a result: every parameter, with the threshold
    /// as the grey level actually applied and the method that chose it.
    pub fn to_document(&self, threshold_used: u8) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("parameters serialise");
        let method = match self.threshold {
            Threshold::Fixed(_) => "fixed",
            Threshold::Auto => "noise",
            Threshold::Triangle => "triangle",
        };
        v["threshold"] = serde_json::json!(threshold_used);
        v["threshold_method"] = serde_json::json!(method);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_tables() {
        let p = AnalysisParams::default();
        p.validate().unwrap();
        assert_eq!(
            (p.l_min_um, p.l_max_um, p.lambda_um),
            (1000.0, 4000.0, 100.0)
        );
        assert_eq!(
            (
                p.d_min_um,
                p.grasp_l_min_um,
                p.e_min_um,
                p.e_max_um,
                p.alpha_min_deg
            ),
            (500.0, 750.0, 500.0, 1500.0, 145.0)
        );
        let px = p.to_pixels();
        assert!((px.l_min - 1000.0 / 11.0).abs() < 1e-9);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = AnalysisParams::from_toml_str("l_mni_um = 3").unwrap_err();
        assert_eq!(e.key, "l_mni_um");
    }

    #[test]
    fn out_of_range_is_named() {
        let e = AnalysisParams::from_toml_str("e_min_um = 900\ne_max_um = 800").unwrap_err();
        assert_eq!(e.key, "e_max_um");
        let e = AnalysisParams::from_toml_str("alpha_min_deg = 200").unwrap_err();
        assert_eq!(e.key, "alpha_min_deg");
        let e = AnalysisParams::from_toml_str("double_width_step_um = -1").unwrap_err();
        assert_eq!(e.key, "double_width_step_um");
        let e = AnalysisParams::from_toml_str("ring_edge_rays = 5").unwrap_err();
        assert_eq!(e.key, "ring_edge_rays");
        assert!(AnalysisParams::from_toml_str("ring_edge_rays = 0").is_ok());
        let e = AnalysisParams::from_toml_str("ring_edge_search_um = 0").unwrap_err();
        assert_eq!(e.key, "ring_edge_search_um");
        let e = AnalysisParams::from_toml_str("ring_edge_search_um = 1200").unwrap_err();
        assert_eq!(e.key, "ring_edge_search_um");
        // The step test's ratio may not exceed the one it relaxes.
        let e = AnalysisParams::from_toml_str("double_width_step_ratio = 1.6").unwrap_err();
        assert_eq!(e.key, "double_width_step_ratio");
        let e = AnalysisParams::from_toml_str("double_width_step_ratio = 1.0").unwrap_err();
        assert_eq!(e.key, "double_width_step_ratio");
        let e = AnalysisParams::from_toml_str("valley_depth = 1.5").unwrap_err();
        assert_eq!(e.key, "valley_depth");
        let e = AnalysisParams::from_toml_str("valley_min_um = -1").unwrap_err();
        assert_eq!(e.key, "valley_min_um");
    }

    #[test]
    fn threshold_accepts_number_or_auto() {
        assert_eq!(
            AnalysisParams::from_toml_str("threshold = 42")
                .unwrap()
                .threshold,
            Threshold::Fixed(42)
        );
        assert_eq!(
            AnalysisParams::from_toml_str("threshold = \"auto\"")
                .unwrap()
                .threshold,
            Threshold::Auto
        );
        assert!(AnalysisParams::from_toml_str("threshold = 300").is_err());
        assert!(AnalysisParams::from_toml_str("threshold = \"otsu\"").is_err());
    }
}
