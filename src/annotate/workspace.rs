//! The directory being annotated: its images, their annotations, the
//! analysis' suggestions, and saving what the page sends.
//!
//! Only the images listed when the page starts can be named by a request;
//! a name is looked up in that list, never joined to the directory, so no
//! request reaches a file outside it (or one that is not an image). Images
//! are only ever read, and only when they are regular files (opened
//! without blocking, [`annotation::open_regular`]; anything else is listed
//! as refused, with why); the one file written per image is its
//! annotation, `<stem>.annotation.json` beside it
//! ([`annotation::path_for`], the shared format's name), replaced
//! atomically after the body has been validated as an annotation of that
//! image and checked to be made from the file's current [`Version`].
//! Two images of one stem (`x.png` and `x.tif`) would share that file: both
//! are refused, each naming the other, and their annotation is never
//! opened nor written ([`annotation::shared_annotations`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use crate::analysis::analyze_with_centrelines;
use crate::analysis::params::AnalysisParams;
use crate::annotation::{self, Annotation, AnnotationError};
use crate::imageio::{read_gray_file, ImageLimits};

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

/// A directory entry with an image's name that the page does not show.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Refused {
    /// Its file name.
    pub name: String,
    /// Why: not a regular file (a FIFO, a device...), a header that cannot
    /// be read, larger than `[image]` allows, another image of its stem
    /// (which would share its annotation file).
    pub reason: String,
}

/// The version of an image's annotation file: a digest of its bytes
/// (FNV-1a, 64 bits), or `none` while it has no file. Sent as the `ETag`
/// of `GET /api/annotations/{name}` and asked back in the `If-Match` of its
/// `PUT`, so that a save made from an older version is refused instead of
/// overwriting what another tab saved since.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Version(String);

impl Version {
    /// The version of an image without an annotation file.
    pub fn none() -> Version {
        Version("none".into())
    }

    /// The version of a file holding `bytes`.
    ///
    /// ```
    /// use fibregrasp::annotate::Version;
    /// assert_eq!(Version::of(b"{}"), Version::of(b"{}"));
    /// assert_ne!(Version::of(b"{}"), Version::of(b"{ }"));
    /// assert_eq!(Version::none().etag(), "\"none\"");
    /// ```
    pub fn of(bytes: &[u8]) -> Version {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        Version(format!("{:x}-{h:016x}", bytes.len()))
    }

    /// As an entity tag, quoted: `"1f3-…"`.
    pub fn etag(&self) -> String {
        format!("\"{}\"", self.0)
    }

    /// As the page's documents carry it, unquoted.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether an `If-Match` header's value names this version: one of its
    /// comma-separated entity tags (quoted or not), or `*` (whatever the
    /// file holds).
    pub fn matches(&self, if_match: &str) -> bool {
        if_match
            .split(',')
            .map(str::trim)
            .any(|t| t == "*" || t.trim_start_matches("W/").trim_matches('"') == self.0)
    }
}

/// An image's annotation file as read, with its version.
#[derive(Debug, Clone)]
pub struct Stored {
    /// The document.
    pub annotation: Annotation,
    /// The version it was read at.
    pub version: Version,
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
    /// The save did not say which version it was made from (`If-Match`).
    #[error("a save must say which version of the annotation it was made from: send the ETag of GET /api/annotations/{0} as If-Match")]
    VersionRequired(String),
    /// The file changed since the version the save was made from: nothing
    /// was written; the current document is returned to reload or merge.
    #[error("the annotation of {image} was saved elsewhere (another tab or person) since version {sent}; it is now at version {}: reload it or merge, nothing was written", current.as_str())]
    Stale {
        /// The image.
        image: String,
        /// The version the save was made from.
        sent: String,
        /// The file's version now.
        current: Version,
        /// The file's document now (`None`: the file was removed).
        annotation: Option<Box<Annotation>>,
    },
    /// The current file cannot be read, so the save cannot be checked
    /// against it: the person fixes or removes it first.
    #[error("{0}")]
    Unreadable(AnnotationError),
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
    /// The entries with an image's name that are not shown, by name.
    refused: Vec<Refused>,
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
    /// Lists the images of `dir`; entries with an image's name that are no
    /// regular file, or whose header cannot be read, are left out and
    /// returned with why, for the caller to say (and listed as refused by
    /// [`Workspace::refused`]).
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
            if is_image {
                paths.push(path);
            }
        }
        paths.sort();
        let shared = annotation::shared_annotations(&paths);
        let mut images = Vec::new();
        let mut skipped = Vec::new();
        let mut refused = Vec::new();
        for path in paths {
            let Some(name) = path.file_name().and_then(|n| n.to_str()).map(str::to_owned) else {
                skipped.push(format!("{}: a file name that is not UTF-8", path.display()));
                continue;
            };
            if let Some(others) = shared.get(&annotation::path_for(&path)) {
                let why = annotation::shared_reason(&path, others);
                skipped.push(format!("{}: {why}", path.display()));
                refused.push(Refused { name, reason: why });
                continue;
            }
            match header_size(&path, &limits) {
                Ok((width, height)) => images.push(FrameFile {
                    name,
                    path,
                    width,
                    height,
                }),
                Err(why) => {
                    skipped.push(format!("{}: {why}", path.display()));
                    refused.push(Refused { name, reason: why });
                }
            }
        }
        if images.is_empty() {
            return Err(WorkspaceError::NoImages(dir.display().to_string()));
        }
        let ws = Workspace {
            dir: dir.to_path_buf(),
            images,
            refused,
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

    /// The entries with an image's name that are not shown, with why.
    pub fn refused(&self) -> &[Refused] {
        &self.refused
    }

    /// The image called `name`, by its index; `None` for a name not in the
    /// list (`../x.png` among them).
    pub fn find(&self, name: &str) -> Option<usize> {
        self.images.iter().position(|f| f.name == name)
    }

    /// Where image `i`'s annotation is written.
    pub fn annotation_path(&self, i: usize) -> PathBuf {
        annotation::path_for(&self.images[i].path)
    }

    /// Image `i`'s annotation file, validated against the image, with its
    /// version; `None` when there is none yet.
    pub fn stored(&self, i: usize) -> Result<Option<Stored>, AnnotationError> {
        let f = &self.images[i];
        let Some((path, bytes)) = self.stored_bytes(i)? else {
            return Ok(None);
        };
        let annotation = annotation::parse_bytes(
            &path.display().to_string(),
            &bytes,
            Some((f.width, f.height)),
        )?;
        Ok(Some(Stored {
            annotation,
            version: Version::of(&bytes),
        }))
    }

    /// Whether image `i` has an annotation file (whatever kind of file).
    pub fn has_file(&self, i: usize) -> bool {
        std::fs::symlink_metadata(self.annotation_path(i)).is_ok()
    }

    /// The bytes of image `i`'s annotation file and where it is; `None`
    /// when it has none. Only a regular file is read, never blocking.
    fn stored_bytes(&self, i: usize) -> Result<Option<(PathBuf, Vec<u8>)>, AnnotationError> {
        let path = self.annotation_path(i);
        match annotation::read_regular(&path, annotation::MAX_FILE_BYTES) {
            Ok(bytes) => Ok(Some((path, bytes))),
            // Removed between the look and the read.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(AnnotationError::Io {
                path: path.display().to_string(),
                source,
            }),
        }
    }

    /// The version of image `i`'s annotation file now.
    pub fn version(&self, i: usize) -> Result<Version, AnnotationError> {
        Ok(self
            .stored_bytes(i)?
            .map_or_else(Version::none, |(_, b)| Version::of(&b)))
    }

    /// What the analysis suggests for image `i` (made once, then kept).
    pub fn suggestion(&self, i: usize) -> Result<Arc<Annotation>, String> {
        if let Some(s) = self.lock_suggestions().get(&i) {
            return Ok(s.clone());
        }
        let f = &self.images[i];
        let file =
            annotation::open_regular(&f.path).map_err(|e| format!("{}: {e}", f.path.display()))?;
        let image = read_gray_file(file, &f.path.display().to_string(), &self.limits)
            .map_err(|e| e.to_string())?;
        let (result, centrelines) = analyze_with_centrelines(&image, &self.params);
        let made = Arc::new(suggestion(&result, &centrelines, &f.name));
        self.lock_suggestions().insert(i, made.clone());
        Ok(made)
    }

    fn lock_suggestions(&self) -> std::sync::MutexGuard<'_, HashMap<usize, Arc<Annotation>>> {
        self.suggestions.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Parses `body` as image `i`'s annotation, validates it against the
    /// image, checks that it was made from the file's current version
    /// (`if_match`, the `If-Match` header), and writes it atomically;
    /// returns what was saved and its version.
    pub fn save(
        &self,
        i: usize,
        body: &[u8],
        if_match: Option<&str>,
    ) -> Result<(Annotation, Version), SaveError> {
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
        let Some(sent) = if_match else {
            return Err(SaveError::VersionRequired(f.name.clone()));
        };
        // The check and the write under one lock: two tabs' saves cannot
        // both pass the check of one version.
        let _one = self.saving.lock().unwrap_or_else(|p| p.into_inner());
        let current = self.version(i).map_err(SaveError::Unreadable)?;
        if !current.matches(sent) {
            let annotation = match self.stored(i) {
                Ok(s) => s.map(|s| Box::new(s.annotation)),
                Err(e) => return Err(SaveError::Unreadable(e)),
            };
            return Err(SaveError::Stale {
                image: f.name.clone(),
                sent: sent.trim().trim_matches('"').to_string(),
                current,
                annotation,
            });
        }
        let bytes = annotation::to_bytes(&a);
        crate::atomic_write::write_atomically(&self.annotation_path(i), &bytes).map_err(
            |source| AnnotationError::Io {
                path: self.annotation_path(i).display().to_string(),
                source,
            },
        )?;
        Ok((a, Version::of(&bytes)))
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
            Ok(Some(Stored { annotation: a, .. })) => {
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

/// An image's size from its header, within `limits`; only a regular file
/// is read, opened without blocking.
fn header_size(path: &Path, limits: &ImageLimits) -> Result<(u32, u32), String> {
    let file = annotation::open_regular(path).map_err(|e| e.to_string())?;
    let (w, h) = image::ImageReader::new(std::io::BufReader::new(file))
        .with_guessed_format()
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
