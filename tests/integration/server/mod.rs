//! The TCP/JSON protocol over real TCP on 127.0.0.1: the commands and their
//! errors ([`commands`]), subscriptions ([`subscribe`]), the connection
//! limits ([`limits`]), hostile clients and bad input ([`abuse`]), pictures
//! (`snapshot`: [`snapshot`], their bounds: [`snapshot_limits`]), the
//! published schemas ([`schemas`]), `set_params`' refusals
//! ([`set_params_errors`]), `fibregrasp query` ([`query`]) and the
//! population statistics with the page's histogram data ([`population`]).

mod abuse;
mod commands;
mod limits;
mod population;
mod query;
mod schemas;
mod set_params_errors;
mod snapshot;
mod snapshot_limits;
mod subscribe;
