//! A set of images with their truth, as `eval` and `tune` read it: the
//! synthetic scenes of `synth` (`NAME.png` + `NAME.json`) or images with a
//! person's annotations beside them (`NAME.annotation.json`), loaded into
//! [`Sample`]s, and one sample scored against its truth ([`score_sample`]).
//!
//! Both commands load a set here, so that `tune` fits the parameters to
//! exactly what `eval` scores.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use image::GrayImage;

use super::evaluate::evaluate_scene;
use super::scenes::{read_truth, scene_files, SceneFiles};
use super::tally::{CaseKind, Tally};
use crate::analysis::params::AnalysisParams;
use crate::annotation;
use crate::contract::AnalysisResult;
use crate::imageio::{read_gray, ImageLimits};
use crate::synth::GroundTruth;

/// One image of a set, with what it should give.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The file stem, e.g. `scene_0003`: how cases name the image.
    pub name: String,
    /// The image.
    pub image: GrayImage,
    /// The truth: the scene's own, or the one the annotation stands for.
    pub truth: GroundTruth,
    /// Whether every fibre of the image is marked. A person may annotate
    /// only some fibres; then a graspable object on no marked fibre is not
    /// held against the analysis.
    pub complete: bool,
}

/// The synthetic scenes of `dir`, read in parallel, by name.
pub fn load_scenes(dir: &Path, limits: &ImageLimits) -> anyhow::Result<Vec<Sample>> {
    use rayon::prelude::*;
    scene_files(dir)?
        .par_iter()
        .map(|s| scene_sample(s, limits))
        .collect()
}

/// One synthetic scene.
pub fn scene_sample(s: &SceneFiles, limits: &ImageLimits) -> anyhow::Result<Sample> {
    Ok(Sample {
        name: s.name.clone(),
        truth: read_truth(&s.truth)?,
        image: read_gray(&s.image, limits)?,
        complete: true,
    })
}

/// The annotated images of `dir`, read in parallel, by name.
pub fn load_annotations(
    dir: &Path,
    limits: &ImageLimits,
    params: &AnalysisParams,
) -> anyhow::Result<Vec<Sample>> {
    use rayon::prelude::*;
    annotation_files(dir)?
        .par_iter()
        .map(|path| annotation_sample(path, limits, params))
        .collect()
}

/// The annotation files of `dir`; an error when there are none.
pub fn annotation_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let files = annotation::files(dir)?;
    if files.is_empty() {
        anyhow::bail!(
            "{}: no *{} files",
            dir.display(),
            annotation::ANNOTATION_SUFFIX
        );
    }
    Ok(files)
}

/// One annotated image: the annotation at `path` (but the suggestions
/// not yet confirmed, which make it incomplete), validated against its
/// image's size, standing for the truth as `params` would score it (its
/// `um_per_px` scales an annotation that gives none).
pub fn annotation_sample(
    path: &Path,
    limits: &ImageLimits,
    params: &AnalysisParams,
) -> anyhow::Result<Sample> {
    let mut a = annotation::read(path, None)?;
    let image_path = path.with_file_name(&a.image);
    let image =
        read_gray(&image_path, limits).with_context(|| format!("{}: its image", path.display()))?;
    annotation::validate(&a, Some(image.dimensions())).map_err(|(field, message)| {
        annotation::AnnotationError::Invalid {
            path: path.display().to_string(),
            field,
            message,
        }
    })?;
    // A suggestion nobody confirmed is the analysis' own judgement:
    // scoring the analysis against it would flatter it.
    let unconfirmed = a.fibres.iter().filter(|f| !f.is_confirmed()).count();
    if unconfirmed > 0 {
        tracing::warn!(
            annotation = %path.display(),
            unconfirmed,
            "fibres not yet confirmed are left out, and the image is scored as incomplete"
        );
        a.fibres.retain(|f| f.is_confirmed());
        a.complete = false;
    }
    let name = image_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(Sample {
        name,
        truth: annotation::to_truth(&a, params),
        image,
        complete: a.complete,
    })
}

/// Analyses a sample with `params` (and, with `rotation`, its three
/// rotations) and scores it against its truth. On an incomplete annotation
/// a graspable object on no marked fibre is waived.
pub fn score_sample(
    s: &Sample,
    params: &AnalysisParams,
    rotation: bool,
) -> (Tally, AnalysisResult) {
    let (mut tally, result) = evaluate_scene(&s.name, &s.image, &s.truth, params, rotation);
    if !s.complete {
        tally
            .cases
            .retain(|c| !(c.kind == CaseKind::SpuriousGraspable && c.fibre.is_none()));
        tally.spurious_graspable = tally
            .cases
            .iter()
            .filter(|c| c.kind == CaseKind::SpuriousGraspable)
            .count();
    }
    (tally, result)
}
