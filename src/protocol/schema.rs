//! The protocol's JSON Schemas (draft 2020-12), derived from the types the
//! server reads requests into and writes its answers from, so that what
//! `docs/schema` says is what the server does: the result document
//! (`result.json`), the error line (`error.json`), for every command
//! of [`CommandName`] its request (`request.<cmd>.json`) and its answer
//! (`response.<cmd>.json`), the live page's documents (`live.status.json`,
//! `live.frame.json`), with an index (`README.md`).
//!
//! `fibregrasp schema --out docs/schema` writes them; a test compares the
//! committed files with [`files`] and fails, saying how to regenerate, when
//! a type changed and the files did not. Requests are described as the
//! server reads them (fields with defaults are optional), answers as it
//! writes them (every field it always writes is required).

use std::path::Path;

use schemars::generate::{Contract, SchemaSettings};
use schemars::JsonSchema;
use serde_json::{json, Map, Value};

use super::cmd;
use super::command::CommandName;
use super::error::ErrorAnswer;
use super::frame_event::FrameEvent;
use super::status::LiveStatus;
use crate::contract::AnalysisResult;

/// Where the schemas are kept, from the crate's root.
pub const DIR: &str = "docs/schema";

/// How to regenerate them, for messages.
pub const REGENERATE: &str = "cargo run -- schema --out docs/schema";

/// One file of the schemas' directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaFile {
    /// Its name in the directory, e.g. `request.latest.json`.
    pub name: String,
    /// What it describes, in a few words (for the index).
    pub about: String,
    /// Its text, as committed.
    pub text: String,
}

/// Every file of the directory, the index last.
pub fn files() -> Vec<SchemaFile> {
    let mut out = vec![
        schema_file(
            "result.json",
            "The result document of one analysis (`fibregrasp.result/1`), as \
             `analyze --json` writes it; `latest` and `subscribe` send it with more fields."
                .into(),
            sent::<AnalysisResult>(),
        ),
        schema_file(
            "error.json",
            "An error line, which any request (and the server itself) may answer.".into(),
            sent::<ErrorAnswer<'static>>(),
        ),
    ];
    for c in CommandName::ALL {
        let what = summary(c);
        out.push(schema_file(
            &format!("request.{c}.json"),
            format!("The request `{c}`: {what}."),
            request(c),
        ));
        out.push(schema_file(
            &format!("response.{c}.json"),
            format!("What `{c}` answers, errors aside."),
            response(c),
        ));
    }
    out.push(schema_file(
        "live.status.json",
        "The live page's `/status.json` and its `status` events: `status` with the page's \
         clock and figures."
            .into(),
        sent::<LiveStatus>(),
    ));
    out.push(schema_file(
        "live.frame.json",
        "The live page's `frame` event: a result for the page's table, without the skeletons."
            .into(),
        sent::<FrameEvent<'static>>(),
    ));
    let index = index(&out);
    out.push(index);
    out
}

/// Writes every file into `dir` (made if missing), each atomically, and
/// removes schema files of `dir` that are no longer made (a command
/// renamed); returns the names written.
pub fn write(dir: &Path) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir)?;
    let files = files();
    for f in &files {
        crate::atomic_write::write_atomically(&dir.join(&f.name), f.text.as_bytes())?;
    }
    for stale in extra_files(dir, &files)? {
        std::fs::remove_file(dir.join(stale))?;
    }
    Ok(files.into_iter().map(|f| f.name).collect())
}

/// How the files in `dir` differ from what the code makes: one line per
/// file missing, different or left over; empty when they agree.
pub fn drift(dir: &Path) -> std::io::Result<Vec<String>> {
    let files = files();
    let mut found = Vec::new();
    for f in &files {
        match std::fs::read_to_string(dir.join(&f.name)) {
            Ok(text) if text == f.text => {}
            Ok(_) => found.push(format!("{} differs from the code", f.name)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                found.push(format!("{} is missing", f.name))
            }
            Err(e) => return Err(e),
        }
    }
    for stale in extra_files(dir, &files)? {
        found.push(format!("{stale} is not made by the code any more"));
    }
    Ok(found)
}

/// The `.json` files of `dir` that are none of `files`.
fn extra_files(dir: &Path, files: &[SchemaFile]) -> std::io::Result<Vec<String>> {
    let mut extra = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if name.ends_with(".json") && !files.iter().any(|f| f.name == name) {
            extra.push(name);
        }
    }
    extra.sort();
    Ok(extra)
}

/// The schema of a request: the options' type, with `cmd` and `token`.
pub fn request(c: CommandName) -> Value {
    use cmd::*;
    let mut schema = match c {
        CommandName::Latest => read::<latest::Latest>(),
        CommandName::Subscribe => read::<subscribe::Subscribe>(),
        CommandName::Status => read::<status::StatusRequest>(),
        CommandName::Params => read::<params::Params>(),
        CommandName::SetParams => read::<set_params::SetParams>(),
        CommandName::Snapshot => read::<snapshot::Snapshot>(),
        CommandName::StageMove => read::<stage_move::StageMoveRequest>(),
        CommandName::Track => read::<track::Track>(),
        CommandName::SimJog => read::<sim_jog::SimJog>(),
        CommandName::AttemptBegin => read::<attempt_begin::AttemptBegin>(),
        CommandName::AttemptEnd => read::<attempt_end::AttemptEndOptions>(),
        CommandName::Attempts => read::<attempts::AttemptsRequest>(),
        CommandName::SimGrasp => read::<sim_grasp::SimGraspRequest>(),
        CommandName::Pairs => read::<pairs::PairsRequest>(),
        CommandName::PairCheck => read::<pair_check::PairCheckRequest>(),
        CommandName::SimPlace => read::<sim_place::SimPlaceRequest>(),
        CommandName::Population => read::<population::PopulationRequest>(),
    };
    match schema.get_mut("oneOf").and_then(Value::as_array_mut) {
        // Options that are one of several shapes: each shape is a request.
        Some(shapes) => shapes.iter_mut().for_each(|s| add_envelope(s, c)),
        None => add_envelope(&mut schema, c),
    }
    schema
}

/// Adds `cmd` (required, the command's name) and `token` to an object's schema.
fn add_envelope(schema: &mut Value, c: CommandName) {
    let Some(obj) = schema.as_object_mut() else {
        return;
    };
    obj.insert("type".into(), "object".into());
    let properties = obj
        .entry("properties")
        .or_insert_with(|| Value::Object(Map::new()));
    if let Some(p) = properties.as_object_mut() {
        p.insert(
            "cmd".into(),
            json!({ "description": "The command.", "const": c.as_str() }),
        );
        p.insert(
            "token".into(),
            json!({
                "description": "The server's `[server] token`, when it has one (then every \
                                request must carry it); ignored by a server without one.",
                "type": "string"
            }),
        );
    }
    let required = obj
        .entry("required")
        .or_insert_with(|| Value::Array(Vec::new()));
    if let Some(r) = required.as_array_mut() {
        r.insert(0, "cmd".into());
    }
}

/// The schema of a command's answer line.
fn response(c: CommandName) -> Value {
    use cmd::*;
    match c {
        CommandName::Latest => sent::<latest::LatestLine<'static>>(),
        CommandName::Subscribe => sent::<subscribe::SubscriptionLine<'static>>(),
        CommandName::Status => sent::<status::StatusAnswer>(),
        CommandName::Params => sent::<params::ParamsAnswer<'static>>(),
        CommandName::SetParams => sent::<set_params::SetParamsAnswer<'static>>(),
        CommandName::Snapshot => sent::<snapshot::SnapshotAnswer>(),
        CommandName::StageMove => sent::<stage_move::StageMoveAnswer>(),
        CommandName::Track => sent::<track::TrackAnswer>(),
        CommandName::SimJog => sent::<sim_jog::SimJogAnswer>(),
        CommandName::AttemptBegin => sent::<attempt_begin::AttemptBeginAnswer>(),
        CommandName::AttemptEnd => sent::<attempt_end::AttemptEndLine>(),
        CommandName::Attempts => sent::<attempts::AttemptsAnswer>(),
        CommandName::SimGrasp => sent::<sim_grasp::SimGraspAnswer>(),
        CommandName::Pairs => sent::<pairs::PairsAnswer>(),
        CommandName::PairCheck => sent::<pair_check::PairCheckAnswer>(),
        CommandName::SimPlace => sent::<sim_place::SimPlaceAnswer>(),
        CommandName::Population => sent::<population::PopulationAnswer>(),
    }
}

/// `T`'s schema as the server writes it.
fn sent<T: JsonSchema>() -> Value {
    schema_of::<T>(Contract::Serialize)
}

/// `T`'s schema as the server reads it.
fn read<T: JsonSchema>() -> Value {
    schema_of::<T>(Contract::Deserialize)
}

fn schema_of<T: JsonSchema>(contract: Contract) -> Value {
    let mut settings = SchemaSettings::draft2020_12();
    settings.contract = contract;
    let schema = settings.into_generator().into_root_schema_for::<T>();
    serde_json::to_value(schema).unwrap_or_default()
}

/// A file of `schema`, titled by its name and described by `about`.
fn schema_file(name: &str, about: String, mut schema: Value) -> SchemaFile {
    if let Some(obj) = schema.as_object_mut() {
        obj.insert("title".into(), name.trim_end_matches(".json").into());
        obj.insert("description".into(), about.clone().into());
    }
    let mut text = serde_json::to_string_pretty(&schema).unwrap_or_default();
    text.push('\n');
    SchemaFile {
        name: name.into(),
        about,
        text,
    }
}

/// What a command does, without the command line's hints, as a clause.
fn summary(c: CommandName) -> String {
    let about = c.about();
    let about = about.split(" (").next().unwrap_or(about);
    let mut chars = about.chars();
    chars
        .next()
        .map(|first| first.to_lowercase().chain(chars).collect())
        .unwrap_or_default()
}

/// The directory's `README.md`: what each file describes.
fn index(files: &[SchemaFile]) -> SchemaFile {
    let mut text = String::from(
        "# The protocol's JSON Schemas\n\n\
         Made from the types the server reads and writes (draft 2020-12); do not edit:\n\
         regenerate with `",
    );
    text.push_str(REGENERATE);
    text.push_str(
        "`. A test fails when they and the code differ.\n\n\
         One request per line, one answer per line; every answer has `\"ok\"`: `true`\n\
         (the `response.*` schemas) or `false` (`error.json`). The live page's\n\
         documents are the `live.*` schemas; its errors are `error.json` too.\n\n\
         | file | describes |\n| --- | --- |\n",
    );
    for f in files {
        text.push_str(&format!("| [`{0}`]({0}) | {1} |\n", f.name, f.about));
    }
    SchemaFile {
        name: "README.md".into(),
        about: "This index.".into(),
        text,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_schemas_are_the_codes() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(DIR);
        let drift = drift(&dir).unwrap_or_else(|e| vec![format!("{DIR}: {e}")]);
        assert!(
            drift.is_empty(),
            "{DIR} is not what the code makes:\n  {}\nregenerate with `{REGENERATE}` and commit it",
            drift.join("\n  ")
        );
    }

    #[test]
    fn every_command_has_a_request_and_a_response() {
        let names: Vec<String> = files().into_iter().map(|f| f.name).collect();
        for c in CommandName::ALL {
            for kind in ["request", "response"] {
                let name = format!("{kind}.{c}.json");
                assert!(names.contains(&name), "{name}");
            }
        }
        assert!(names.contains(&"result.json".to_string()));
        assert!(names.contains(&"error.json".to_string()));
    }
}
