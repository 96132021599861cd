//! `result.md`: the result document's fields, its statuses in precedence
//! order, and every reason and note code, from the types of
//! [`crate::contract`] and their doc comments.

use schemars::JsonSchema;
use serde_json::Value;

use super::fields::{fields, variants};
use super::protocol::fields_table;
use super::table;
use crate::contract::{AnalysisResult, NoteRule, Rule, Status, SCHEMA};

/// The page.
pub fn page() -> String {
    let mut out = format!(
        "# The result\n\n\
         The document of one analysis (`\"schema\": \"{SCHEMA}\"`), as `analyze --json` writes it\n\
         and `latest` and `subscribe` send it (with the fields of [protocol.md](protocol.md)).\n\
         Pixels: `x` the column, `y` the row (down), the origin the centre of the top-left\n\
         pixel; lengths in µm, angles in degrees. Fields may be added, none renamed.\n\
         A field marked *always* is in every document. Schema:\n\
         [`result.json`](../schema/result.json).\n\n\
         ## Fields\n\n"
    );
    out.push_str(&fields_table(&fields(&schema_of::<AnalysisResult>(), &[])));
    out.push_str(
        "## Statuses\n\n\
         Every object has one, the first that applies in this order.\n\n",
    );
    let statuses = variants(&schema_of::<Status>());
    out.push_str(&table(
        &["status", "meaning"],
        &Status::ALL
            .iter()
            .map(|s| vec![format!("`{s}`"), about(&statuses, s.as_str())])
            .collect::<Vec<_>>(),
    ));
    out.push_str(
        "## Reason codes\n\n\
         `reason.rule`: the rule that decided the object's status. A code never changes\n\
         meaning; new ones may be added.\n\n",
    );
    let rules = variants(&schema_of::<Rule>());
    out.push_str(&table(
        &["rule", "status", "meaning"],
        &Rule::ALL
            .iter()
            .map(|r| {
                // The doc comments open with the status, which has its column.
                let about = about(&rules, r.as_str());
                let prefix = format!("`{}`: ", r.status());
                let about = about.strip_prefix(&prefix).unwrap_or(&about);
                vec![
                    format!("`{r}`"),
                    format!("`{}`", r.status()),
                    about.to_string(),
                ]
            })
            .collect::<Vec<_>>(),
    ));
    out.push_str(
        "## Note codes\n\n\
         `reason.notes[].rule`: a step beyond the paper that changed the outcome.\n\n",
    );
    let notes = variants(&schema_of::<NoteRule>());
    out.push_str(&table(
        &["note", "meaning"],
        &NoteRule::ALL
            .iter()
            .map(|n| vec![format!("`{}`", n.as_str()), about(&notes, n.as_str())])
            .collect::<Vec<_>>(),
    ));
    out.trim_end().to_string() + "\n"
}

/// The description of the variant `name`.
fn about(variants: &[(String, String)], name: &str) -> String {
    variants
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, d)| d.clone())
        .unwrap_or_default()
}

/// `T`'s schema as the service writes it.
pub fn schema_of<T: JsonSchema>() -> Value {
    let mut settings = schemars::generate::SchemaSettings::draft2020_12();
    settings.contract = schemars::generate::Contract::Serialize;
    let schema = settings.into_generator().into_root_schema_for::<T>();
    serde_json::to_value(schema).unwrap_or_default()
}
