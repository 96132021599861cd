//! The scenes on disk: finding each `scene_NNNN.png` with its
//! `scene_NNNN.json` in a directory, and reading the ground truth.

use std::path::{Path, PathBuf};

use crate::synth::GroundTruth;

/// A scene on disk: `NAME.png` with `NAME.json`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneFiles {
    /// The file stem, e.g. `scene_0003`.
    pub name: String,
    /// The image.
    pub image: PathBuf,
    /// The ground truth.
    pub truth: PathBuf,
}

/// Why scenes cannot be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A directory or file cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A ground-truth file is not a truth document.
    #[error("{path}: not a ground-truth document: {message}")]
    Truth {
        /// The path.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A truth file without its image.
    #[error("{path}: no image next to it (expected {image})")]
    MissingImage {
        /// The truth file.
        path: String,
        /// The image expected.
        image: String,
    },
    /// No scenes at all.
    #[error("{path}: no scene_*.json files")]
    NoScenes {
        /// The directory.
        path: String,
    },
}

/// The scenes of a directory (every `*.json` with a `.png` beside it, but
/// the annotations `synth` writes beside them), by name.
pub fn scene_files(dir: &Path) -> Result<Vec<SceneFiles>, EvalError> {
    let io = |source| EvalError::Io {
        path: dir.display().to_string(),
        source,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.extension().and_then(|e| e.to_str()) != Some("json")
            || crate::annotation::files_name_is_annotation(&path)
        {
            continue;
        }
        let image = path.with_extension("png");
        if !image.exists() {
            return Err(EvalError::MissingImage {
                path: path.display().to_string(),
                image: image.display().to_string(),
            });
        }
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        out.push(SceneFiles {
            name,
            image,
            truth: path,
        });
    }
    if out.is_empty() {
        return Err(EvalError::NoScenes {
            path: dir.display().to_string(),
        });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// Reads a ground-truth document.
pub fn read_truth(path: &Path) -> Result<GroundTruth, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let t: GroundTruth = serde_json::from_str(&text).map_err(|e| EvalError::Truth {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    if t.schema != crate::synth::TRUTH_SCHEMA {
        return Err(EvalError::Truth {
            path: path.display().to_string(),
            message: format!(
                "schema {:?}, expected {:?}",
                t.schema,
                crate::synth::TRUTH_SCHEMA
            ),
        });
    }
    Ok(t)
}
