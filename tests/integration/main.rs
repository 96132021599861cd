//! The integration tests: one binary, one module per area.

#[cfg(feature = "gige")]
mod gige;
mod properties;
mod synth_eval;
