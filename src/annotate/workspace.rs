//! The directory being annotated: its images, their annotations, the
//! analysis' suggestions, and saving what the page sends.
//!
//! Only the images listed when the page starts can be named by a request;
//! a name is looked up in that list, never joined to the directory, so no
//! request reaches a file outside it (or one that is not an image). Images
//! are only ever read; the one file written per image is its annotation,
//! `<stem>.annotation.json` beside it, replaced atomically after the body
//! has been validated as an annotation of that image.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use crate::analysis::analyze;
use crate::analysis::params::AnalysisParams;
use crate::annotation::{self, Annotation, AnnotationError};
use crate::imageio::{read_gray, ImageLimits};

use super::suggest::suggestion;

/// File name extensions (lower-case) of the images the page walks through:
/// those `imageio` reads.
pub const IMAGE_EXTENSIONS: [&str; 9] = [
    "png", "tif", "tiff", "bmp", "pgm", "pnm", "ppm", "jpg", "jpeg",
];

/// One image of the directory.
#[derive(Debug, Clone)]
pub struct FrameFile {
    /// Its file name: how the page and the annotation name it.
    pub name: String,
    /// Where it is.
    pub path: PathBuf,
    /// Width (px), read from its header: what the annotation must say.
    pub width: u32,
    /// Height (px), as `width`.
    pub height: u32,
}

/// How far one image's annotation has got, for the page's progress.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ImageProgress {
    /// The image's file name.
    pub name: String,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// It has an annotation file.
    pub annotated: bool,
    /// The person said every fibre is marked.
    pub complete: bool,
    /// Fibres in the annotation.
    pub fibres: usize,
    /// Of which the person confirmed or marked.
    pub confirmed: usize,
    /// Why its annotation file cannot be used, when it cannot.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Why what the page sent was not saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// Not JSON, or not an annotation document: the field, line and column.
    #[error("{0}")]
    Json(String),
    /// An annotation, but not a valid one of this image.
    #[error("{field}: {message}")]
    Invalid {
        /// The field, e.g. `fibres[3].polyline_px[2]`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// It could not be written.
    #[error(transparent)]
    Write(#[from] AnnotationError),
}

/// Why the directory cannot be annotated.
#[derive(Debug, thiserror::Error)]
pub enum WorkspaceError {
    /// It cannot be listed.
    #[error("{path}: {source}")]
    Io {
        /// The directory.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// It holds no image the page could show.
    #[error("{0}: no image (png, tif, bmp, pgm, jpg) in this directory")]
    NoImages(String),
}

/// The directory, its images and what the analysis suggests for them.
pub struct Workspace {
    /// The directory (for messages).
    dir: PathBuf,
    /// Its images, by name.
    images: Vec<FrameFile>,
    /// The parameters the suggestions are made with (`--config`).
    params: AnalysisParams,
    /// The limits images are read within (`[image]`).
    limits: ImageLimits,
    /// Suggestions already made, by image: an analysis of a full frame takes
    /// a while, and the page may ask twice.
    suggestions: Mutex<HashMap<usize, Arc<Annotation>>>,
    /// One save at a time: two tabs saving one image cannot interleave.
    saving: Mutex<()>,
}

impl Workspace {
    /// Lists the images of `dir`; images whose header cannot be read are
    /// left out and returned with why, for the caller to say.
    pub fn open(
        dir: &Path,
        params: AnalysisParams,
        limits: ImageLimits,
    ) -> Result<(Workspace, Vec<String>), WorkspaceError> {
        let io = |source| WorkspaceError::Io {
            path: dir.display().to_string(),
            source,
        };
        let mut paths = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(io)? {
            let path = entry.map_err(io)?.path();
            let is_image = path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
            if is_image && path.is_file() {
                paths.push(path);
            }
        }
        paths.sort();
        let mut images = Vec::new();
        let mut skipped = Vec::new();
        for path in paths {
            let Some(name) = path.file_name().and_then(|n| n.to_str()).map(str::to_owned) else {
                skipped.push(format!("{}: a file name that is not UTF-8", path.display()));
                continue;
            };
            match header_size(&path, &limits) {
                Ok((width, height)) => images.push(FrameFile {
                    name,
                    path,
                    width,
                    height,
                }),
                Err(why) => skipped.push(format!("{}: {why}", path.display())),
            }
        }
        if images.is_empty() {
            return Err(WorkspaceError::NoImages(dir.display().to_string()));
        }
        let ws = Workspace {
            dir: dir.to_path_buf(),
            images,
            params,
            limits,
            suggestions: Mutex::new(HashMap::new()),
            saving: Mutex::new(()),
        };
        Ok((ws, skipped))
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The images, by name.
    pub fn images(&self) -> &[FrameFile] {
        &self.images
    }

    /// The image called `name`, by its index; `None` for a name not in the
    /// list (`../x.png` among them).
    pub fn find(&self, name: &str) -> Option<usize> {
        self.images.iter().position(|f| f.name == name)
    }

    /// Where image `i`'s annotation is stored.
    pub fn annotation_path(&self, i: usize) -> PathBuf {
        annotation::path_for(&self.images[i].path)
    }

    /// Image `i`'s annotation file, validated against the image; `None`
    /// when there is none yet.
    pub fn stored(&self, i: usize) -> Result<Option<Annotation>, AnnotationError> {
        let f = &self.images[i];
        let path = self.annotation_path(i);
        if !path.exists() {
            return Ok(None);
        }
        annotation::read(&path, Some((f.width, f.height))).map(Some)
    }

    /// What the analysis suggests for image `i` (made once, then kept).
    pub fn suggestion(&self, i: usize) -> Result<Arc<Annotation>, String> {
        if let Some(s) = self.lock_suggestions().get(&i) {
            return Ok(s.clone());
        }
        let f = &self.images[i];
        let image = read_gray(&f.path, &self.limits).map_err(|e| e.to_string())?;
        let made = Arc::new(suggestion(&analyze(&image, &self.params), &f.name));
        self.lock_suggestions().insert(i, made.clone());
        Ok(made)
    }

    fn lock_suggestions(&self) -> std::sync::MutexGuard<'_, HashMap<usize, Arc<Annotation>>> {
        self.suggestions.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Parses `body` as image `i`'s annotation, validates it against the
    /// image, and writes it atomically; returns what was saved.
    pub fn save(&self, i: usize, body: &[u8]) -> Result<Annotation, SaveError> {
        let a = parse(body)?;
        let f = &self.images[i];
        if a.image != f.name {
            return Err(SaveError::Invalid {
                field: "image".into(),
                message: format!("{:?}, but this is the annotation of {:?}", a.image, f.name),
            });
        }
        annotation::validate(&a, Some((f.width, f.height)))
            .map_err(|(field, message)| SaveError::Invalid { field, message })?;
        let _one = self.saving.lock().unwrap_or_else(|p| p.into_inner());
        annotation::write(&self.annotation_path(i), &a)?;
        Ok(a)
    }

    /// How far image `i` has got.
    pub fn progress(&self, i: usize) -> ImageProgress {
        let f = &self.images[i];
        let mut p = ImageProgress {
            name: f.name.clone(),
            width: f.width,
            height: f.height,
            annotated: false,
            complete: false,
            fibres: 0,
            confirmed: 0,
            error: None,
        };
        match self.stored(i) {
            Ok(Some(a)) => {
                p.annotated = true;
                p.complete = a.complete;
                p.fibres = a.fibres.len();
                p.confirmed = a.fibres.iter().filter(|f| f.is_confirmed()).count();
            }
            Ok(None) => {}
            Err(e) => {
                p.annotated = true;
                p.error = Some(e.to_string());
            }
        }
        p
    }

    /// Where to resume: the first image whose annotation is not complete
    /// (the first image when all are).
    pub fn resume(progress: &[ImageProgress]) -> usize {
        progress.iter().position(|p| !p.complete).unwrap_or(0)
    }
}

/// An annotation document from the page's bytes; errors name the field
/// (`fibres[2].status`), line and column.
pub fn parse(body: &[u8]) -> Result<Annotation, SaveError> {
    let de = &mut serde_json::Deserializer::from_slice(body);
    serde_path_to_error::deserialize::<_, Annotation>(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path == "." || path.is_empty() {
            SaveError::Json(inner.to_string())
        } else {
            SaveError::Json(format!("{path}: {inner}"))
        }
    })
}

/// An image's size from its header, within `limits`.
fn header_size(path: &Path, limits: &ImageLimits) -> Result<(u32, u32), String> {
    let (w, h) = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| e.to_string())?
        .into_dimensions()
        .map_err(|e| format!("cannot read its header: {e}"))?;
    if w > limits.max_width || h > limits.max_height {
        return Err(format!(
            "{w}×{h} is larger than [image] max_width × max_height ({}×{})",
            limits.max_width, limits.max_height
        ));
    }
    Ok((w, h))
}
