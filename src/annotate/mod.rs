//! `fibregrasp annotate`: a web page on which a person annotates the images
//! of a directory (`fibregrasp.annotation/1`, [`crate::annotation`]), so
//! that the analysis can be scored against that person on a lab's own
//! frames (`eval --annotations`) and its parameters fitted to them.
//!
//! - [`workspace`]: the directory's images, their annotation files, the
//!   analysis' suggestions, and saving (validated, atomic; images are never
//!   written).
//! - [`suggest`]: the analysis' objects as an annotation to confirm.
//! - [`routes`]: the page and its API, on the service's HTTP listener
//!   ([`crate::http`]: its connection limits, `Host` check and token).
//!
//! The page itself (`assets/`) draws the image with the fibres as
//! polylines, and sends the whole annotation after every change.

pub mod routes;
pub mod suggest;
pub mod workspace;

pub use routes::{router, serve, AnnotateSettings, MAX_BODY_BYTES};
pub use suggest::suggestion;
pub use workspace::{
    FrameFile, ImageProgress, Refused, SaveError, Stored, Version, Workspace, WorkspaceError,
};
