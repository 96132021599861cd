//! The tracker.

mod analysis;
mod demo;
