//! The TCP/JSON protocol over real TCP on 127.0.0.1.

mod abuse;
mod commands;
mod limits;
mod query;
mod schemas;
pub mod snapshot;
mod snapshot_limits;
