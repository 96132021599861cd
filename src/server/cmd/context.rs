//! What every command may use, and the reader of a command's options: the
//! commands' shared ground, so that no command file imports the list of
//! commands.

use std::sync::Arc;

use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::hub::Hub;
use crate::pictures::Pictures;
use crate::server::error::CmdError;
use crate::server::response::Responses;
use crate::server::ServerSettings;

/// What every command may use.
pub struct Context {
    /// Results, status, parameters, the tracker.
    pub hub: Arc<Hub>,
    /// The wire format of results and status, shared with the web page.
    pub responses: Arc<Responses>,
    /// Limits and timeouts.
    pub settings: ServerSettings,
    /// Pictures of the latest frame, shared with the web page.
    pub pictures: Arc<Pictures>,
}

/// Deserialises a command's options (the request without `cmd`), naming bad ones.
pub fn options<T: DeserializeOwned>(name: &str, rest: Map<String, Value>) -> Result<T, CmdError> {
    serde_json::from_value(Value::Object(rest))
        .map_err(|e| CmdError::bad_request(format!("{name}: {e}")))
}

/// Deserialises the value of option `key` of command `name`, naming both.
pub fn option<T: DeserializeOwned>(name: &str, key: &str, v: Value) -> Result<T, CmdError> {
    serde_json::from_value(v).map_err(|e| CmdError::bad_request(format!("{name}: `{key}`: {e}")))
}

/// The error for an option command `name` does not know, listing the known.
pub fn unknown_option(name: &str, other: &str, known: &[&str]) -> CmdError {
    CmdError::bad_request(format!(
        "{name}: unknown option `{other}`; known: {}",
        known.join(", ")
    ))
}
