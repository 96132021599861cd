//! The integration tests: one binary, one module per area.

#[cfg(feature = "gige")]
mod gige;
mod live;
mod live_view;
mod service;
