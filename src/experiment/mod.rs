//! Experiments: a grid of tasks x variants x seeds (a TOML spec, [`spec`]), run in parallel,
//! one result row appended per finished run ([`results`]), resumable and shardable
//! ([`grid::Shard`]), summarized from the rows alone ([`summary`], [`plots`]).
//!
//! The layer sits above the planner and the sampler: a run is a planning run of the task's query
//! (kind `planner`) or a sampler run at its start object pose with its n-best metric (kind
//! `sampler`), with the variant's settings. Every run executes on a one-thread rayon pool of its
//! own and the runs spread over `threads` such pools, so a run's result does not depend on the
//! thread count and its wall time is its own.
//!
//! Output folder: `results.jsonl` (unsharded) or `results-<K>of<N>.jsonl` (shard K of N), one
//! JSON row per run; the summary reads every `results*.jsonl` of the folder, so shards that write
//! into one folder (or files concatenated into one) merge. `summary.json`, `summary.md`,
//! `results.csv` and the PNG plots are rewritten from all rows after each invocation.

pub mod grid;
pub mod plots;
pub mod results;
pub mod run;
pub mod spec;
pub mod summary;

pub use grid::{RunKey, Shard, enumerate};
pub use results::{ReadRows, ResultsWriter, Row};
pub use run::RunContext;
pub use spec::{Kind, Spec, SpecError};
pub use summary::{Summary, summarize};

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// How to run an experiment.
pub struct Options<'a> {
    /// Output folder (created if missing).
    pub out: PathBuf,
    /// The shard of the grid to run.
    pub shard: Shard,
    /// Runs in parallel (each single-threaded), >= 1.
    pub threads: usize,
    /// Set to stop: running runs stop after their current iteration and are not recorded; no
    /// new run starts.
    pub interrupt: Option<&'a AtomicBool>,
    /// Called after each recorded run.
    pub progress: Option<&'a (dyn Fn(&Row) + Sync)>,
}

/// What an invocation did.
#[derive(Clone, Debug)]
pub struct Report {
    /// Runs of this shard in the grid.
    pub shard_runs: usize,
    /// Of those, already in the folder's results (skipped).
    pub skipped: usize,
    /// Runs executed and recorded now, by id, in the order they finished.
    pub executed: Vec<String>,
    /// Of those, runs that failed with an error.
    pub failed: usize,
    /// Whether the interrupt stopped it before every run was recorded.
    pub interrupted: bool,
    /// The results file appended to.
    pub results_file: PathBuf,
    /// Files written by the summary.
    pub written: Vec<PathBuf>,
    /// The summary of every row in the folder.
    pub summary: Summary,
}

/// The runs of `spec`'s shard that the rows do not have yet.
pub fn pending(spec: &Spec, shard: Shard, done: &ReadRows) -> Vec<RunKey> {
    let have: std::collections::HashSet<&str> = done.rows.iter().map(|r| r.id.as_str()).collect();
    enumerate(spec).into_iter().filter(|k| shard.contains(k) && !have.contains(k.id.as_str())).collect()
}

/// Runs the pending runs of `o.shard` of `spec` into `o.out`, then rewrites the summary of every
/// row in the folder.
pub fn run_experiment(spec: &Spec, o: &Options<'_>) -> Result<Report, String> {
    std::fs::create_dir_all(&o.out).map_err(|e| format!("--out {}: cannot create: {e}", o.out.display()))?;
    let done = results::read_dir(&o.out)?;
    check_recorded(spec, &o.out, &done)?;
    let shard_runs = enumerate(spec).into_iter().filter(|k| o.shard.contains(k)).count();
    let todo = pending(spec, o.shard, &done);
    let skipped = shard_runs - todo.len();
    let results_file = o.out.join(o.shard.results_file());
    let writer = ResultsWriter::open(&results_file)
        .map_err(|e| format!("{}: cannot write: {e}", results_file.display()))?;
    let (executed, failed) = run_runs(spec, o, &todo, writer)?;
    let interrupted = skipped + executed.len() < shard_runs;
    let (summary, written) = write_summary(&o.out, spec.description.as_deref())?;
    Ok(Report { shard_runs, skipped, failed, executed, interrupted, results_file, written, summary })
}

/// Checks an output folder before any run (the check [`run_experiment`] makes first): a folder
/// holding rows of another experiment, or of a run of this one recorded with other overrides,
/// is refused, as is one whose results cannot be read. A missing folder is fine.
pub fn check_out(spec: &Spec, out: &Path) -> Result<(), String> {
    if !out.exists() {
        return Ok(());
    }
    check_recorded(spec, out, &results::read_dir(out)?)
}

/// Refuses a folder whose rows are of another experiment, or of a run of this one recorded with
/// other overrides (the spec was edited: the run would be skipped silently and mixed into the
/// summary).
fn check_recorded(spec: &Spec, out: &Path, done: &ReadRows) -> Result<(), String> {
    if let Some(r) = done.rows.iter().find(|r| r.spec != spec.name) {
        return Err(format!(
            "--out {}: holds results of the experiment `{}` ({}), not `{}`; choose another folder",
            out.display(),
            r.spec,
            r.id,
            spec.name
        ));
    }
    // A recorded run with the same id but other settings (the spec was edited) would be
    // skipped silently and mixed into the summary: refuse.
    for k in enumerate(spec) {
        if let Some(r) = done.rows.iter().find(|r| r.id == k.id) {
            let now = spec.overrides_text(k.task, k.variant);
            if r.settings != now {
                let text = |m: &std::collections::BTreeMap<String, String>| {
                    let v: Vec<String> = m.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    if v.is_empty() { "none".to_string() } else { v.join(", ") }
                };
                return Err(format!(
                    "--out {}: run {} is recorded with the overrides ({}), the spec now gives ({}); use another folder for the edited spec",
                    out.display(),
                    k.id,
                    text(&r.settings),
                    text(&now)
                ));
            }
        }
    }
    Ok(())
}

/// Runs `todo` on `o.threads` workers (one single-threaded rayon pool each), appending each row
/// to `writer` as it ends, until done, interrupted or a write fails (the error); returns the ids
/// run, in order of completion, and how many ended in `error`.
fn run_runs(
    spec: &Spec,
    o: &Options<'_>,
    todo: &[RunKey],
    writer: ResultsWriter,
) -> Result<(Vec<String>, usize), String> {
    let writer = Mutex::new(writer);
    let ctx = RunContext { git: results::git_revision(), machine: results::Machine::current() };
    let next = AtomicUsize::new(0);
    let executed = Mutex::new(Vec::new());
    let failed = AtomicUsize::new(0);
    let write_error: Mutex<Option<String>> = Mutex::new(None);
    let stop = AtomicBool::new(false);
    let stopped = || stop.load(Ordering::SeqCst) || o.interrupt.is_some_and(|f| f.load(Ordering::SeqCst));
    let worker = || {
        let pool = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
            Ok(p) => p,
            Err(e) => {
                *write_error.lock().unwrap_or_else(|p| p.into_inner()) =
                    Some(format!("cannot start a thread: {e}"));
                stop.store(true, Ordering::SeqCst);
                return;
            }
        };
        loop {
            if stopped() {
                return;
            }
            let i = next.fetch_add(1, Ordering::SeqCst);
            let Some(key) = todo.get(i) else { return };
            let Some(row) = pool.install(|| run::execute(spec, key, &ctx, o.interrupt)) else { return };
            let mut w = writer.lock().unwrap_or_else(|p| p.into_inner());
            if let Err(e) = w.append(&row) {
                *write_error.lock().unwrap_or_else(|p| p.into_inner()) =
                    Some(format!("{}: cannot write: {e}", w.path().display()));
                stop.store(true, Ordering::SeqCst);
                return;
            }
            drop(w);
            if row.status == "error" {
                failed.fetch_add(1, Ordering::SeqCst);
            }
            executed.lock().unwrap_or_else(|p| p.into_inner()).push(row.id.clone());
            if let Some(p) = o.progress {
                p(&row);
            }
        }
    };
    std::thread::scope(|s| {
        for _ in 0..o.threads.max(1).min(todo.len().max(1)) {
            s.spawn(worker);
        }
    });
    if let Some(e) = write_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    let executed = executed.into_inner().unwrap_or_else(|p| p.into_inner());
    Ok((executed, failed.into_inner()))
}

/// Writes `path` through a temporary file and a rename (shards may summarize into one folder at
/// the same time).
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Reads every `results*.jsonl` of `dir` and writes `summary.json`, `summary.md`, `results.csv`
/// and the plots there; returns the summary and the files written.
pub fn write_summary(dir: &Path, description: Option<&str>) -> Result<(Summary, Vec<PathBuf>), String> {
    let rows = results::read_dir(dir)?;
    if rows.files.is_empty() {
        return Err(format!("{}: no results*.jsonl files", dir.display()));
    }
    let summary = summarize(&rows.rows);
    let mut written = Vec::new();
    let plots = plots::draw(&summary, dir)?;
    written.extend(plots.iter().map(|p| dir.join(p)));
    let json = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    for (name, bytes) in [
        ("summary.json", json.into_bytes()),
        ("summary.md", summary::markdown(&summary, description, &plots).into_bytes()),
        ("results.csv", results::to_csv(&sorted(&rows.rows)).into_bytes()),
    ] {
        let p = dir.join(name);
        write_atomic(&p, &bytes)?;
        written.push(p);
    }
    Ok((summary, written))
}

/// Rows in the grid's order (task, variant, seed).
pub fn sorted(rows: &[Row]) -> Vec<Row> {
    let mut v = rows.to_vec();
    v.sort_by_key(|r| (r.task_index, r.variant_index, r.seed));
    v
}
