//! A JSON Schema validator for the subset of JSON Schema (draft 7) that the Foxglove schemas and our
//! own channel schemas use.
//!
//! Supported assertions: `type` (a name or a list of names: `null`, `boolean`, `object`, `array`,
//! `number`, `string`, `integer`), `properties`, `required`, `additionalProperties`, `items` (one
//! schema, or a list for tuples), `const`, `enum`, `oneOf`, `anyOf`, `allOf`, `minimum`, `maximum`,
//! `exclusiveMinimum`, `exclusiveMaximum`, `minItems`, `maxItems`. Annotations (`title`,
//! `description`, `$comment`, `contentEncoding`, `format`, ...) are ignored; any other keyword is
//! rejected by [`check_schema`] so that a schema is never silently half-checked.
//!
//! As in JSON Schema, an integral float such as `2.0` is an `integer`, and numbers compare by value
//! in `const` and `enum`. Errors name the JSON path of the first problem, e.g.
//! `entities[0].cubes[1].size.x: expected number, got string "1"`.

use serde_json::{Map, Value};
use std::fmt;

/// Validates `msg` against `schema`; the error names the JSON path of the first problem.
///
/// `null` where a number is expected is a type error (serde_json writes NaN and infinities as
/// `null`); non-finite numbers cannot occur in a [`Value`].
pub fn validate(schema: &Value, msg: &Value) -> Result<(), String> {
    check(schema, msg, &JsonPath::Root)
}

/// Checks that `schema` is a JSON Schema this validator fully understands: an object (or boolean)
/// using only the supported keywords, each with a well-formed value. The error names the keyword's
/// path inside the schema, e.g. `properties.nodes: unsupported keyword `pattern``.
pub fn check_schema(schema: &Value) -> Result<(), String> {
    if !schema.is_object() {
        return Err("(root): a JSON Schema must be an object".into());
    }
    check_schema_at(schema, &JsonPath::Root)
}

/// Checks that `msg` contains no `null` anywhere: the logs never write `null`, and serde_json turns
/// NaN and infinite numbers into `null`. The error names the JSON path of the first `null`.
pub fn check_no_null(msg: &Value) -> Result<(), String> {
    fn walk(v: &Value, path: &JsonPath) -> Result<(), String> {
        match v {
            Value::Null => Err(format!("{path}: null (a NaN or infinite number serializes as null)")),
            Value::Array(items) => {
                items.iter().enumerate().try_for_each(|(i, x)| walk(x, &JsonPath::Index(path, i)))
            }
            Value::Object(m) => m.iter().try_for_each(|(k, x)| walk(x, &JsonPath::Key(path, k))),
            _ => Ok(()),
        }
    }
    walk(msg, &JsonPath::Root)
}

/// A JSON path built on the stack while descending; formatted only for an error message.
#[derive(Clone, Copy)]
enum JsonPath<'a> {
    Root,
    Key(&'a JsonPath<'a>, &'a str),
    Index(&'a JsonPath<'a>, usize),
}

impl fmt::Display for JsonPath<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn write(p: &JsonPath, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            match p {
                JsonPath::Root => Ok(()),
                JsonPath::Key(JsonPath::Root, k) => write!(f, "{k}"),
                JsonPath::Key(parent, k) => {
                    write(parent, f)?;
                    write!(f, ".{k}")
                }
                JsonPath::Index(parent, i) => {
                    write(parent, f)?;
                    write!(f, "[{i}]")
                }
            }
        }
        match self {
            JsonPath::Root => write!(f, "(root)"),
            p => write(p, f),
        }
    }
}

const TYPE_NAMES: &[&str] = &["null", "boolean", "object", "array", "number", "string", "integer"];

/// The JSON Schema type name of a value (`integer` for integral numbers).
fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Object(_) => "object",
        Value::Array(_) => "array",
        Value::String(_) => "string",
        Value::Number(_) if is_integer(v) => "integer",
        Value::Number(_) => "number",
    }
}

fn is_integer(v: &Value) -> bool {
    match v {
        Value::Number(n) => n.is_i64() || n.is_u64() || n.as_f64().is_some_and(|x| x.fract() == 0.0),
        _ => false,
    }
}

fn has_type(v: &Value, t: &str) -> bool {
    match t {
        "null" => v.is_null(),
        "boolean" => v.is_boolean(),
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        "integer" => is_integer(v),
        _ => false,
    }
}

/// A short rendering of a value for error messages.
fn show(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 { format!("{}...", s.chars().take(37).collect::<String>()) } else { s }
}

/// `got null` gets a hint: a NaN or an infinity in Rust becomes `null` in serde_json.
fn got(v: &Value) -> String {
    match v {
        Value::Null => "got null (a NaN or infinite number serializes as null)".into(),
        Value::Object(_) | Value::Array(_) => format!("got {}", kind(v)),
        _ => format!("got {} {}", kind(v), show(v)),
    }
}

/// JSON equality with numbers compared by value (`2 == 2.0`).
fn json_eq(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => match (x.as_i64(), y.as_i64(), x.as_u64(), y.as_u64()) {
            (Some(p), Some(q), _, _) => p == q,
            (_, _, Some(p), Some(q)) => p == q,
            _ => x.as_f64() == y.as_f64(),
        },
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| json_eq(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, p)| y.get(k).is_some_and(|q| json_eq(p, q)))
        }
        _ => a == b,
    }
}

fn check(schema: &Value, v: &Value, path: &JsonPath) -> Result<(), String> {
    let s = match schema {
        Value::Object(s) => s,
        Value::Bool(true) => return Ok(()),
        Value::Bool(false) => return Err(format!("{path}: no value is allowed here")),
        _ => return Err(format!("{path}: the schema here is not an object")),
    };
    match s.get("type") {
        Some(Value::String(t)) if !has_type(v, t) => return Err(format!("{path}: expected {t}, {}", got(v))),
        Some(Value::Array(ts)) if !ts.iter().any(|t| t.as_str().is_some_and(|t| has_type(v, t))) => {
            let names: Vec<&str> = ts.iter().filter_map(Value::as_str).collect();
            return Err(format!("{path}: expected one of the types {}, {}", names.join(", "), got(v)));
        }
        _ => {}
    }
    if let Some(c) = s.get("const")
        && !json_eq(c, v)
    {
        return Err(format!("{path}: expected {}, {}", show(c), got(v)));
    }
    if let Some(Value::Array(options)) = s.get("enum")
        && !options.iter().any(|o| json_eq(o, v))
    {
        let list: Vec<String> = options.iter().map(show).collect();
        return Err(format!("{path}: expected one of {}, {}", list.join(", "), got(v)));
    }
    if let Some(Value::Array(alts)) = s.get("oneOf") {
        one_of(alts, v, path)?;
    }
    if let Some(Value::Array(alts)) = s.get("anyOf")
        && !alts.iter().any(|a| check(a, v, path).is_ok())
    {
        let first = alts.first().map(|a| check(a, v, path)).and_then(Result::err).unwrap_or_default();
        return Err(format!("{path}: matches none of the anyOf alternatives (the first says: {first})"));
    }
    if let Some(Value::Array(alts)) = s.get("allOf") {
        alts.iter().try_for_each(|a| check(a, v, path))?;
    }
    if let Value::Number(n) = v
        && let Some(x) = n.as_f64()
    {
        number_bounds(s, x, v, path)?;
    }
    match v {
        Value::Array(items) => array(s, items, path),
        Value::Object(m) => object(s, m, path),
        _ => Ok(()),
    }
}

fn one_of(alts: &[Value], v: &Value, path: &JsonPath) -> Result<(), String> {
    let matching = alts.iter().filter(|a| check(a, v, path).is_ok()).count();
    match matching {
        1 => Ok(()),
        0 if alts.iter().all(|a| a.get("const").is_some()) => {
            // The Foxglove enums: integer constants with a title each.
            let list: Vec<String> = alts
                .iter()
                .map(|a| match a.get("title").and_then(Value::as_str) {
                    Some(t) => format!("{} ({t})", show(&a["const"])),
                    None => show(&a["const"]),
                })
                .collect();
            Err(format!("{path}: expected one of {}, {}", list.join(", "), got(v)))
        }
        0 => {
            let first = alts.first().map(|a| check(a, v, path)).and_then(Result::err).unwrap_or_default();
            Err(format!("{path}: matches none of the oneOf alternatives (the first says: {first})"))
        }
        n => Err(format!("{path}: matches {n} of the oneOf alternatives, expected exactly one")),
    }
}

fn number_bounds(s: &Map<String, Value>, x: f64, v: &Value, path: &JsonPath) -> Result<(), String> {
    let bound = |k: &str| s.get(k).and_then(Value::as_f64);
    if let Some(m) = bound("minimum")
        && x < m
    {
        return Err(format!("{path}: {} is below the minimum {m}", show(v)));
    }
    if let Some(m) = bound("maximum")
        && x > m
    {
        return Err(format!("{path}: {} is above the maximum {m}", show(v)));
    }
    if let Some(m) = bound("exclusiveMinimum")
        && x <= m
    {
        return Err(format!("{path}: {} must be greater than {m}", show(v)));
    }
    if let Some(m) = bound("exclusiveMaximum")
        && x >= m
    {
        return Err(format!("{path}: {} must be less than {m}", show(v)));
    }
    Ok(())
}

fn array(s: &Map<String, Value>, items: &[Value], path: &JsonPath) -> Result<(), String> {
    if let Some(n) = s.get("minItems").and_then(Value::as_u64)
        && (items.len() as u64) < n
    {
        return Err(format!("{path}: expected at least {n} items, got {}", items.len()));
    }
    if let Some(n) = s.get("maxItems").and_then(Value::as_u64)
        && (items.len() as u64) > n
    {
        return Err(format!("{path}: expected at most {n} items, got {}", items.len()));
    }
    match s.get("items") {
        Some(Value::Array(tuple)) => items
            .iter()
            .zip(tuple)
            .enumerate()
            .try_for_each(|(i, (x, t))| check(t, x, &JsonPath::Index(path, i))),
        Some(item) => {
            items.iter().enumerate().try_for_each(|(i, x)| check(item, x, &JsonPath::Index(path, i)))
        }
        None => Ok(()),
    }
}

fn object(s: &Map<String, Value>, m: &Map<String, Value>, path: &JsonPath) -> Result<(), String> {
    if let Some(Value::Array(required)) = s.get("required") {
        for r in required.iter().filter_map(Value::as_str) {
            if !m.contains_key(r) {
                return Err(format!("{}: missing required field", JsonPath::Key(path, r)));
            }
        }
    }
    let props = s.get("properties").and_then(Value::as_object);
    let additional = s.get("additionalProperties");
    for (k, x) in m {
        let p = JsonPath::Key(path, k);
        match (props.and_then(|p| p.get(k)), additional) {
            (Some(ps), _) => check(ps, x, &p)?,
            (None, Some(Value::Bool(false))) => return Err(format!("{p}: unexpected field")),
            (None, Some(a)) => check(a, x, &p)?,
            (None, None) => {}
        }
    }
    Ok(())
}

/// Keywords that carry no assertion: accepted and ignored.
const ANNOTATIONS: &[&str] = &[
    "title",
    "description",
    "$comment",
    "$schema",
    "$id",
    "contentEncoding",
    "contentMediaType",
    "default",
    "examples",
    "format",
    "readOnly",
    "writeOnly",
    "deprecated",
];

fn check_schema_at(schema: &Value, path: &JsonPath) -> Result<(), String> {
    let s = match schema {
        Value::Bool(_) => return Ok(()),
        Value::Object(s) => s,
        _ => return Err(format!("{path}: a schema must be an object or a boolean")),
    };
    let bad = |k: &str, what: &str| Err(format!("{}: {what}", JsonPath::Key(path, k)));
    for (k, x) in s {
        let here = JsonPath::Key(path, k);
        match k.as_str() {
            "type" => {
                let ok = |t: &Value| t.as_str().is_some_and(|t| TYPE_NAMES.contains(&t));
                let fine = match x {
                    Value::Array(ts) => !ts.is_empty() && ts.iter().all(ok),
                    t => ok(t),
                };
                if !fine {
                    return bad(
                        k,
                        &format!("expected a type name ({}) or a list of them", TYPE_NAMES.join(", ")),
                    );
                }
            }
            "properties" => {
                let Some(props) = x.as_object() else { return bad(k, "expected an object of schemas") };
                for (name, p) in props {
                    check_schema_at(p, &JsonPath::Key(&here, name))?;
                }
            }
            "required" => {
                if !x.as_array().is_some_and(|r| r.iter().all(Value::is_string)) {
                    return bad(k, "expected a list of field names");
                }
            }
            "items" => match x {
                Value::Array(tuple) => {
                    for (i, t) in tuple.iter().enumerate() {
                        check_schema_at(t, &JsonPath::Index(&here, i))?;
                    }
                }
                item => check_schema_at(item, &here)?,
            },
            "additionalProperties" => check_schema_at(x, &here)?,
            "oneOf" | "anyOf" | "allOf" => {
                let Some(alts) = x.as_array().filter(|a| !a.is_empty()) else {
                    return bad(k, "expected a non-empty list of schemas");
                };
                for (i, a) in alts.iter().enumerate() {
                    check_schema_at(a, &JsonPath::Index(&here, i))?;
                }
            }
            "enum" => {
                if !x.is_array() {
                    return bad(k, "expected a list of values");
                }
            }
            "const" => {}
            "minimum" | "maximum" | "exclusiveMinimum" | "exclusiveMaximum" => {
                if !x.is_number() {
                    return bad(k, "expected a number");
                }
            }
            "minItems" | "maxItems" => {
                if x.as_u64().is_none() {
                    return bad(k, "expected a non-negative integer");
                }
            }
            a if ANNOTATIONS.contains(&a) => {}
            other => return bad(other, "unsupported keyword (the log validator cannot check it)"),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn err(schema: &Value, msg: Value) -> String {
        validate(schema, &msg).expect_err("must be rejected")
    }

    fn cube_schema() -> Value {
        let point = json!({"type": "object", "properties": {
            "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
            "required": ["x", "y", "z"]});
        json!({"type": "object", "properties": {
            "entities": {"type": "array", "items": {"type": "object", "properties": {
                "cubes": {"type": "array", "items": {"type": "object",
                    "properties": {"size": point}, "required": ["size"]}}}}}}})
    }

    #[test]
    fn the_path_of_a_nested_type_error_is_named() {
        let s = cube_schema();
        let good = json!({"entities": [{"cubes": [{"size": {"x": 1, "y": 2.5, "z": 3}}]}]});
        validate(&s, &good).unwrap();
        let bad = json!({"entities": [{"cubes": [
            {"size": {"x": 1, "y": 2, "z": 3}}, {"size": {"x": "1", "y": 2, "z": 3}}]}]});
        assert_eq!(err(&s, bad), "entities[0].cubes[1].size.x: expected number, got string \"1\"");
        let null = json!({"entities": [{"cubes": [{"size": {"x": 1, "y": null, "z": 3}}]}]});
        let e = err(&s, null);
        assert!(e.starts_with("entities[0].cubes[0].size.y: expected number, got null"), "{e}");
        assert_eq!(err(&s, json!([1])), "(root): expected object, got array");
    }

    #[test]
    fn a_missing_required_field_is_named() {
        let s = cube_schema();
        let e = err(&s, json!({"entities": [{"cubes": [{"size": {"x": 1, "z": 3}}]}]}));
        assert_eq!(e, "entities[0].cubes[0].size.y: missing required field");
    }

    #[test]
    fn integers_enums_and_ranges() {
        let s = json!({"type": "object", "properties": {
            "level": {"oneOf": [{"title": "DEBUG", "const": 1}, {"title": "INFO", "const": 2}]},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
            "k": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
            "e": {"enum": ["a", "b"]}}});
        validate(&s, &json!({"level": 2, "nsec": 5, "k": [1, 2.5], "e": "a"})).unwrap();
        validate(&s, &json!({"level": 2.0, "nsec": 5.0})).unwrap();
        assert_eq!(err(&s, json!({"level": 7})), "level: expected one of 1 (DEBUG), 2 (INFO), got integer 7");
        assert_eq!(err(&s, json!({"nsec": 1.5})), "nsec: expected integer, got number 1.5");
        assert_eq!(err(&s, json!({"nsec": -1})), "nsec: -1 is below the minimum 0");
        assert_eq!(
            err(&s, json!({"nsec": 1_000_000_000})),
            "nsec: 1000000000 is above the maximum 999999999"
        );
        assert_eq!(err(&s, json!({"k": [1]})), "k: expected at least 2 items, got 1");
        assert_eq!(err(&s, json!({"k": [1, 2, 3]})), "k: expected at most 2 items, got 3");
        assert_eq!(err(&s, json!({"k": [1, true]})), "k[1]: expected number, got boolean true");
        assert_eq!(err(&s, json!({"e": "c"})), "e: expected one of \"a\", \"b\", got string \"c\"");
    }

    #[test]
    fn additional_properties_and_combinators() {
        let s = json!({"type": "object", "properties": {"a": {"type": "integer"}}, "additionalProperties": false,
            "anyOf": [{"required": ["a"]}, {"required": ["b"]}]});
        validate(&s, &json!({"a": 1})).unwrap();
        assert_eq!(err(&s, json!({"a": 1, "c": 2})), "c: unexpected field");
        assert!(err(&s, json!({})).contains("anyOf"));
        let two = json!({"oneOf": [{"type": "number"}, {"type": "integer"}]});
        assert!(err(&two, json!(3)).contains("matches 2 of the oneOf alternatives"));
        validate(&two, &json!(3.5)).unwrap();
    }

    #[test]
    fn null_anywhere_is_found_with_its_path() {
        check_no_null(&json!({"a": [1, {"b": 2}], "c": "x"})).unwrap();
        let e = check_no_null(&json!({"a": [1, {"b": null}]})).unwrap_err();
        assert!(e.starts_with("a[1].b: null"), "{e}");
        assert!(check_no_null(&json!(null)).unwrap_err().starts_with("(root): null"));
    }

    #[test]
    fn schemas_outside_the_subset_are_rejected_by_keyword() {
        check_schema(&cube_schema()).unwrap();
        let e =
            check_schema(&json!({"type": "object", "properties": {"n": {"type": "string", "pattern": "x"}}}))
                .unwrap_err();
        assert_eq!(e, "properties.n.pattern: unsupported keyword (the log validator cannot check it)");
        assert!(check_schema(&json!({"type": "int"})).unwrap_err().starts_with("type: expected a type name"));
        assert!(check_schema(&json!({"required": "a"})).is_err());
        assert!(check_schema(&json!([1])).is_err());
    }
}
