//! Helpers shared by the subcommands: task loading, vector flags, JSON output.

use anyhow::{Result, anyhow};
use contactplan::task::Task;
use std::path::Path;

/// Loads `--task` (a path, or the name of a built-in task); default: built-in planar pushing.
pub fn load_task(task: Option<&Path>) -> Result<Task> {
    match task {
        None => Ok(Task::builtin("planar_pushing").expect("built-in task")),
        Some(p) => {
            if !p.exists()
                && let Some(t) = p.to_str().and_then(Task::builtin)
            {
                return Ok(t);
            }
            Ok(Task::load(p)?)
        }
    }
}

/// Parses a comma-separated vector flag such as `--q 0,0,0,-0.65,0`, checking its length (if
/// given) and that every value is finite.
pub fn parse_vec(flag: &str, text: &str, len: Option<(usize, &str)>) -> Result<Vec<f64>> {
    let mut v = Vec::new();
    for part in text.split(',') {
        let p = part.trim();
        let x: f64 = p.parse().map_err(|_| anyhow!("{flag} = {text:?}: `{p}` is not a number"))?;
        if !x.is_finite() {
            return Err(anyhow!("{flag} = {text:?}: every value must be finite (got `{p}`)"));
        }
        v.push(x);
    }
    if let Some((n, what)) = len
        && v.len() != n
    {
        return Err(anyhow!("{flag} = {text:?}: expected {n} values ({what}), got {}", v.len()));
    }
    Ok(v)
}

/// Prints a JSON value on stdout.
pub fn print_json(v: &serde_json::Value) {
    println!("{}", serde_json::to_string_pretty(v).expect("JSON values serialize"));
}
