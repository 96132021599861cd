//! The paper's evaluation (section 4) against synthetic ground truth:
//! fibre detection and overlap detection as Table 2, graspability as Table 6
//! (against the oracle instead of a human), grasp points, length and curl,
//! and the rotation study of Fig. 7 and Table 4.
//!
//! A scene is evaluated ([`evaluate_scene`], `evaluate.rs`) into a [`Tally`]
//! (`tally.rs`); tallies of many scenes are merged and summarised in a
//! [`Report`] (`report.rs`), which also checks the project's targets. The
//! scenes are found and their truth read by `scenes.rs` ([`scene_files`],
//! [`read_truth`]); a set of images with their truth, scenes or annotated
//! images, is loaded as [`Sample`]s by `set.rs`. The matching rules are in
//! [`matching`]. The fibre analysts' morphology (kinks, curl index,
//! L_l) is scored in [`morphology`].

mod evaluate;
pub mod matching;
pub mod metrics;
pub mod morphology;
mod report;
pub mod rotation;
mod scenes;
pub mod separable;
mod set;
mod tally;

pub use evaluate::evaluate_scene;
pub use report::{
    count, Decision, Detection, Report, RingFit, Rotation, Strictness, TargetCheck, REPORT_SCHEMA,
};
pub use scenes::{read_truth, scene_files, EvalError, SceneFiles};
pub use set::{
    annotation_files, annotation_sample, load_annotations, load_scenes, scene_sample, score_sample,
    Sample,
};
pub use tally::{
    paired_distances, tally_rotation, tally_scene, Case, CaseKind, RotationTally, Tally,
    FAR_GRASP_UM, LENGTH_OFF_PCT,
};
