//! `protocol.md`: every command of the TCP protocol, from the JSON
//! Schemas the server's own types make ([`crate::protocol::schema`]): its
//! options as the server reads them and its answer's fields as it writes
//! them.

use serde_json::Value;

use super::fields::{fields, shapes, Field};
use super::table;
use crate::protocol::command::CommandName;
use crate::protocol::schema;

/// Definitions with a page of their own: a field of that type is not
/// expanded here.
const LINKED: &[&str] = &["FibreObject", "AnalysisParams"];

/// The page.
pub fn page() -> String {
    let files = schema::files();
    let parsed = |name: &str| -> Value {
        files
            .iter()
            .find(|f| f.name == name)
            .and_then(|f| serde_json::from_str(&f.text).ok())
            .unwrap_or(Value::Null)
    };
    let mut out = String::from(
        "# Protocol\n\n\
         One JSON object per line with `\"cmd\"`, one answer per line; every answer has\n\
         `\"ok\"`. A request may carry `\"token\"` (the server's `[server] token`, required\n\
         when it has one); any other key a command does not read is `bad_request`.\n\
         Errors are the line of [errors.md](errors.md). The fields of a result's objects\n\
         (`FibreObject`) are in [result.md](result.md), the analysis parameters\n\
         (`AnalysisParams`) are the `[analysis]` keys of\n\
         [configuration.md](configuration.md). Made from the\n\
         [JSON Schemas](../schema/README.md); a field marked *always* is in every answer.\n\n",
    );
    out.push_str(&table(
        &["command", "what it does"],
        &CommandName::ALL
            .iter()
            .map(|c| {
                vec![
                    format!("[`{c}`](#{})", anchor(c.as_str())),
                    c.about().into(),
                ]
            })
            .collect::<Vec<_>>(),
    ));
    for c in CommandName::ALL {
        out.push_str(&format!("## {c}\n\n{}.\n\n", c.about()));
        let request = parsed(&format!("request.{c}.json"));
        let options: Vec<Field> = fields(&request, LINKED)
            .into_iter()
            .filter(|f| f.path != "cmd" && f.path != "token")
            .collect();
        out.push_str(&format!(
            "Request: `{{\"cmd\":\"{c}\"}}`, schema [`request.{c}.json`](../schema/request.{c}.json)"
        ));
        if options.is_empty() {
            out.push_str(", no options.\n\n");
        } else {
            out.push_str(". Options:\n\n");
            out.push_str(&table(
                &["option", "type", "default", "meaning"],
                &options
                    .iter()
                    .map(|f| {
                        let default = default_of(&request, &f.path);
                        vec![
                            format!("`{}`", f.path),
                            f.kind.clone(),
                            default,
                            f.about.clone(),
                        ]
                    })
                    .collect::<Vec<_>>(),
            ));
        }
        let response = parsed(&format!("response.{c}.json"));
        let shapes = shapes(&response, LINKED);
        if shapes.len() == 1 {
            out.push_str(&format!(
                "Answer, schema [`response.{c}.json`](../schema/response.{c}.json):\n\n"
            ));
        } else {
            out.push_str(&format!(
                "Answer: one of {} lines, schema [`response.{c}.json`](../schema/response.{c}.json).\n\n",
                shapes.len()
            ));
        }
        for shape in shapes {
            if let Some(name) = &shape.name {
                out.push_str(&format!("`{name}`: {}\n\n", shape.about));
            }
            out.push_str(&fields_table(&shape.fields));
        }
    }
    out.push_str("## The error line\n\n");
    out.push_str(
        "Schema [`error.json`](../schema/error.json); the codes are in [errors.md](errors.md).\n\n",
    );
    out.push_str(&fields_table(&fields(
        &parsed("error.json"),
        &["ErrorCode"],
    )));
    out.trim_end().to_string() + "\n"
}

/// A table of fields: path, type, always there, meaning.
pub fn fields_table(fields: &[Field]) -> String {
    table(
        &["field", "type", "", "meaning"],
        &fields
            .iter()
            .map(|f| {
                vec![
                    format!("`{}`", f.path),
                    f.kind.clone(),
                    if f.required {
                        "always".into()
                    } else {
                        String::new()
                    },
                    f.about.clone(),
                ]
            })
            .collect::<Vec<_>>(),
    )
}

/// The default of a top-level option, as the schema gives it.
fn default_of(request: &Value, option: &str) -> String {
    let shapes: Vec<&Value> = match request.get("oneOf").and_then(Value::as_array) {
        Some(s) => s.iter().collect(),
        None => vec![request],
    };
    shapes
        .iter()
        .filter_map(|s| s.pointer(&format!("/properties/{option}/default")))
        .find(|d| !d.is_null())
        .map(|d| format!("`{d}`"))
        .unwrap_or_default()
}

/// The GitHub-style anchor of a heading.
pub fn anchor(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}
