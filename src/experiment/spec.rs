//! Experiment specs: the TOML file that names the tasks, the variants and the seeds of a grid of
//! runs, and the settings each variant overrides.
//!
//! ```toml
//! name = "regrasp_ablation"        # optional: default the file's stem
//! description = "..."              # optional, copied into summary.md
//! kind = "planner"                 # "planner" (the RRT) or "sampler" (the contact sampler)
//! seeds = 20                       # 20: seeds 0..19; or a list [1, 5, 9]
//! set = { "planner.max_nodes" = 2000 }   # optional: applied to every task
//!
//! [[tasks]]
//! task = "planar_pushing"          # a built-in task, or a task file (relative to this file)
//! name = "pushing"                 # optional label (default: the task's name)
//! planner.time_limit = 10.0        # overrides: dotted keys, or set = { "planner.time_limit" = 10.0 }
//!
//! [[variants]]
//! name = "goal"
//! planner.regrasp = "goal"
//! per_task.pushing = { "planner.max_nodes" = 500 }   # optional: this variant on one task
//! ```
//!
//! An override key is a dotted path into the task file (`planner.regrasp`, `sampler.kappa`,
//! `query.goal`, `dynamics.h`); its value replaces the task file's. Overrides apply in the order
//! task file < the spec's `set` < the task entry's < the variant's < the variant's `per_task`
//! entry for the task, to the TOML of the task
//! before it is parsed, so the task's own validation checks every overridden value.

use crate::task::Task;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The sections of a task file an override may address.
pub const SECTIONS: [&str; 10] =
    ["task", "dynamics", "bodies", "models", "world", "contacts", "query", "sampler", "trajopt", "planner"];

/// What one run of an experiment does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Plans from the task's start to its goal with the RRT (`[planner]` settings).
    Planner,
    /// Runs the contact sampler at the task's start object pose towards its goal and measures
    /// the n-best metric of the result (`[sampler]` settings).
    Sampler,
}

impl Kind {
    /// `planner` or `sampler`.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Planner => "planner",
            Kind::Sampler => "sampler",
        }
    }
}

/// One override: a dotted key path into the task file and its new value.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// Dotted key (`planner.regrasp`).
    pub key: String,
    /// The value.
    pub value: toml::Value,
}

/// A task of the grid, loaded once per variant.
#[derive(Clone, Debug)]
pub struct TaskEntry {
    /// Label in results and tables (unique in the spec).
    pub label: String,
    /// The `task` field as written.
    pub task: String,
    /// The task's overrides (the spec's `set` first).
    pub overrides: Vec<Override>,
}

/// A variant of the grid.
#[derive(Clone, Debug)]
pub struct VariantEntry {
    /// Label in results and tables (unique in the spec).
    pub name: String,
    /// The variant's overrides.
    pub overrides: Vec<Override>,
    /// Further overrides of this variant on one task (by task label), applied last: budgets
    /// that differ per task and variant (equal-time comparisons).
    pub per_task: BTreeMap<String, Vec<Override>>,
}

/// A loaded, validated experiment spec: every task x variant combination already parsed.
#[derive(Clone, Debug)]
pub struct Spec {
    /// Where it came from.
    pub path: PathBuf,
    /// The experiment's name (the file's stem unless given).
    pub name: String,
    /// Free text.
    pub description: Option<String>,
    /// What a run does.
    pub kind: Kind,
    /// The seeds, in order, each distinct.
    pub seeds: Vec<u64>,
    /// Tasks, in order.
    pub tasks: Vec<TaskEntry>,
    /// Variants, in order.
    pub variants: Vec<VariantEntry>,
    /// `cells[t][v]`: task `t` with variant `v`'s settings.
    pub cells: Vec<Vec<Task>>,
}

/// A spec that cannot be used: names the file, the field and the value.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct SpecError {
    /// The spec file.
    pub file: String,
    /// What is wrong (field, value, reason).
    pub message: String,
}

fn table_overrides(prefix: &str, t: &toml::Table, out: &mut Vec<Override>) {
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        // Sections nest (dotted keys); a section's fields are leaves, whatever their type.
        match v {
            toml::Value::Table(inner) if prefix.is_empty() => table_overrides(&key, inner, out),
            _ => out.push(Override { key, value: v.clone() }),
        }
    }
}

/// Reads the overrides of a `[[tasks]]` or `[[variants]]` entry: its `set` table and its section
/// tables; `allowed` are its other keys.
fn entry_overrides(
    file: &str,
    what: &str,
    entry: &toml::Table,
    allowed: &[&str],
) -> Result<Vec<Override>, SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    let mut out = Vec::new();
    for (k, v) in entry {
        if allowed.contains(&k.as_str()) {
            continue;
        }
        if k == "set" {
            let t = v
                .as_table()
                .ok_or_else(|| err(format!("{what}.set = {v}: expected a table of overrides")))?;
            for (key, value) in t {
                check_key(file, &format!("{what}.set"), key)?;
                out.push(Override { key: key.clone(), value: value.clone() });
            }
        } else if SECTIONS.contains(&k.as_str()) {
            let t = v.as_table().ok_or_else(|| {
                err(format!("{what}.{k} = {v}: expected a table of overrides (e.g. {k}.field = value)"))
            })?;
            let mut o = Vec::new();
            table_overrides(k, t, &mut o);
            out.extend(o);
        } else {
            let mut known: Vec<&str> = allowed.to_vec();
            known.push("set");
            known.extend(SECTIONS);
            return Err(err(format!("{what}: unknown key `{k}` (expected one of: {})", known.join(", "))));
        }
    }
    Ok(out)
}

fn check_key(file: &str, what: &str, key: &str) -> Result<(), SpecError> {
    let first = key.split('.').next().unwrap_or_default();
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() < 2 || parts.iter().any(|p| p.is_empty()) || !SECTIONS.contains(&first) {
        return Err(SpecError {
            file: file.into(),
            message: format!(
                "{what}: key \"{key}\": expected a dotted path into the task file, <section>.<field>, the section one of {}",
                SECTIONS.join(", ")
            ),
        });
    }
    Ok(())
}

/// Sets the dotted `key` of `root` to `value`, creating missing tables; errors when a prefix of
/// the path is not a table.
pub fn apply_override(root: &mut toml::Table, key: &str, value: &toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = root;
    for (i, p) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| format!("`{}` is not a table in the task file", parts[..=i].join(".")))?;
    }
    t.insert(parts[parts.len() - 1].to_string(), value.clone());
    Ok(())
}

/// The task text and origin of a `task` field: a built-in name, or a file relative to the spec's
/// directory (then to the current directory).
fn task_source(file: &str, base: &Path, what: &str, task: &str) -> Result<(String, String), SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    for cand in [base.join(task), PathBuf::from(task)] {
        if cand.is_file() {
            let text = std::fs::read_to_string(&cand)
                .map_err(|e| err(format!("{what}.task = \"{task}\": cannot read {}: {e}", cand.display())))?;
            return Ok((text, cand.display().to_string()));
        }
    }
    match task {
        "planar_pushing" => Ok((crate::task::PLANAR_PUSHING.to_string(), format!("built-in:{task}"))),
        "planar_hand" => Ok((crate::task::PLANAR_HAND.to_string(), format!("built-in:{task}"))),
        _ => Err(err(format!(
            "{what}.task = \"{task}\": no such file (relative to {} or the current directory) or built-in task ({})",
            if base.as_os_str().is_empty() { ".".to_string() } else { base.display().to_string() },
            Task::BUILTIN_NAMES.join(", ")
        ))),
    }
}

/// The string field `k` of the spec's top level, if present.
fn str_field(file: &str, root: &toml::Table, k: &str) -> Result<Option<String>, SpecError> {
    match root.get(k) {
        None => Ok(None),
        Some(toml::Value::String(s)) => Ok(Some(s.clone())),
        Some(v) => Err(SpecError { file: file.into(), message: format!("{k} = {v}: expected a string") }),
    }
}

/// `name` (default: the file stem of `path`), `description` and `kind`.
fn parse_header(
    file: &str,
    root: &toml::Table,
    path: &Path,
) -> Result<(String, Option<String>, Kind), SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    let name = match str_field(file, root, "name")? {
        Some(n) => n,
        None => path.file_stem().and_then(|s| s.to_str()).unwrap_or("experiment").to_string(),
    };
    if name.is_empty() || name.contains(['/', '\\']) {
        return Err(err(format!("name = \"{name}\": must be non-empty, without path separators")));
    }
    let description = str_field(file, root, "description")?;
    let kind = match str_field(file, root, "kind")?.as_deref() {
        Some("planner") => Kind::Planner,
        Some("sampler") => Kind::Sampler,
        Some(k) => return Err(err(format!("kind = \"{k}\": expected \"planner\" or \"sampler\""))),
        None => return Err(err("missing `kind` (\"planner\" or \"sampler\")".into())),
    };
    Ok((name, description, kind))
}

/// `seeds`: a count `n` (seeds `0..n`) or a list, each seed distinct.
fn parse_seeds(file: &str, root: &toml::Table) -> Result<Vec<u64>, SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    let seeds: Vec<u64> = match root.get("seeds") {
        Some(toml::Value::Integer(n)) if *n >= 1 => (0..*n as u64).collect(),
        Some(toml::Value::Array(a)) if !a.is_empty() => {
            let mut s = Vec::new();
            for (i, v) in a.iter().enumerate() {
                match v.as_integer() {
                    Some(x) if x >= 0 => s.push(x as u64),
                    _ => return Err(err(format!("seeds[{i}] = {v}: expected an integer >= 0"))),
                }
            }
            s
        }
        Some(v) => {
            return Err(err(format!(
                "seeds = {v}: expected a count >= 1 or a non-empty list of integers >= 0"
            )));
        }
        None => return Err(err("missing `seeds` (a count, or a list of integers)".into())),
    };
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(err(format!("seeds: {} appears twice", w[0])));
    }
    Ok(seeds)
}

/// The top-level `set` table: overrides of every task.
fn parse_global(file: &str, root: &toml::Table) -> Result<Vec<Override>, SpecError> {
    let mut global = Vec::new();
    if let Some(v) = root.get("set") {
        let t = v.as_table().ok_or_else(|| SpecError {
            file: file.into(),
            message: format!("set = {v}: expected a table of overrides"),
        })?;
        for (key, value) in t {
            check_key(file, "set", key)?;
            global.push(Override { key: key.clone(), value: value.clone() });
        }
    }
    Ok(global)
}

/// The entries of the array of tables `k` (`tasks` or `variants`): at least one.
fn entries(file: &str, root: &toml::Table, k: &str) -> Result<Vec<toml::Table>, SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    match root.get(k) {
        Some(toml::Value::Array(a)) if !a.is_empty() => a
            .iter()
            .enumerate()
            .map(|(i, v)| v.as_table().cloned().ok_or_else(|| err(format!("{k}[{i}]: expected a table"))))
            .collect(),
        _ => Err(err(format!("missing `[[{k}]]`: at least one entry"))),
    }
}

/// `[[tasks]]`: each task (a built-in name or file), its label (empty: named later from the task
/// file) and its overrides after the `global` ones.
fn parse_tasks(file: &str, root: &toml::Table, global: &[Override]) -> Result<Vec<TaskEntry>, SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    let mut tasks = Vec::new();
    for (i, t) in entries(file, root, "tasks")?.iter().enumerate() {
        let what = format!("tasks[{i}]");
        let task = match t.get("task") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(v) => return Err(err(format!("{what}.task = {v}: expected a string"))),
            None => return Err(err(format!("{what}: missing `task` (a built-in task or a task file)"))),
        };
        let label = match t.get("name") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(v) => return Err(err(format!("{what}.name = {v}: expected a string"))),
            None => String::new(),
        };
        let mut overrides = global.to_vec();
        overrides.extend(entry_overrides(file, &what, t, &["task", "name"])?);
        tasks.push(TaskEntry { label, task, overrides });
    }
    Ok(tasks)
}

/// `[[variants]]`: each variant's distinct name, overrides and per-task overrides.
fn parse_variants(file: &str, root: &toml::Table) -> Result<Vec<VariantEntry>, SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    let mut variants = Vec::new();
    for (i, t) in entries(file, root, "variants")?.iter().enumerate() {
        let what = format!("variants[{i}]");
        let name = match t.get("name") {
            Some(toml::Value::String(s)) if !s.is_empty() && !s.contains('/') => s.clone(),
            Some(v) => {
                return Err(err(format!("{what}.name = {v}: expected a non-empty string without '/'")));
            }
            None => return Err(err(format!("{what}: missing `name`"))),
        };
        if variants.iter().any(|v: &VariantEntry| v.name == name) {
            return Err(err(format!("{what}.name = \"{name}\": two variants have this name")));
        }
        let overrides = entry_overrides(file, &what, t, &["name", "description", "per_task"])?;
        let mut per_task = BTreeMap::new();
        if let Some(v) = t.get("per_task") {
            let pt = v.as_table().ok_or_else(|| {
                err(format!(
                    "{what}.per_task = {v}: expected a table <task label> = {{ \"key\" = value, ... }}"
                ))
            })?;
            for (label, o) in pt {
                let o = o.as_table().ok_or_else(|| {
                    err(format!("{what}.per_task.{label} = {o}: expected a table of overrides"))
                })?;
                let mut list = Vec::new();
                for (key, value) in o {
                    check_key(file, &format!("{what}.per_task.{label}"), key)?;
                    list.push(Override { key: key.clone(), value: value.clone() });
                }
                per_task.insert(label.clone(), list);
            }
        }
        variants.push(VariantEntry { name, overrides, per_task });
    }
    Ok(variants)
}

/// `cells[t][v]`: each task file with the task's, then the variant's, then its per-task
/// overrides applied, parsed as a task; names unlabelled tasks after their file's `task.name`.
fn build_cells(
    file: &str,
    base: &Path,
    tasks: &mut [TaskEntry],
    variants: &[VariantEntry],
) -> Result<Vec<Vec<Task>>, SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    let mut cells = Vec::new();
    for (ti, t) in tasks.iter_mut().enumerate() {
        let what = format!("tasks[{ti}]");
        let (text, origin) = task_source(file, base, &what, &t.task)?;
        let value: toml::Table = toml::from_str(&text)
            .map_err(|e| err(format!("{what}.task = \"{}\": {}", t.task, e.to_string().trim_end())))?;
        if t.label.is_empty() {
            t.label = value
                .get("task")
                .and_then(|x| x.get("name"))
                .and_then(|x| x.as_str())
                .unwrap_or(&t.task)
                .to_string();
        }
        let mut row = Vec::new();
        for v in variants {
            row.push(cell(file, &what, &value, &origin, t, v)?);
        }
        if t.label.contains('/') {
            return Err(err(format!("{what}.name = \"{}\": must not contain '/'", t.label)));
        }
        cells.push(row);
    }
    Ok(cells)
}

/// Task `t` (named `what`, its file's table `value` read from `origin`) with variant `v`.
fn cell(
    file: &str,
    what: &str,
    value: &toml::Table,
    origin: &str,
    t: &TaskEntry,
    v: &VariantEntry,
) -> Result<Task, SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    let mut table = value.clone();
    let extra = v.per_task.get(&t.label).map_or(&[][..], |x| &x[..]);
    for (o, source) in t
        .overrides
        .iter()
        .map(|o| (o, what.to_string()))
        .chain(v.overrides.iter().map(|o| (o, format!("variants `{}`", v.name))))
        .chain(extra.iter().map(|o| (o, format!("variants `{}` per_task.{}", v.name, t.label))))
    {
        apply_override(&mut table, &o.key, &o.value)
            .map_err(|m| err(format!("{source}: \"{}\" = {}: {m}", o.key, o.value)))?;
    }
    let text = toml::to_string(&table).map_err(|e| err(format!("{what} with variant `{}`: {e}", v.name)))?;
    Task::parse(&text, origin).map_err(|e| {
        let keys: Vec<String> = t
            .overrides
            .iter()
            .chain(&v.overrides)
            .chain(extra)
            .map(|o| format!("\"{}\" = {}", o.key, o.value))
            .collect();
        err(format!(
            "{what} (`{}`) with variant `{}` (overrides: {}): {}",
            t.task,
            v.name,
            if keys.is_empty() { "none".into() } else { keys.join(", ") },
            e
        ))
    })
}

/// Every `per_task` label names a task, and no two tasks share a label.
fn check_labels(file: &str, tasks: &[TaskEntry], variants: &[VariantEntry]) -> Result<(), SpecError> {
    let err = |message: String| SpecError { file: file.into(), message };
    for v in variants {
        if let Some(l) = v.per_task.keys().find(|l| !tasks.iter().any(|t| &t.label == *l)) {
            let labels: Vec<&str> = tasks.iter().map(|t| t.label.as_str()).collect();
            return Err(err(format!(
                "variants `{}`: per_task.{l}: no task has this label (tasks: {})",
                v.name,
                labels.join(", ")
            )));
        }
    }
    for (i, t) in tasks.iter().enumerate() {
        if tasks[..i].iter().any(|u| u.label == t.label) {
            return Err(err(format!(
                "tasks[{i}]: label `{}` is used twice; give the entries distinct `name`s",
                t.label
            )));
        }
    }
    Ok(())
}

impl Spec {
    /// Loads and validates a spec file, parsing every task with every variant's overrides.
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| SpecError { file: file.clone(), message: format!("cannot read: {e}") })?;
        Spec::parse(&text, path)
    }

    /// Parses spec text; `path` names it in errors and resolves task files (relative to its
    /// directory).
    pub fn parse(text: &str, path: &Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let err = |message: String| SpecError { file: file.clone(), message };
        let root: toml::Table =
            toml::from_str(text).map_err(|e| err(e.to_string().trim_end().to_string()))?;
        let base = path.parent().unwrap_or(Path::new("")).to_path_buf();
        let known = ["name", "description", "kind", "seeds", "set", "tasks", "variants"];
        if let Some(k) = root.keys().find(|k| !known.contains(&k.as_str())) {
            return Err(err(format!("unknown key `{k}` (expected one of: {})", known.join(", "))));
        }
        let (name, description, kind) = parse_header(&file, &root, path)?;
        let seeds = parse_seeds(&file, &root)?;
        let global = parse_global(&file, &root)?;
        let mut tasks = parse_tasks(&file, &root, &global)?;
        let variants = parse_variants(&file, &root)?;
        // Every combination, parsed now: a bad override is an error before any run.
        let cells = build_cells(&file, &base, &mut tasks, &variants)?;
        check_labels(&file, &tasks, &variants)?;
        Ok(Spec { path: path.to_path_buf(), name, description, kind, seeds, tasks, variants, cells })
    }

    /// The default output folder: `logs/experiments/<name>/`.
    pub fn default_out(&self) -> PathBuf {
        PathBuf::from("logs/experiments").join(&self.name)
    }

    /// The overrides in effect for task `t` with variant `v`, as `key = value` texts (for the
    /// results: what each variant means).
    pub fn overrides_text(&self, t: usize, v: usize) -> BTreeMap<String, String> {
        let variant = &self.variants[v];
        let extra = variant.per_task.get(&self.tasks[t].label).map_or(&[][..], |x| &x[..]);
        self.tasks[t]
            .overrides
            .iter()
            .chain(&variant.overrides)
            .chain(extra)
            .map(|o| (o.key.clone(), o.value.to_string()))
            .collect()
    }
}
