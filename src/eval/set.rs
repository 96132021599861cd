//! A set of images with their truth, as `eval` and `tune` read it: the
//! synthetic scenes of `synth` (`NAME.png` + `NAME.json`) or images with a
//! person's annotations beside them (`NAME.annotation.json`), loaded into
//! [`Sample`]s, and one sample scored against its truth ([`score_sample`]).
//!
//! Each image is scored once: two images of one stem (`x.png` and `x.tif`,
//! which would share `x.annotation.json`) are an error naming both, and so
//! are two annotation files claiming one image.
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
use crate::imageio::{read_gray_file, ImageLimits};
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
        image: read_regular_image(&s.image, limits)?,
        complete: true,
    })
}

/// The annotated images of `dir`, read in parallel, by name; one sample
/// per image (see the module's note on two files of one image).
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

/// The annotation files of `dir`, one per image; an error when there are
/// none, when two images of `dir` share a stem (and so an annotation
/// file), or when two files claim one image.
pub fn annotation_files(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    refuse_shared_stems(dir)?;
    let files = annotation::files(dir)?;
    if files.is_empty() {
        anyhow::bail!(
            "{}: no *{} files",
            dir.display(),
            annotation::ANNOTATION_SUFFIX
        );
    }
    #[derive(serde::Deserialize)]
    struct Names {
        image: String,
    }
    // A file whose image cannot be read now is kept: reading it says why.
    let mut by_image: std::collections::BTreeMap<String, Vec<PathBuf>> = Default::default();
    for path in files {
        let image = annotation::read_regular(&path, annotation::MAX_FILE_BYTES)
            .ok()
            .and_then(|b| serde_json::from_slice::<Names>(&b).ok())
            .map_or_else(|| format!("\0{}", path.display()), |n| n.image);
        by_image.entry(image).or_default().push(path);
    }
    let mut out = Vec::new();
    for (image, claims) in by_image {
        if claims.len() > 1 {
            let names: Vec<String> = claims.iter().map(|p| p.display().to_string()).collect();
            anyhow::bail!(
                "{}: annotations of one image {image:?}; keep one, named {}",
                names.join(" and "),
                annotation::path_for(&dir.join(&image)).display()
            );
        }
        out.extend(claims);
    }
    out.sort();
    Ok(out)
}

/// An error naming both images when two images of `dir` have one stem:
/// which of them an annotation file stands for cannot be told.
fn refuse_shared_stems(dir: &Path) -> anyhow::Result<()> {
    let io = |e| anyhow::anyhow!("{}: {e}", dir.display());
    let mut images = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        let is_image = path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
            crate::annotate::workspace::IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str())
        });
        if is_image {
            images.push(path);
        }
    }
    if let Some((file, shared)) = annotation::shared_annotations(&images).into_iter().next() {
        let names: Vec<String> = shared.iter().map(|p| p.display().to_string()).collect();
        anyhow::bail!(
            "{}: images of one stem, which would share the annotation file {}; rename one of them",
            names.join(" and "),
            file.display()
        );
    }
    Ok(())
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
    annotated_image(path, limits, params).map(|(_, s)| s)
}

/// [`annotation_sample`], with the file name of the image it annotates.
fn annotated_image(
    path: &Path,
    limits: &ImageLimits,
    params: &AnalysisParams,
) -> anyhow::Result<(String, Sample)> {
    let mut a = annotation::read(path, None)?;
    let image_path = path.with_file_name(&a.image);
    let image = read_regular_image(&image_path, limits)
        .with_context(|| format!("{}: its image", path.display()))?;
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
    Ok((
        a.image.clone(),
        Sample {
            name: sample_name(&image_path),
            truth: annotation::to_truth(&a, params),
            image,
            complete: a.complete,
        },
    ))
}

/// How cases name an annotated image: its stem (`scene_0003`, as the
/// synthetic scenes are named; no two images of the set share one).
fn sample_name(image: &Path) -> String {
    image
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// An image read only if it is a regular file, opened without blocking.
fn read_regular_image(path: &Path, limits: &ImageLimits) -> anyhow::Result<GrayImage> {
    let file = annotation::open_regular(path).with_context(|| path.display().to_string())?;
    Ok(read_gray_file(file, &path.display().to_string(), limits)?)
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
