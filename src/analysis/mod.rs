//! The paper's fibre detection and inspection, as a pure library: an image in,
//! an [`AnalysisResult`] out. Nothing here knows of cameras, threads or sockets.

use image::GrayImage;

use crate::contract::{AnalysisResult, Timing, SCHEMA};
use crate::params::{AnalysisParams, Threshold};

pub mod grasp;
pub mod polyline;

/// Analyses one grey image with validated parameters.
pub fn analyze(image: &GrayImage, params: &AnalysisParams) -> AnalysisResult {
    let start = std::time::Instant::now();
    let threshold_used = match params.threshold {
        Threshold::Fixed(t) => t,
        Threshold::Auto => 0,
    };
    AnalysisResult {
        schema: SCHEMA.to_string(),
        width: image.width(),
        height: image.height(),
        um_per_px: params.um_per_px,
        params: params.to_document(threshold_used),
        ring: None,
        objects: Vec::new(),
        timing_ms: Timing {
            total: start.elapsed().as_secs_f64() * 1e3,
            ..Default::default()
        },
    }
}
