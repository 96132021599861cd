//! The reader of a command's options (the request without `cmd` and
//! `token`): every error names the command and the option.

use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::protocol::error::CmdError;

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
