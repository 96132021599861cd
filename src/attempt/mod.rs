//! Grasp attempts and their outcome: did the grippers lift the fibre?
//!
//! The bench announces an attempt on a tracked fibre; the fibre's pose as
//! last seen is kept ([`Attempt`]), with the tracks near it. When the
//! grippers have left, the settle frames are compared with that pose
//! ([`classify`](mod@classify), on the median of the frames): the scene's own motion since the begin (drift,
//! turns of the table) is taken out — fitted to the other fibres seen then
//! and now, or as the tracker composed it frame by frame — then
//! - `lifted`: the target is gone — neither its track nor a fibre of its
//!   size that lost its track is found within `search_um` of its place;
//! - `not_lifted`: it is there, within `tolerance_um` and `tolerance_deg`;
//! - `moved`: it is there but displaced or turned beyond them;
//!
//! and the neighbours that moved beyond the tolerances are `disturbed`.
//!
//! Like the tracker, this is a pure library (poses and results in, an
//! outcome out); the only I/O is the attempts' log ([`log`], its lines and
//! what it says when read back in [`line`](mod@line)).

pub mod append;
pub mod classify;
pub mod history;
pub mod line;
pub mod log;
mod open;
mod outcome;
pub mod params;
mod pose;
pub mod sequence;

pub use classify::{classify, judge, sight, Classified, SettleView};
pub use history::MorphologyHistory;
pub use line::{BeginLine, LogLine, LostLine, Recovered};
pub use log::{AttemptLog, LogError};
pub use open::{nearby_tracks, Attempt, NearbyTrack};
pub use outcome::{Disturbed, Finished, Found, Outcome};
pub use params::AttemptParams;
pub use pose::{middle_px, shape_of, Pose};
