//! A person's annotation of one image (`fibregrasp.annotation/1`, the
//! shared `annotation.md`): fibres as polylines in image coordinates, the
//! person's status, grasp points and touch groups, independent of any
//! version of the analysis.
//!
//! - [`Annotation`] is the document as stored beside its image
//!   (`<stem>.annotation.json`, [`path_for`], as the shared format fixes
//!   it); unknown fields are kept (`extra`), so a tool that rewrites the
//!   file loses nothing.
//! - `shared.rs`: images of one stem, which would share one annotation
//!   file, found so that they are refused ([`shared_annotations`]).
//! - `bounds.rs`: how much one annotation may hold ([`Bounds`]), relative
//!   to its image's size.
//! - `regular.rs`: files opened without blocking, and only when regular
//!   ([`open_regular`]).
//! - [`read`] parses and validates it against its image ([`validate`]):
//!   size, statuses, polylines inside the frame, grasp points where they
//!   belong; every error names the file and the field.
//! - `document.rs` holds the document's types, its reading and its
//!   validation.
//! - `truth.rs` converts synthetic ground truth into an annotation (what
//!   `synth` writes) and an annotation into the truth `eval` compares with.

mod bounds;
mod document;
mod regular;
mod shared;
mod truth;

pub use bounds::{
    Bounds, FIBRES_PER_PX, FIBRE_LENGTH_PER_PX, FIBRE_VERTICES_PER_PX, MAX_FILE_BYTES,
    TOTAL_LENGTH_PER_PX, TOTAL_VERTICES_PER_PX,
};
pub use document::{
    files, files_name_is_annotation, parse_bytes, path_for, read, to_bytes, validate, write,
    AnnotatedFibre, Annotation, AnnotationError, Judgement, ANNOTATION_SCHEMA, ANNOTATION_SUFFIX,
};
pub use regular::{kind_of, open_regular, read_regular};
pub use shared::{shared_annotations, shared_reason};
pub use truth::{from_truth, polyline_length_and_curl, to_truth, FINE_BELOW_UM};

#[cfg(test)]
mod tests;
