//! The integration tests: one binary, one module per area.

#[cfg(feature = "gige")]
mod gige;
mod synth_eval;
mod track;
