//! A person's annotation of one image (`fibregrasp.annotation/1`, the
//! shared `annotation.md`): fibres as polylines in image coordinates, the
//! person's status, grasp points and touch groups, independent of any
//! version of the analysis.
//!
//! - [`Annotation`] is the document as stored beside its image
//!   (`<stem>.annotation.json`); unknown fields are kept (`extra`), so a tool
//!   that rewrites the file loses nothing.
//! - [`read`] parses and validates it against its image ([`validate`]):
//!   size, statuses, polylines inside the frame, grasp points where they
//!   belong; every error names the file and the field.
//! - `document.rs` holds the document's types, its reading and its
//!   validation.
//! - `truth.rs` converts synthetic ground truth into an annotation (what
//!   `synth` writes) and an annotation into the truth `eval` compares with.

mod document;
mod truth;

pub use document::{
    files, files_name_is_annotation, path_for, read, validate, write, AnnotatedFibre, Annotation,
    AnnotationError, Judgement, ANNOTATION_SCHEMA, ANNOTATION_SUFFIX,
};
pub use truth::{from_truth, to_truth, FINE_BELOW_UM};

#[cfg(test)]
mod tests;
