//! What every answer line has, typed: `"ok"` — `true` for an answer,
//! `false` for an error — and the few fixed words some answers carry
//! (`"applies_from": "next frame"`, `"format": "png"`).
//!
//! A client tells an answer from an error by `ok` before reading anything
//! else, so it is a constant of each answer's type, not a `bool` a command
//! could get wrong; and the schemas in `docs/schema` say `"const": true`.

use std::borrow::Cow;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::{Serialize, Serializer};

/// The JSON `true` or `false` that is always `B`: `ok` of an answer
/// (`Always<true>`) or of an error (`Always<false>`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Always<const B: bool>;

impl<const B: bool> Serialize for Always<B> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bool(B)
    }
}

impl<const B: bool> JsonSchema for Always<B> {
    fn inline_schema() -> bool {
        true
    }

    fn schema_name() -> Cow<'static, str> {
        let name = if B { "True" } else { "False" };
        name.into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({ "type": "boolean", "const": B })
    }
}

/// When a change takes effect: `"next frame"` (a frame being analysed
/// keeps what it started with).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, JsonSchema)]
pub enum AppliesFrom {
    /// From the next frame analysed.
    #[default]
    #[serde(rename = "next frame")]
    NextFrame,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_are_written_as_their_values() {
        assert_eq!(serde_json::to_string(&Always::<true>).unwrap(), "true");
        assert_eq!(serde_json::to_string(&Always::<false>).unwrap(), "false");
        assert_eq!(
            serde_json::to_string(&AppliesFrom::NextFrame).unwrap(),
            "\"next frame\""
        );
        let schema = schemars::schema_for!(Always<false>);
        assert_eq!(schema.get("const"), Some(&serde_json::json!(false)));
    }
}
