//! A request line's JSON, read strictly: an object that names a key twice is
//! refused, at any depth.
//!
//! `serde_json::Value` keeps the last of two equal keys, so
//! `{"token":"bad","token":"<right>"}` would pass a check that looked at
//! the first while the server used the last (or the other way round in
//! another reader). A request is short and read once, so the check is a
//! visitor that builds the same `Value` and stops at the first repeat.
//!
//! ```
//! use fibregrasp::server::cmd::strict_json::parse;
//! assert!(parse(r#"{"cmd":"status","nested":{"a":1,"b":[{"a":2}]}}"#).is_ok());
//! let e = parse(r#"{"cmd":"status","cmd":"latest"}"#).unwrap_err();
//! assert!(e.to_string().contains("duplicate key `cmd`"), "{e}");
//! assert!(parse(r#"{"p":{"x":1,"x":2}}"#).is_err());
//! ```

use std::fmt;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Number, Value};

/// Parses one JSON text (and nothing after it but white space), refusing
/// objects with a key given twice. The error says where, as serde_json's do.
pub fn parse(text: &str) -> Result<Value, serde_json::Error> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value = Strict::deserialize(&mut de)?.0;
    de.end()?;
    Ok(value)
}

/// A `Value` read with duplicate keys refused.
struct Strict(Value);

impl<'de> Deserialize<'de> for Strict {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(StrictVisitor).map(Strict)
    }
}

/// Builds the `Value` as serde_json's own visitor does, checking keys.
struct StrictVisitor;

impl<'de> Visitor<'de> for StrictVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::Number(v.into()))
    }

    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(Number::from_f64(v).map_or(Value::Null, Value::Number))
    }

    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_owned()))
    }

    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }

    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(Strict(v)) = seq.next_element()? {
            items.push(v);
        }
        Ok(Value::Array(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut obj = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if obj.contains_key(&key) {
                return Err(de::Error::custom(format_args!(
                    "duplicate key `{}`",
                    shortened(&key, 64)
                )));
            }
            let Strict(v) = map.next_value()?;
            obj.insert(key, v);
        }
        Ok(Value::Object(obj))
    }
}

/// `text` cut to at most `max` characters, with `…` where it was cut: for
/// messages that echo what a client sent.
///
/// ```
/// use fibregrasp::server::cmd::strict_json::shortened;
/// assert_eq!(shortened("status", 64), "status");
/// assert_eq!(shortened("abcdef", 3), "abc…");
/// ```
pub fn shortened(text: &str, max: usize) -> std::borrow::Cow<'_, str> {
    match text.char_indices().nth(max) {
        None => text.into(),
        Some((cut, _)) => format!("{}…", &text[..cut]).into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_what_serde_json_reads() {
        for text in [
            r#"{"cmd":"latest","min_seq":4,"x":-3,"f":1.5e3,"n":null,"b":[true,false,{}]}"#,
            "  [1, 2.25, \"é\\u00e9\"]  ",
            "18446744073709551615",
            "-9223372036854775808",
        ] {
            let want: Value = serde_json::from_str(text).unwrap();
            assert_eq!(parse(text).unwrap(), want, "{text}");
        }
    }

    #[test]
    fn refuses_repeats_and_trailing_text() {
        for text in [
            r#"{"token":"bad","token":"good"}"#,
            r#"{"cmd":"set_params","params":{"threshold":1,"threshold":2}}"#,
            r#"[{"a":1},{"b":1,"b":1}]"#,
        ] {
            let e = parse(text).unwrap_err();
            assert!(e.to_string().contains("duplicate key"), "{text}: {e}");
            assert_eq!(e.classify(), serde_json::error::Category::Data);
        }
        assert!(parse(r#"{"a":1} {"b":2}"#).is_err());
        assert_eq!(
            parse("{\"a\":").unwrap_err().classify(),
            serde_json::error::Category::Eof
        );
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let deep = "[".repeat(100_000);
        assert!(parse(&deep).is_err());
    }
}
