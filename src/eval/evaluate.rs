//! Evaluating one scene: the analysis of its image (and of its three
//! quarter turns) compared with its truth.

use image::GrayImage;

use super::rotation::QuarterTurn;
use super::tally::{tally_rotation, tally_scene, Tally};
use crate::analysis::analyze;
use crate::analysis::params::AnalysisParams;
use crate::contract::AnalysisResult;
use crate::synth::GroundTruth;

/// Analyses one scene (and, with `rotation`, its three rotations) and
/// compares with the truth. Returns the tally and the unrotated result.
pub fn evaluate_scene(
    scene: &str,
    image: &GrayImage,
    truth: &GroundTruth,
    params: &AnalysisParams,
    rotation: bool,
) -> (Tally, AnalysisResult) {
    let result = analyze(image, params);
    let mut t = tally_scene(scene, truth, &result);
    if rotation {
        let mut results = vec![result.clone()];
        for deg in [90, 180, 270] {
            let turn = QuarterTurn::new(deg, image.width(), image.height());
            results.push(turn.map_back(&analyze(&turn.rotate(image), params)));
        }
        let (rt, cases) = tally_rotation(scene, truth, &results);
        t.rotation = Some(rt);
        t.cases.extend(cases);
    }
    (t, result)
}
