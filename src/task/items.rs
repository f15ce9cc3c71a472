//! Parse errors inside a list of a task file (`[[bodies]]`, their `joints` and `shapes`,
//! `[[models]]`, `[world]` shapes) name the item: `bodies[1] 'pusher': missing field
//! `friction``, after the TOML parser's line, column and excerpt.

use serde::Deserialize;
use std::ops::Range;
use toml::Spanned;

/// The lists of a task file, each item with its place in the text; everything else ignored.
#[derive(Deserialize)]
struct Lists {
    #[serde(default)]
    bodies: Vec<Spanned<Item>>,
    #[serde(default)]
    models: Vec<Spanned<Item>>,
    #[serde(default)]
    world: Option<World>,
}

/// `[world]`.
#[derive(Deserialize)]
struct World {
    #[serde(default)]
    shapes: Vec<Spanned<toml::Value>>,
}

/// An item of a list: its name (or file), and its own lists.
#[derive(Deserialize)]
struct Item {
    #[serde(default)]
    name: Option<toml::Value>,
    #[serde(default)]
    file: Option<toml::Value>,
    #[serde(default)]
    joints: Vec<Spanned<Item>>,
    #[serde(default)]
    shapes: Vec<Spanned<toml::Value>>,
}

/// ` 'name'` (or ` 'file'`), when the item gives one as a string.
fn label(name: Option<&toml::Value>) -> String {
    match name.and_then(|v| v.as_str()) {
        Some(n) => format!(" '{n}'"),
        None => String::new(),
    }
}

/// Whether the item at `span` holds `at`. An item of an array of tables (`[[bodies]]`) spans
/// only its header in the text: its keys run to the next table header.
fn holds(text: &str, span: Range<usize>, at: &Range<usize>) -> bool {
    let mut end = span.end;
    if text.get(span.start..).is_some_and(|t| t.starts_with("[[")) {
        let header = |line: &str| {
            let l = line.trim_start_matches('[');
            line.starts_with('[') && l.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        };
        let rest = &text[span.end..];
        end = span.end
            + rest
                .split_inclusive('\n')
                .scan(0, |offset, line| {
                    let start = *offset;
                    *offset += line.len();
                    Some((start, line))
                })
                .find(|(start, line)| *start > 0 && header(line))
                .map_or(rest.len(), |(start, _)| start);
    }
    span.start <= at.start && at.end <= end
}

/// The item of `list` (called `key`) whose text holds `at`, as `key[i] 'name'`, with the
/// innermost item of its own lists after a comma.
fn find(text: &str, key: &str, list: &[Spanned<Item>], at: &Range<usize>) -> Option<String> {
    let (i, item) = list.iter().enumerate().find(|(_, it)| holds(text, it.span(), at))?;
    let item = item.get_ref();
    let here = format!("{key}[{i}]{}", label(item.name.as_ref().or(item.file.as_ref())));
    let inner = find(text, "joints", &item.joints, at).or_else(|| find_shape(&item.shapes, at));
    Some(match inner {
        Some(inner) => format!("{here}, {inner}"),
        None => here,
    })
}

/// The shape of `shapes` that holds `at`. An error inside a shape spans the whole list (shapes
/// are read through their `type`): then it is the first that does not read as a shape.
fn find_shape(shapes: &[Spanned<toml::Value>], at: &Range<usize>) -> Option<String> {
    let (first, last) = (shapes.first()?.span(), shapes.last()?.span());
    let i = match shapes.iter().position(|s| s.span().start <= at.start && at.end <= s.span().end) {
        Some(i) => i,
        None if at.start <= first.start && last.end <= at.end => {
            shapes.iter().position(|s| crate::model::ShapeSpec::deserialize(s.get_ref().clone()).is_err())?
        }
        None => return None,
    };
    Some(format!("shapes[{i}]{}", label(shapes[i].get_ref().get("name"))))
}

/// Which list item of `text` the parse error `e` is in (`bodies[1] 'pusher'`), if any.
fn locate(text: &str, e: &toml::de::Error) -> Option<String> {
    let at = e.span()?;
    let lists: Lists = toml::from_str(text).ok()?;
    find(text, "bodies", &lists.bodies, &at)
        .or_else(|| find(text, "models", &lists.models, &at))
        .or_else(|| lists.world.and_then(|w| find_shape(&w.shapes, &at)).map(|s| format!("world.{s}")))
}

/// The message of parse error `e` of task text `text`, its last line (the parser's message)
/// preceded by the list item it is in, and a hint when a shape gives both `origin` and its
/// other name `position`.
pub(super) fn located_message(text: &str, e: &toml::de::Error) -> String {
    let full = e.to_string();
    let message = e.message();
    let mut new = match locate(text, e) {
        Some(item) => format!("{item}: {message}"),
        None => message.to_string(),
    };
    if message.contains("duplicate field `origin`") {
        new.push_str(" (`position` is another name for a shape's `origin`: give one of them)");
    }
    match full.rfind(message) {
        Some(k) => format!("{}{new}{}", &full[..k], &full[k + message.len()..]),
        None => format!("{full}\n{new}"),
    }
}

#[cfg(test)]
mod tests {
    use crate::task::{PLANAR_PUSHING, Task};

    fn parse_error(text: &str) -> String {
        Task::parse(text, "t.toml").map(|_| ()).unwrap_err().to_string()
    }

    #[test]
    fn a_missing_body_field_names_the_body() {
        let text = PLANAR_PUSHING.replacen("friction = 0.5", "", 1);
        assert_ne!(text, PLANAR_PUSHING);
        let e = parse_error(&text);
        assert!(e.contains("bodies[0] 'box': missing field `friction`"), "{e}");
        assert!(e.contains("line "), "keeps the parser's line: {e}");
    }
}
