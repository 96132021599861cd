//! A JSON Schema's fields as rows: every property at any depth by its
//! path (`objects[].grasp.points_px`), with its type, whether it is always
//! there, and its description (the field's doc comment).

use serde_json::Value;

/// One field of a document.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Its path from the document's top, `[]` marking a list's items and
    /// `*` a map's values.
    pub path: String,
    /// Its JSON type, as a few words (`integer or null`, `` `"lift"` ``).
    pub kind: String,
    /// Whether every document has it (every shape's object requires it).
    pub required: bool,
    /// What it means: the description of the field, or of its type.
    pub about: String,
}

/// How deep nested objects are followed.
const MAX_DEPTH: usize = 8;

/// Every field of `schema` (a root schema with its `$defs`), in the order
/// of the schema's properties, depth first. Definitions named in `linked`
/// are not expanded: their field says their name (they have a page of
/// their own).
pub fn fields(schema: &Value, linked: &[&str]) -> Vec<Field> {
    let mut out = Vec::new();
    let walker = Walker {
        root: schema,
        linked,
    };
    walker.object(schema, "", &mut Vec::new(), &mut out);
    out
}

/// One shape a document may take: its definition's name (when it is one),
/// what it is, and its fields.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// The definition's name, e.g. `ShutdownEvent`; `None` for a document
    /// of one shape.
    pub name: Option<String>,
    /// Its description.
    pub about: String,
    /// Its fields, as [`fields`] gives them.
    pub fields: Vec<Field>,
}

/// The shapes of a document that is one of several (`anyOf`/`oneOf` at its
/// top, e.g. a result line or the shutdown line), each with its own
/// fields; a document of one shape is one [`Shape`] without a name.
pub fn shapes(schema: &Value, linked: &[&str]) -> Vec<Shape> {
    let alternatives = schema
        .get("anyOf")
        .or_else(|| schema.get("oneOf"))
        .and_then(Value::as_array)
        .filter(|_| schema.get("properties").is_none());
    let Some(alternatives) = alternatives else {
        return vec![Shape {
            name: None,
            about: String::new(),
            fields: fields(schema, linked),
        }];
    };
    let walker = Walker {
        root: schema,
        linked,
    };
    alternatives
        .iter()
        .map(|alt| {
            let (target, name) = walker.deref(alt);
            let mut seen: Vec<String> = name.iter().cloned().collect();
            let mut out = Vec::new();
            walker.object(target, "", &mut seen, &mut out);
            Shape {
                name,
                about: description(target),
                fields: out,
            }
        })
        .collect()
}

/// The description of `schema`'s variants that are constants
/// (`oneOf: [{const, description}]`, as schemars writes a unit enum):
/// each constant with its description.
pub fn variants(schema: &Value) -> Vec<(String, String)> {
    let root = schema;
    let schema = resolve(root, schema);
    schema
        .get("oneOf")
        .and_then(Value::as_array)
        .map(|vs| {
            vs.iter()
                .filter_map(|v| {
                    let c = v.get("const")?;
                    let name = c.as_str().map_or_else(|| c.to_string(), str::to_string);
                    Some((name, description(v)))
                })
                .collect()
        })
        .unwrap_or_default()
}

struct Walker<'a> {
    root: &'a Value,
    linked: &'a [&'a str],
}

impl Walker<'_> {
    /// The fields of an object schema (or of each of its shapes) under
    /// `prefix`; `seen` are the definitions being expanded (no loops).
    fn object(&self, schema: &Value, prefix: &str, seen: &mut Vec<String>, out: &mut Vec<Field>) {
        if seen.len() > MAX_DEPTH {
            return;
        }
        let shapes = self.shapes(schema);
        let all_shapes = shapes.len();
        for shape in &shapes {
            let Some(props) = shape.get("properties").and_then(Value::as_object) else {
                continue;
            };
            let required: Vec<&str> = shape
                .get("required")
                .and_then(Value::as_array)
                .map(|r| r.iter().filter_map(Value::as_str).collect())
                .unwrap_or_default();
            for (name, prop) in props {
                let path = if prefix.is_empty() {
                    name.clone()
                } else {
                    format!("{prefix}.{name}")
                };
                let field = Field {
                    path: path.clone(),
                    kind: self.kind(prop),
                    required: required.contains(&name.as_str()) && all_shapes == 1,
                    about: self.about(prop),
                };
                merge(out, field);
                self.nested(prop, &path, seen, out);
            }
        }
    }

    /// The fields inside a property: its object's, its items', its map's.
    fn nested(&self, prop: &Value, path: &str, seen: &mut Vec<String>, out: &mut Vec<Field>) {
        let (target, name) = self.deref(prop);
        if let Some(name) = &name {
            if self.linked.contains(&name.as_str()) || seen.contains(name) {
                return;
            }
            seen.push(name.clone());
        }
        for t in self.shapes(target) {
            if t.get("properties").is_some() {
                self.object(t, path, seen, out);
            } else if let Some(items) = t.get("items") {
                self.nested(items, &format!("{path}[]"), seen, out);
            } else if let Some(values) = t.get("additionalProperties").filter(|v| v.is_object()) {
                self.nested(values, &format!("{path}.*"), seen, out);
            }
        }
        if name.is_some() {
            seen.pop();
        }
    }

    /// `schema` resolved, and the definition's name when it was a `$ref`.
    fn deref<'v>(&'v self, schema: &'v Value) -> (&'v Value, Option<String>) {
        match schema.get("$ref").and_then(Value::as_str) {
            Some(r) => (
                resolve(self.root, schema),
                r.rsplit('/').next().map(str::to_string),
            ),
            None => (schema, None),
        }
    }

    /// The shapes a value may take (`oneOf`, `anyOf`), resolved, `null` left out.
    fn shapes<'v>(&'v self, schema: &'v Value) -> Vec<&'v Value> {
        let schema = resolve(self.root, schema);
        let alternatives = schema
            .get("oneOf")
            .or_else(|| schema.get("anyOf"))
            .and_then(Value::as_array);
        match alternatives {
            Some(alts) => alts
                .iter()
                .map(|a| resolve(self.root, a))
                .filter(|a| a.get("type").and_then(Value::as_str) != Some("null"))
                .flat_map(|a| self.shapes(a))
                .collect(),
            None => vec![schema],
        }
    }

    /// A field's type in a few words.
    fn kind(&self, prop: &Value) -> String {
        if let Some(r) = prop.get("$ref").and_then(Value::as_str) {
            let name = r.rsplit('/').next().unwrap_or(r);
            let target = resolve(self.root, prop);
            let inner = self.kind(target);
            return if self.linked.contains(&name) {
                format!("{inner} ({name})")
            } else {
                inner
            };
        }
        if let Some(c) = prop.get("const") {
            return format!("`{c}`");
        }
        let mut words: Vec<String> = Vec::new();
        if let Some(alts) = prop
            .get("oneOf")
            .or_else(|| prop.get("anyOf"))
            .and_then(Value::as_array)
        {
            let consts: Vec<String> = alts
                .iter()
                .filter_map(|a| a.get("const"))
                .map(|c| format!("`{c}`"))
                .collect();
            if consts.len() == alts.len() {
                return consts.join(", ");
            }
            for a in alts {
                push_unique(&mut words, self.kind(a));
            }
            return words.join(" or ");
        }
        let types: Vec<&str> = match prop.get("type") {
            Some(Value::String(t)) => vec![t.as_str()],
            Some(Value::Array(ts)) => ts.iter().filter_map(Value::as_str).collect(),
            _ => Vec::new(),
        };
        for t in types {
            let word = match t {
                "array" => match prop.get("items") {
                    Some(items) => {
                        let n = prop
                            .get("minItems")
                            .filter(|n| prop.get("maxItems") == Some(*n));
                        match n {
                            Some(n) => format!("array of {n} × {}", self.kind(items)),
                            None => format!("array of {}", self.kind(items)),
                        }
                    }
                    None => "array".into(),
                },
                "object" => match prop.get("additionalProperties") {
                    Some(v @ Value::Object(_)) => format!("map of {}", self.kind(v)),
                    _ => "object".into(),
                },
                other => other.into(),
            };
            push_unique(&mut words, word);
        }
        if words.is_empty() {
            "any".into()
        } else {
            words.join(" or ")
        }
    }

    /// What a field means: its own description, else its type's.
    fn about(&self, prop: &Value) -> String {
        let own = description(prop);
        if !own.is_empty() {
            return own;
        }
        let (target, _) = self.deref(prop);
        let of_type = description(target);
        if !of_type.is_empty() {
            return of_type;
        }
        for shape in self.shapes(prop) {
            let d = description(shape);
            if !d.is_empty() {
                return d;
            }
        }
        String::new()
    }
}

/// `schema`, or the definition it refers to.
fn resolve<'v>(root: &'v Value, schema: &'v Value) -> &'v Value {
    let mut s = schema;
    for _ in 0..MAX_DEPTH {
        match s.get("$ref").and_then(Value::as_str) {
            Some(r) => {
                let pointer = r.trim_start_matches('#');
                match root.pointer(pointer) {
                    Some(t) => s = t,
                    None => return s,
                }
            }
            None => return s,
        }
    }
    s
}

/// A schema's description on one line, rustdoc links left as their text.
fn description(schema: &Value) -> String {
    let d = schema
        .get("description")
        .and_then(Value::as_str)
        .unwrap_or("");
    crate::reference::cell(&d.replace("[`", "`").replace("`]", "`"))
}

fn push_unique(words: &mut Vec<String>, word: String) {
    if !words.contains(&word) {
        words.push(word);
    }
}

/// Adds `field`, or merges it into the row of the same path (another
/// shape of the same object): the types joined, the first description kept.
fn merge(out: &mut Vec<Field>, field: Field) {
    match out.iter_mut().find(|f| f.path == field.path) {
        Some(f) => {
            if f.kind != field.kind && !f.kind.split(", ").any(|k| k == field.kind) {
                f.kind = format!("{}, {}", f.kind, field.kind);
            }
            if f.about.is_empty() {
                f.about = field.about;
            }
            f.required &= field.required;
        }
        None => out.push(field),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn nested_objects_lists_and_options_are_followed_and_described() {
        let schema = json!({
            "properties": {
                "ok": {"const": true, "description": "Always `true`.", "type": "boolean"},
                "ring": {"anyOf": [{"$ref": "#/$defs/Ring"}, {"type": "null"}],
                         "description": "The ring."},
                "objects": {"type": "array", "items": {"$ref": "#/$defs/Object"}},
                "seq": {"type": ["integer", "null"], "description": "The frame."}
            },
            "required": ["ok", "objects"],
            "$defs": {
                "Ring": {"type": "object", "properties": {
                    "center_px": {"type": "array", "items": {"type": "number"},
                                  "minItems": 2, "maxItems": 2,
                                  "description": "Its centre, see [`Ring`]."}},
                    "required": ["center_px"]},
                "Object": {"type": "object", "description": "One blob.", "properties": {
                    "status": {"$ref": "#/$defs/Status"}}},
                "Status": {"description": "Why.", "oneOf": [
                    {"const": "a", "description": "First."},
                    {"const": "b", "description": "Second\nline."}]}
            }
        });
        let rows: Vec<(String, String, bool, String)> = fields(&schema, &[])
            .into_iter()
            .map(|f| (f.path, f.kind, f.required, f.about))
            .collect();
        let row =
            |p: &str, k: &str, r: bool, a: &str| (p.to_string(), k.to_string(), r, a.to_string());
        assert_eq!(
            rows,
            [
                row("objects", "array of object", true, ""),
                row("objects[].status", "`\"a\"`, `\"b\"`", false, "Why."),
                row("ok", "`true`", true, "Always `true`."),
                row("ring", "object or null", false, "The ring."),
                row(
                    "ring.center_px",
                    "array of 2 × number",
                    true,
                    "Its centre, see `Ring`."
                ),
                row("seq", "integer or null", false, "The frame."),
            ]
        );
        assert_eq!(
            variants(&schema["$defs"]["Status"]),
            [
                ("a".to_string(), "First.".to_string()),
                ("b".into(), "Second line.".into())
            ]
        );
    }
}
