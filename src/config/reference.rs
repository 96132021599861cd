//! The configuration reference: every key of the file with its type,
//! default, range and meaning, as a Markdown page made from the code.
//!
//! Nothing on the page is written twice: the meanings are the fields' doc
//! comments (through their [`JsonSchema`](schemars::JsonSchema) derives),
//! the types are the schema's, the defaults are [`RawConfig::default`]'s,
//! and the ranges are the [`Range`]s the sections' checks test values with.
//! A key's range is shown where its section declares one; the others'
//! limits are in their meaning.

use serde_json::{Map, Value};

use super::{PipelineConfig, RawConfig, ReplayConfig, ServerConfig, SimConfig, WebConfig};
use crate::analysis::params::AnalysisParams;
use crate::validate::{Range, Ranges};

/// The tables whose keys declare their ranges, by their full name.
const RANGES: &[(&str, Ranges)] = &[
    ("analysis", AnalysisParams::RANGES),
    ("source.replay", ReplayConfig::RANGES),
    ("source.sim", SimConfig::RANGES),
    ("pipeline", PipelineConfig::RANGES),
    ("server", ServerConfig::RANGES),
    ("web", WebConfig::RANGES),
];

/// The page "Configuration reference", in Markdown: a section per table
/// (`[server]`, `[source.replay]`, ...) with a row per key.
///
/// ```
/// let page = fibregrasp::config::reference::page();
/// assert!(page.starts_with("# Configuration reference\n"));
/// assert!(page.contains("| `[server] max_clients` | integer | `1024` | 1..=100000 |"));
/// ```
pub fn page() -> String {
    let schema = schemars::schema_for!(RawConfig);
    let root = schema.as_value();
    let defaults = serde_json::to_value(RawConfig::default()).unwrap_or(Value::Null);
    let mut walk = Walk {
        defs: root.get("$defs").and_then(Value::as_object),
        listed: Vec::new(),
        tables: Vec::new(),
    };
    walk.table(root, "", None, &defaults);
    let mut out = String::from(
        "# Configuration reference\n\n\
         Every key of the configuration file that `fibregrasp serve --config FILE` \
         and the other subcommands' `--config` read, by table and in alphabetical \
         order: its type, its default \
         (what a key left out is), the values it takes where the configuration \
         checks a range, and what it means. `config/fibregrasp.toml` sets every key \
         to its default. An unknown key, a value of the wrong type or out of range \
         is an error naming the file, the line and column, and the key in full \
         (`analysis.e_max_um`). This page is generated from the code \
         (`fibregrasp::config::reference::page`).\n",
    );
    for table in walk.tables {
        out.push_str(&format!("\n## `[{}]`\n\n", table.name));
        if !table.doc.is_empty() {
            out.push_str(&table.doc);
            out.push_str("\n\n");
        }
        if table.keys.is_empty() {
            out.push_str("No keys of its own.\n");
            continue;
        }
        out.push_str("| Key | Type | Default | Range | Meaning |\n");
        out.push_str("|---|---|---|---|---|\n");
        for key in table.keys {
            out.push_str(&format!(
                "| `[{}] {}` | {} | {} | {} | {} |\n",
                table.name,
                key.name,
                cell(&key.kind),
                cell(&key.default),
                cell(&key.range),
                cell(&key.doc),
            ));
        }
    }
    out
}

/// One table of the page.
struct Table {
    /// Its full name, `source.replay`.
    name: String,
    /// What the table is for.
    doc: String,
    /// Its keys, in the order of the struct's fields.
    keys: Vec<Key>,
}

/// One key's row.
struct Key {
    /// The key, relative to its table.
    name: String,
    /// Its type, as the file writes it.
    kind: String,
    /// Its default, as the file writes it, or `unset`.
    default: String,
    /// The values it takes, when its section declares them; else `—`.
    range: String,
    /// What it means.
    doc: String,
}

/// The schema's walk: tables in the order met, each once.
struct Walk<'a> {
    /// The schema's definitions, which `$ref`s name.
    defs: Option<&'a Map<String, Value>>,
    /// The definitions listed as a table already, with that table's name:
    /// a second table of one type (`[source.sim.spec] params`) says so
    /// instead of listing the keys again.
    listed: Vec<(String, String)>,
    /// The tables so far.
    tables: Vec<Table>,
}

impl<'a> Walk<'a> {
    /// `node` with a `$ref` resolved (and an `Option`'s `null` dropped).
    fn resolve(&self, node: &'a Value) -> &'a Value {
        let mut node = node;
        loop {
            if let Some(name) = node.get("$ref").and_then(Value::as_str) {
                let name = name.rsplit('/').next().unwrap_or(name);
                match self.defs.and_then(|d| d.get(name)) {
                    Some(def) => node = def,
                    None => return node,
                }
            } else if let Some(inner) = non_null(node) {
                node = inner;
            } else {
                return node;
            }
        }
    }

    /// Lists the table `node` named `name` (empty at the top), whose
    /// values are `defaults`.
    fn table(&mut self, node: &'a Value, name: &str, doc: Option<&str>, defaults: &Value) {
        let node = self.resolve(node);
        let Some(props) = node.get("properties").and_then(Value::as_object) else {
            return;
        };
        let index = self.tables.len();
        if !name.is_empty() {
            self.tables.push(Table {
                name: name.to_string(),
                doc: table_doc(name, [doc, description(node)]),
                keys: Vec::new(),
            });
        }
        let mut subtables = Vec::new();
        for (key, prop) in props {
            let full = if name.is_empty() {
                key.clone()
            } else {
                format!("{name}.{key}")
            };
            let value = defaults.get(key).unwrap_or(&Value::Null);
            let target = self.resolve(prop);
            if target.get("properties").is_some() {
                let def = ref_name(prop).map(str::to_string);
                let earlier = def
                    .as_ref()
                    .and_then(|d| self.listed.iter().find(|(n, _)| n == d))
                    .map(|(_, t)| t.clone());
                match earlier {
                    Some(other) if !name.is_empty() => self.tables[index].keys.push(Key {
                        name: key.clone(),
                        kind: "table".into(),
                        default: "—".into(),
                        range: "—".into(),
                        doc: format!(
                            "{} A table of the same keys as `[{other}]`.",
                            flat(description(prop).unwrap_or(""))
                        ),
                    }),
                    _ => {
                        if let Some(d) = def {
                            self.listed.push((d, full.clone()));
                        }
                        subtables.push((prop, full, description(prop), value));
                    }
                }
                continue;
            }
            if name.is_empty() {
                continue;
            }
            let row = Key {
                name: key.clone(),
                kind: kind(self, prop),
                default: default_of(value),
                range: range_of(name, key).map_or("—".into(), |r| r.to_string()),
                doc: meaning(self, prop),
            };
            self.tables[index].keys.push(row);
        }
        for (prop, full, doc, value) in subtables {
            self.table(prop, &full, doc, value);
        }
    }
}

/// What a table is for: the longer of the field's doc and the struct's,
/// without a leading "`[name]`:" (the heading says it).
fn table_doc(name: &str, docs: [Option<&str>; 2]) -> String {
    let head = format!("`[{name}]`");
    docs.iter()
        .flatten()
        .map(|d| {
            let d = flat(d);
            let rest = d.strip_prefix(&head).map_or(d.as_str(), |r| {
                r.trim_start_matches([':', '.']).trim_start()
            });
            let mut chars = rest.chars();
            chars.next().map_or(String::new(), |c| {
                c.to_uppercase().chain(chars).collect::<String>()
            })
        })
        .max_by_key(String::len)
        .unwrap_or_default()
}

/// The description of a schema node, if it has one.
fn description(node: &Value) -> Option<&str> {
    node.get("description").and_then(Value::as_str)
}

/// The definition a node names by `$ref`, directly or inside an `Option`.
fn ref_name(node: &Value) -> Option<&str> {
    let node = non_null(node).unwrap_or(node);
    let name = node.get("$ref").and_then(Value::as_str)?;
    name.rsplit('/').next()
}

/// An `Option`'s inner schema (`anyOf: [T, null]`), if `node` is one.
fn non_null(node: &Value) -> Option<&Value> {
    let any = node.get("anyOf")?.as_array()?;
    let (nulls, others): (Vec<&Value>, Vec<&Value>) = any
        .iter()
        .partition(|n| n.get("type").and_then(Value::as_str) == Some("null"));
    (nulls.len() == 1 && others.len() == 1).then(|| others[0])
}

/// A key's range, when its table declares one.
fn range_of(table: &str, key: &str) -> Option<Range> {
    RANGES
        .iter()
        .find(|(t, _)| *t == table)
        .and_then(|(_, ranges)| ranges.iter().find(|(k, _)| *k == key))
        .map(|(_, r)| *r)
}

/// A key's type as the file writes it: `integer`, `number`, `string`,
/// `boolean`, `"a" | "b"` for a choice, `[2 × number]` for an array of a
/// fixed length.
fn kind(walk: &Walk<'_>, prop: &Value) -> String {
    let optional = non_null(prop).is_some() || type_names(prop).contains(&"null");
    let node = walk.resolve(prop);
    let shown = kind_of(walk, node);
    if optional {
        format!("{shown}, optional")
    } else {
        shown
    }
}

/// The JSON types a node allows, `null` included.
fn type_names(node: &Value) -> Vec<&str> {
    match node.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect(),
        _ => Vec::new(),
    }
}

/// [`kind`] of a resolved node.
fn kind_of(walk: &Walk<'_>, node: &Value) -> String {
    if let Some(values) = node.get("enum").and_then(Value::as_array) {
        return values
            .iter()
            .map(Value::to_string)
            .collect::<Vec<_>>()
            .join(" | ");
    }
    if let Some(choices) = node.get("oneOf").and_then(Value::as_array) {
        return choices
            .iter()
            .map(|c| match c.get("const") {
                Some(v) => v.to_string(),
                None => kind_of(walk, walk.resolve(c)),
            })
            .collect::<Vec<_>>()
            .join(" | ");
    }
    let types: Vec<&str> = type_names(node)
        .into_iter()
        .filter(|t| *t != "null")
        .collect();
    match types.as_slice() {
        ["array"] => {
            let item = node
                .get("items")
                .map_or("any".into(), |i| kind_of(walk, walk.resolve(i)));
            match (
                node.get("minItems").and_then(Value::as_u64),
                node.get("maxItems").and_then(Value::as_u64),
            ) {
                (Some(a), Some(b)) if a == b => format!("[{a} × {item}]"),
                _ => format!("array of {item}"),
            }
        }
        ["object"] => "table of any values".into(),
        [] => "any".into(),
        ts => ts.join(" or "),
    }
}

/// A key's meaning: its doc comment, with each choice's own.
fn meaning(walk: &Walk<'_>, prop: &Value) -> String {
    let mut text = flat(description(prop).unwrap_or(""));
    let node = walk.resolve(prop);
    if let Some(choices) = node.get("oneOf").and_then(Value::as_array) {
        let each: Vec<String> = choices
            .iter()
            .filter_map(|c| {
                let doc = flat(description(c)?);
                Some(format!(
                    "`{}`: {}",
                    c.get("const")?,
                    doc.trim_end_matches('.')
                ))
            })
            .collect();
        if !each.is_empty() {
            text.push_str(&format!(" Choices: {}.", each.join("; ")));
        }
    }
    text
}

/// A default as the file writes it, or `unset`.
fn default_of(value: &Value) -> String {
    if value.is_null() {
        return "unset".into();
    }
    match toml::Value::try_from(value) {
        Ok(v) => format!("`{v}`"),
        Err(_) => format!("`{value}`"),
    }
}

/// A doc comment on one line: its lines and paragraphs joined by spaces.
fn flat(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Text for a table's cell: one line, its `|` escaped.
fn cell(text: &str) -> String {
    let text = if text.is_empty() { "—" } else { text };
    text.replace('|', "\\|")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The keys on the page: each row's `[table] key` and default.
    fn rows(page: &str) -> Vec<(String, String, String)> {
        page.lines()
            .filter_map(|l| {
                let cells: Vec<&str> = l.strip_prefix("| `[")?.splitn(5, " | ").collect();
                let (table, key) = cells[0].strip_suffix('`')?.split_once("] ")?;
                Some((table.to_string(), key.to_string(), cells[3].to_string()))
            })
            .collect()
    }

    /// Every table and key the shipped file sets, by full name.
    fn file_keys(table: &str, value: &toml::Value, out: &mut Vec<(String, String)>) {
        let Some(t) = value.as_table() else { return };
        for (key, v) in t {
            match v {
                toml::Value::Table(_) if table.is_empty() || key != "features" => {
                    let full = if table.is_empty() {
                        key.clone()
                    } else {
                        format!("{table}.{key}")
                    };
                    file_keys(&full, v, out);
                }
                _ => out.push((table.to_string(), key.clone())),
            }
        }
    }

    #[test]
    fn every_key_of_the_shipped_file_is_on_the_page() {
        let page = page();
        let text = include_str!("../../config/fibregrasp.toml");
        let mut keys = Vec::new();
        file_keys("", &text.parse::<toml::Value>().unwrap(), &mut keys);
        assert!(keys.len() > 80, "{}", keys.len());
        for (table, key) in keys {
            let row = format!("| `[{table}] {key}` |");
            assert!(page.contains(&row), "{row} is not on the page");
        }
    }

    #[test]
    fn every_key_on_the_page_is_accepted_with_its_default() {
        let page = page();
        let rows = rows(&page);
        assert!(rows.len() > 120, "{}", rows.len());
        for (table, key, default) in rows {
            let given = default.strip_prefix('`').and_then(|d| d.strip_suffix('`'));
            // A key without a default (or a table of another's keys) must
            // at least be known: any value is then a type error at worst.
            let text = format!("[{table}]\n{key} = {}\n", given.unwrap_or("true"));
            let loaded = super::super::Config::from_toml_str(&text, "page");
            match (given, loaded) {
                (Some(_), Ok(cfg)) => {
                    assert_eq!(cfg.into_raw(), RawConfig::default(), "{text}");
                }
                (Some(_), Err(e)) => panic!("{text}: {e}"),
                (None, Ok(_)) => {}
                (None, Err(e)) => {
                    assert!(!e.to_string().contains("unknown field"), "{text}: {e}");
                }
            }
        }
    }

    #[test]
    fn every_declared_range_is_a_key_on_the_page() {
        let page = page();
        for (table, ranges) in RANGES {
            for (key, range) in *ranges {
                let row = format!("| `[{table}] {key}` |");
                let line = page.lines().find(|l| l.starts_with(&row));
                let line = line.unwrap_or_else(|| panic!("{row} is not on the page"));
                assert!(line.contains(&format!(" | {range} | ")), "{line}");
            }
        }
    }

    #[test]
    fn a_table_of_the_same_type_as_another_refers_to_it() {
        let page = page();
        assert!(
            page.contains("| `[source.sim.spec] params` | table |"),
            "{page}"
        );
        assert!(page.contains("same keys as `[analysis]`"));
        assert!(!page.contains("[source.sim.spec.params]"));
    }
}
