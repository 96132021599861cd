//! Analysis parameters, in physical units, as the paper's Tables 1 and 3 name them.
//!
//! [`AnalysisParams`] is what a user writes (µm, degrees); [`PixelParams`] is
//! the same in pixels, converted in one place ([`AnalysisParams::to_pixels`])
//! so that no stage of the analysis multiplies by `um_per_px` itself.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::validate::{
    check, finite_within, key_of_toml_error, non_negative, positive, ParamError,
};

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
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            N(i64),
            S(String),
        }
        match Raw::deserialize(d)? {
            Raw::N(n) if (1..=255).contains(&n) => Ok(Threshold::Fixed(n as u8)),
            Raw::N(n) => Err(serde::de::Error::custom(format!(
                "threshold {n} is outside 1..=255"
            ))),
            Raw::S(s) if s == "auto" => Ok(Threshold::Auto),
            Raw::S(s) if s == "triangle" => Ok(Threshold::Triangle),
            Raw::S(s) => Err(serde::de::Error::custom(format!(
                "threshold must be a number 1..=255, \"auto\" or \"triangle\", not {s:?}"
            ))),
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
    /// Checks every value, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        // The comparisons below come after the checks that their operands
        // are finite numbers, so no NaN passes them.
        positive("um_per_px", self.um_per_px)?;
        check(
            finite_within(self.threshold_sigmas, 1.0..=50.0),
            "threshold_sigmas",
            || format!("must be within 1..=50, got {}", self.threshold_sigmas),
        )?;
        check(self.um_per_px <= 1000.0, "um_per_px", || {
            format!("{} µm per pixel is implausible (max 1000)", self.um_per_px)
        })?;
        non_negative("ring_min_diameter_um", self.ring_min_diameter_um)?;
        non_negative("border_margin_um", self.border_margin_um)?;
        check(
            self.ring_edge_rays == 0 || (12..=4096).contains(&self.ring_edge_rays),
            "ring_edge_rays",
            || format!("must be 0 or within 12..=4096, got {}", self.ring_edge_rays),
        )?;
        positive("ring_edge_search_um", self.ring_edge_search_um)?;
        check(
            self.ring_edge_search_um <= 100.0 * self.um_per_px,
            "ring_edge_search_um",
            || "must be at most 100 pixels".into(),
        )?;
        positive("l_min_um", self.l_min_um)?;
        positive("l_max_um", self.l_max_um)?;
        check(self.l_max_um > self.l_min_um, "l_max_um", || {
            format!(
                "must exceed l_min_um ({} <= {})",
                self.l_max_um, self.l_min_um
            )
        })?;
        non_negative("lambda_um", self.lambda_um)?;
        check(
            finite_within(self.spur_width_ratio, 0.0..=10.0),
            "spur_width_ratio",
            || format!("must be within 0..=10, got {}", self.spur_width_ratio),
        )?;
        non_negative("closing_radius_um", self.closing_radius_um)?;
        check(
            self.closing_radius_um <= 20.0 * self.um_per_px,
            "closing_radius_um",
            || "must be at most 20 pixels".into(),
        )?;
        non_negative("d_min_um", self.d_min_um)?;
        positive("clearance_search_um", self.clearance_search_um)?;
        check(
            self.clearance_search_um >= 2.0 * self.d_min_um,
            "clearance_search_um",
            || format!("must be at least 2·d_min_um = {}", 2.0 * self.d_min_um),
        )?;
        positive("grasp_l_min_um", self.grasp_l_min_um)?;
        positive("e_min_um", self.e_min_um)?;
        positive("e_max_um", self.e_max_um)?;
        check(self.e_max_um >= self.e_min_um, "e_max_um", || {
            format!(
                "must be at least e_min_um ({} < {})",
                self.e_max_um, self.e_min_um
            )
        })?;
        check(
            finite_within(self.alpha_min_deg, 90.0..=180.0),
            "alpha_min_deg",
            || {
                format!(
                    "must be within 90..=180 degrees, got {}",
                    self.alpha_min_deg
                )
            },
        )?;
        check(
            self.double_width_ratio.is_finite() && self.double_width_ratio > 1.0,
            "double_width_ratio",
            || format!("must be greater than 1, got {}", self.double_width_ratio),
        )?;
        non_negative("double_width_min_um", self.double_width_min_um)?;
        non_negative("double_width_step_um", self.double_width_step_um)?;
        check(
            self.double_width_step_ratio.is_finite()
                && self.double_width_step_ratio > 1.0
                && self.double_width_step_ratio <= self.double_width_ratio,
            "double_width_step_ratio",
            || {
                format!(
                    "must be greater than 1 and at most double_width_ratio ({}), got {}",
                    self.double_width_ratio, self.double_width_step_ratio
                )
            },
        )?;
        positive("fibre_width_max_um", self.fibre_width_max_um)?;
        check(
            self.fibre_width_max_ratio.is_finite() && self.fibre_width_max_ratio > 1.0,
            "fibre_width_max_ratio",
            || format!("must be greater than 1, got {}", self.fibre_width_max_ratio),
        )?;
        positive("fibre_width_um", self.fibre_width_um)?;
        check(finite_within(self.blur_px, 0.0..=10.0), "blur_px", || {
            format!("must be within 0..=10 px, got {}", self.blur_px)
        })?;
        check(
            self.reference_min_fibres >= 1,
            "reference_min_fibres",
            || "must be at least 1".into(),
        )?;
        non_negative("tip_bridge_um", self.tip_bridge_um)?;
        check(
            finite_within(self.tip_bridge_contrast, 0.0..=1.0),
            "tip_bridge_contrast",
            || format!("must be within 0..=1, got {}", self.tip_bridge_contrast),
        )?;
        non_negative("background_tile_um", self.background_tile_um)?;
        check(
            self.background_tile_um == 0.0 || self.background_tile_um >= 16.0 * self.um_per_px,
            "background_tile_um",
            || "must be 0 (off) or at least 16 pixels".into(),
        )?;
        check(
            finite_within(self.hysteresis_low, 0.0..=1.0),
            "hysteresis_low",
            || format!("must be within 0..=1, got {}", self.hysteresis_low),
        )?;
        check(
            finite_within(self.valley_depth, 0.0..=1.0),
            "valley_depth",
            || format!("must be within 0..=1, got {}", self.valley_depth),
        )?;
        non_negative("valley_min_um", self.valley_min_um)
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
