//! `fibregrasp serve` as a process.

mod logging;
mod replay_files;
mod startup;
