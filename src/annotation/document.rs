//! The annotation document (`fibregrasp.annotation/1`): its types as
//! stored, where it is stored, and reading, validating and writing it.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::contract::Status;

/// The schema tag of an annotation document.
pub const ANNOTATION_SCHEMA: &str = "fibregrasp.annotation/1";

/// The file name suffix that marks an annotation: `<image>.annotation.json`
/// (and, as written before, `<stem>.annotation.json`).
pub const ANNOTATION_SUFFIX: &str = ".annotation.json";

/// One image's annotation, as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Annotation {
    /// Always [`ANNOTATION_SCHEMA`]; another value is refused, so a future
    /// format is never read as this one.
    pub schema: String,
    /// The image's file name, relative to the annotation file: the
    /// annotation travels with its image.
    pub image: String,
    /// The image's width (px): an annotation made on another image (or a
    /// crop) must not be scored against this one.
    pub width: u32,
    /// The image's height (px), as `width`.
    pub height: u32,
    /// The calibration the person worked with (µm per px), when known: the
    /// grasp point distances of `eval` are in µm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub um_per_px: Option<f64>,
    /// Who annotated (initials): agreement between people is a figure too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub annotator: Option<String>,
    /// Every fibre of 1 mm or more in the region of interest is marked:
    /// only then does a fibre the analysis did not find count as missed.
    pub complete: bool,
    /// One entry per fibre, fines optional.
    pub fibres: Vec<AnnotatedFibre>,
    /// Fields this version does not know, kept when the file is rewritten.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// One fibre as the person marked it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnnotatedFibre {
    /// Unique within the file: cases and the annotation page name it.
    pub id: u32,
    /// Along the fibre's axis, tip to tip, pixel centres on whole numbers;
    /// as many vertices as the person placed (matching resamples it).
    pub polyline_px: Vec<[f64; 2]>,
    /// The person's judgement.
    pub status: Judgement,
    /// The two points the person would grasp, for `graspable`; else none.
    pub grasp_px: Option<[[f64; 2]; 2]>,
    /// Fibres that touch or cross share a group, so that two touching fibres
    /// reported as one object are not "fused"; none for a fibre touching no
    /// other.
    pub group: Option<u32>,
    /// The person calls it a fine (a fragment, not counted among the fibres
    /// of 1 mm or more); absent, it is judged by the polyline's length
    /// ([`FINE_BELOW_UM`](super::FINE_BELOW_UM)). An addition to the shared format: synthetic
    /// truth says it of every fragment it drew, whatever its length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fine: Option<bool>,
    /// `false` for a fibre the annotation page suggested from the analysis
    /// and the person has not yet confirmed or corrected (its status and
    /// grasp points are the algorithm's, not a person's); absent or `true`
    /// for a fibre the person marked. An addition to the shared format: the
    /// page's progress counts the confirmed ones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confirmed: Option<bool>,
    /// Fields this version does not know, kept when the file is rewritten.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

impl AnnotatedFibre {
    /// Whether a person marked it (not an unconfirmed suggestion).
    pub fn is_confirmed(&self) -> bool {
        self.confirmed != Some(false)
    }
}

/// What the person says a fibre is: one of the contract's statuses, or
/// `not_object` (not to be considered: touching the ring or the border,
/// outside it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Judgement {
    /// An object of the analysis with this status.
    Object(Status),
    /// Not an object of the analysis.
    NotObject,
}

impl Judgement {
    /// The code as written in the file.
    pub fn as_str(self) -> &'static str {
        match self {
            Judgement::Object(s) => s.as_str(),
            Judgement::NotObject => "not_object",
        }
    }

    /// Reads a code; `None` for an unknown one.
    pub fn parse(code: &str) -> Option<Judgement> {
        if code == "not_object" {
            return Some(Judgement::NotObject);
        }
        Status::ALL
            .into_iter()
            .find(|s| s.as_str() == code)
            .map(Judgement::Object)
    }

    /// Every code, for error messages.
    pub fn codes() -> Vec<&'static str> {
        Status::ALL
            .iter()
            .map(|s| s.as_str())
            .chain(["not_object"])
            .collect()
    }
}

impl Serialize for Judgement {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for Judgement {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let code = String::deserialize(d)?;
        Judgement::parse(&code).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "unknown status {code:?}, expected one of {}",
                Judgement::codes().join(", ")
            ))
        })
    }
}

/// Why an annotation cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum AnnotationError {
    /// The file (or its directory) cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not an annotation document, or a field of the wrong kind.
    #[error("{path}: {message}")]
    Parse {
        /// The path.
        path: String,
        /// The parser's message (it names the field, line and column).
        message: String,
    },
    /// A field whose value does not fit the image or the format.
    #[error("{path}: {field}: {message}")]
    Invalid {
        /// The path.
        path: String,
        /// The field, e.g. `fibres[3].polyline_px[2]`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

/// Where the annotation of `image` is stored: `<stem>.annotation.json`
/// beside it, as the shared format fixes it. Two images of one stem (`x.png`
/// and `x.tif`) would share that file: they are refused
/// ([`shared_annotations`](super::shared_annotations)).
pub fn path_for(image: &Path) -> PathBuf {
    let stem = image
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    image.with_file_name(format!("{stem}{ANNOTATION_SUFFIX}"))
}

/// Reads and validates an annotation file, with the size of its image
/// (`None` to check the document alone). Only a regular file is read, and
/// never with a blocking open ([`read_regular`](super::read_regular)).
pub fn read(path: &Path, image_size: Option<(u32, u32)>) -> Result<Annotation, AnnotationError> {
    let name = path.display().to_string();
    let text =
        super::regular::read_regular(path, super::bounds::MAX_FILE_BYTES).map_err(|source| {
            AnnotationError::Io {
                path: name.clone(),
                source,
            }
        })?;
    parse_bytes(&name, &text, image_size)
}

/// Parses and validates the bytes of the annotation file `name` (as [`read`]).
pub fn parse_bytes(
    name: &str,
    text: &[u8],
    image_size: Option<(u32, u32)>,
) -> Result<Annotation, AnnotationError> {
    let name = name.to_string();
    let a: Annotation = serde_json::from_slice(text).map_err(|e| AnnotationError::Parse {
        path: name.clone(),
        message: e.to_string(),
    })?;
    validate(&a, image_size).map_err(|(field, message)| AnnotationError::Invalid {
        path: name,
        field,
        message,
    })?;
    Ok(a)
}

/// Writes an annotation atomically (a temporary file beside it, synced, then
/// renamed over it), so that a crash never leaves half a file.
pub fn write(path: &Path, a: &Annotation) -> Result<(), AnnotationError> {
    let text = to_bytes(a);
    crate::atomic_write::write_atomically(path, &text).map_err(|source| AnnotationError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// The bytes of an annotation file: the document, pretty-printed, and a
/// newline.
pub fn to_bytes(a: &Annotation) -> Vec<u8> {
    let mut text = serde_json::to_vec_pretty(a).expect("an annotation serialises");
    text.push(b'\n');
    text
}

/// Checks a parsed annotation: the schema, the size against the image's,
/// unique ids, polylines of two or more finite vertices inside the frame
/// within the [`Bounds`](super::Bounds) of the image's size,
/// grasp points for `graspable` only, inside the frame. The error is the
/// field and what is wrong.
///
/// ```
/// use fibregrasp::annotation::{validate, Annotation};
/// let text = r#"{"schema": "fibregrasp.annotation/1", "image": "a.png",
///   "width": 100, "height": 80, "complete": true, "fibres": [
///   {"id": 0, "polyline_px": [[10, 10], [120, 10]], "status": "too_short",
///    "grasp_px": null, "group": null}]}"#;
/// let a: Annotation = serde_json::from_str(text).unwrap();
/// let (field, message) = validate(&a, Some((100, 80))).unwrap_err();
/// assert_eq!(field, "fibres[0].polyline_px[1]");
/// assert!(message.contains("outside the 100×80 image"), "{message}");
/// ```
pub fn validate(a: &Annotation, image_size: Option<(u32, u32)>) -> Result<(), (String, String)> {
    let err = |field: String, message: String| Err((field, message));
    if a.schema != ANNOTATION_SCHEMA {
        return err(
            "schema".into(),
            format!("{:?}, expected {ANNOTATION_SCHEMA:?}", a.schema),
        );
    }
    if let Some((w, h)) = image_size {
        if (a.width, a.height) != (w, h) {
            return err(
                "width, height".into(),
                format!(
                    "the annotation is of a {}×{} image, {} is {w}×{h}",
                    a.width, a.height, a.image
                ),
            );
        }
    }
    if a.width == 0 || a.height == 0 {
        return err("width, height".into(), "an empty image".into());
    }
    if let Some(s) = a.um_per_px {
        if !(s.is_finite() && s > 0.0) {
            return err("um_per_px".into(), format!("{s}: must be above 0"));
        }
    }
    let inside = |p: [f64; 2]| {
        p[0].is_finite()
            && p[1].is_finite()
            && p[0] >= -0.5
            && p[1] >= -0.5
            && p[0] <= a.width as f64 - 0.5
            && p[1] <= a.height as f64 - 0.5
    };
    let outside = |p: [f64; 2]| {
        format!(
            "[{}, {}] is outside the {}×{} image",
            p[0], p[1], a.width, a.height
        )
    };
    let bounds = super::bounds::Bounds::of(a.width, a.height);
    let size = format!("a {}×{} image", a.width, a.height);
    if a.fibres.len() as u64 > bounds.fibres {
        return err(
            "fibres".into(),
            format!(
                "{} fibres; at most {} for {size} (one per px of its width + height)",
                a.fibres.len(),
                bounds.fibres
            ),
        );
    }
    let (mut total_vertices, mut total_length) = (0u64, 0.0);
    let mut ids = std::collections::HashSet::new();
    for (i, f) in a.fibres.iter().enumerate() {
        if !ids.insert(f.id) {
            return err(format!("fibres[{i}].id"), format!("{} is used twice", f.id));
        }
        if f.polyline_px.len() < 2 {
            return err(
                format!("fibres[{i}].polyline_px"),
                format!(
                    "{} vertices; a fibre needs two or more",
                    f.polyline_px.len()
                ),
            );
        }
        let vertices = f.polyline_px.len() as u64;
        if vertices > bounds.fibre_vertices {
            return err(
                format!("fibres[{i}].polyline_px"),
                format!(
                    "fibre {}: {vertices} vertices; at most {} for {size} (two per px of its width + height)",
                    f.id, bounds.fibre_vertices
                ),
            );
        }
        for (k, &p) in f.polyline_px.iter().enumerate() {
            if !inside(p) {
                return err(format!("fibres[{i}].polyline_px[{k}]"), outside(p));
            }
        }
        let length: f64 = f
            .polyline_px
            .windows(2)
            .map(|w| crate::geom::dist(w[0], w[1]))
            .sum();
        if length > bounds.fibre_length_px {
            return err(
                format!("fibres[{i}].polyline_px"),
                format!(
                    "fibre {}: {length:.0} px long; at most {:.0} px for {size} (twice its width + height)",
                    f.id, bounds.fibre_length_px
                ),
            );
        }
        total_vertices += vertices;
        total_length += length;
        if total_vertices > bounds.total_vertices || total_length > bounds.total_length_px {
            return err(
                format!("fibres[{i}].polyline_px"),
                format!(
                    "fibre {}: with it the polylines have {total_vertices} vertices and {total_length:.0} px; \
                     at most {} vertices and {:.0} px together for {size} (32 per px of its width + height)",
                    f.id, bounds.total_vertices, bounds.total_length_px
                ),
            );
        }
        match (f.status, &f.grasp_px) {
            (Judgement::Object(Status::Graspable), Some(g)) => {
                for (k, &p) in g.iter().enumerate() {
                    if !inside(p) {
                        return err(format!("fibres[{i}].grasp_px[{k}]"), outside(p));
                    }
                }
            }
            (Judgement::Object(Status::Graspable), None) => {}
            (s, Some(_)) => {
                return err(
                    format!("fibres[{i}].grasp_px"),
                    format!(
                        "grasp points on a fibre that is {}; only graspable fibres have them",
                        s.as_str()
                    ),
                );
            }
            (_, None) => {}
        }
    }
    Ok(())
}

/// Whether a file's name marks it as an annotation (`*.annotation.json`).
pub fn files_name_is_annotation(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.ends_with(ANNOTATION_SUFFIX))
}

/// The annotations of a directory: every `*.annotation.json`, by name.
pub fn files(dir: &Path) -> Result<Vec<PathBuf>, AnnotationError> {
    let io = |source| AnnotationError::Io {
        path: dir.display().to_string(),
        source,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if files_name_is_annotation(&path) {
            out.push(path);
        }
    }
    out.sort();
    Ok(out)
}
