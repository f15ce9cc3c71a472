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
    shapes: Vec<Spanned<Item>>,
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
    shapes: Vec<Spanned<Item>>,
}

impl Item {
    /// ` 'name'` (or ` 'file'`), when the item gives one as a string.
    fn label(&self) -> String {
        match self.name.as_ref().or(self.file.as_ref()).and_then(|v| v.as_str()) {
            Some(n) => format!(" '{n}'"),
            None => String::new(),
        }
    }
}

/// The item of `list` (called `key`) whose text holds `at`, as `key[i] 'name'`, with the
/// innermost item of its own lists after a comma.
fn find(key: &str, list: &[Spanned<Item>], at: &Range<usize>) -> Option<String> {
    let (i, item) = list.iter().enumerate().find(|(_, it)| {
        let s = it.span();
        s.start <= at.start && at.end <= s.end
    })?;
    let item = item.get_ref();
    let here = format!("{key}[{i}]{}", item.label());
    let inner = find("joints", &item.joints, at).or_else(|| find("shapes", &item.shapes, at));
    Some(match inner {
        Some(inner) => format!("{here}, {inner}"),
        None => here,
    })
}

/// Which list item of `text` the parse error `e` is in (`bodies[1] 'pusher'`), if any.
fn locate(text: &str, e: &toml::de::Error) -> Option<String> {
    let at = e.span()?;
    let lists: Lists = toml::from_str(text).ok()?;
    find("bodies", &lists.bodies, &at)
        .or_else(|| find("models", &lists.models, &at))
        .or_else(|| lists.world.and_then(|w| find("world.shapes", &w.shapes, &at)))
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
