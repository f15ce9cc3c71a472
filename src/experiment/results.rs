//! Result rows: one JSON line per finished run, appended and flushed as each run ends, read back
//! tolerating a final line cut short by a kill, and the same rows as CSV.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The machine a run ran on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// Host name (`unknown` when unavailable).
    pub hostname: String,
    /// Logical cores available to the process.
    pub cores: usize,
}

impl Machine {
    /// This machine.
    pub fn current() -> Machine {
        let hostname = std::fs::read_to_string("/etc/hostname")
            .ok()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .or_else(|| std::env::var("HOSTNAME").ok())
            .or_else(|| {
                std::process::Command::new("hostname")
                    .output()
                    .ok()
                    .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            })
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| "unknown".into());
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Machine { hostname, cores }
    }
}

/// The git revision of the current directory's repository (`git rev-parse HEAD`, with `-dirty`
/// when the work tree has uncommitted changes), or `unknown`.
pub fn git_revision() -> String {
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "HEAD"]) {
        Some(rev) if !rev.is_empty() => {
            let dirty =
                run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            if dirty { format!("{rev}-dirty") } else { rev }
        }
        _ => "unknown".into(),
    }
}

/// One finished run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Stable run id `<task>/<variant>/<seed>`.
    pub id: String,
    /// The experiment's name.
    pub spec: String,
    /// `planner` or `sampler`.
    pub kind: String,
    /// Task label.
    pub task: String,
    /// Task index in the spec (orders the summary).
    pub task_index: usize,
    /// Variant name.
    pub variant: String,
    /// Variant index in the spec (orders the summary).
    pub variant_index: usize,
    /// The run's seed.
    pub seed: u64,
    /// Planner: the plan status (`reached`, `node_limit`, `iteration_limit`, `time_limit`,
    /// `invalid_start`); sampler: `done`; either: `error` when the run failed.
    pub status: String,
    /// Planner: the goal was reached; sampler: the run produced a finite n-best metric.
    pub success: bool,
    /// Wall time of the run (s): planning, or the sampler's descent (without the metric).
    pub time_s: f64,
    /// Planner: nodes in the tree.
    pub nodes: Option<usize>,
    /// Planner: iterations run.
    pub iterations: Option<usize>,
    /// Planner: regrasp nodes added.
    pub regrasps: Option<usize>,
    /// Planner: weighted distance of the closest node to the goal (`null`: none).
    pub final_distance: Option<f64>,
    /// Planner: the packing ratio of the final tree, in [0, 1] (`planner::packing_ratio`: the
    /// fraction of 100 uniform samples of the object bounds within distance 3 of some node under
    /// its reachability metric, regularized in units of the bounds: `planner::packing_metric`).
    pub packing_ratio: Option<f64>,
    /// Planner: the closest distance to the goal against iteration, as change points
    /// `[iterations done, distance]` (the first at 0: the start); the distance after `k`
    /// iterations is that of the last point at or before `k`.
    pub best_distance: Option<Vec<(usize, f64)>>,
    /// Sampler: the n-best metric on the smoothed dynamics (`null`: not finite).
    pub metric_smoothed: Option<f64>,
    /// Sampler: the same configurations on the exact dynamics (`null`: not finite).
    pub metric_exact: Option<f64>,
    /// Sampler: fraction of the samples whose final configuration is in contact.
    pub contact_fraction: Option<f64>,
    /// Sampler: samples that descended.
    pub samples: Option<usize>,
    /// Sampler: wall time of the n-best metric's evaluation (s).
    pub metric_time_s: Option<f64>,
    /// The overrides of the task entry and the variant (`key -> value` as TOML).
    pub settings: BTreeMap<String, String>,
    /// The spec file.
    pub spec_file: String,
    /// The git revision of the working directory (`unknown` outside a repository).
    pub git: String,
    /// Where the run ran.
    pub machine: Machine,
    /// The error of a failed run.
    pub error: Option<String>,
}

/// Appends rows to one results file, one JSON line each, flushed and synced per row.
pub struct ResultsWriter {
    file: std::fs::File,
    path: PathBuf,
}

impl ResultsWriter {
    /// Opens `path` for appending (creating it). A final line without its newline (a run cut
    /// short while writing) is removed first, so the next row starts on a line of its own.
    pub fn open(path: &Path) -> std::io::Result<ResultsWriter> {
        let mut file = std::fs::OpenOptions::new().read(true).append(true).create(true).open(path)?;
        let len = file.metadata()?.len();
        if len > 0 {
            let mut text = Vec::new();
            file.seek(SeekFrom::Start(0))?;
            file.read_to_end(&mut text)?;
            if text.last() != Some(&b'\n') {
                let keep = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
                file.set_len(keep as u64)?;
            }
        }
        Ok(ResultsWriter { file, path: path.to_path_buf() })
    }

    /// Appends one row and flushes it to disk.
    pub fn append(&mut self, row: &Row) -> std::io::Result<()> {
        let mut line = serde_json::to_string(row).map_err(std::io::Error::other)?;
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.file.flush()?;
        self.file.sync_data()
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Rows read back from results files.
#[derive(Clone, Debug, Default)]
pub struct ReadRows {
    /// Every row, each id once (the first occurrence), in file order (files by name).
    pub rows: Vec<Row>,
    /// Rows dropped because their id came earlier (the same run in two files).
    pub duplicates: usize,
    /// Files whose last line was cut short (ignored).
    pub truncated: Vec<PathBuf>,
    /// The files read.
    pub files: Vec<PathBuf>,
    seen: std::collections::HashSet<String>,
}

/// Reads the rows of one results file into `out`. A last line that is not valid JSON and has
/// no newline is a run cut short while writing and is skipped (noted in `out.truncated`); any
/// other malformed line is an error naming the file and the line.
pub fn read_file(path: &Path, out: &mut ReadRows) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let ends_clean = text.is_empty() || text.ends_with('\n');
    let lines: Vec<&str> = text.split('\n').collect();
    let n = lines.len();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Row>(line) {
            Ok(row) => {
                if out.seen.insert(row.id.clone()) {
                    out.rows.push(row);
                } else {
                    out.duplicates += 1;
                }
            }
            Err(_) if i == n - 1 && !ends_clean => out.truncated.push(path.to_path_buf()),
            Err(e) => return Err(format!("{}: line {}: not a result row: {e}", path.display(), i + 1)),
        }
    }
    out.files.push(path.to_path_buf());
    Ok(())
}

/// The results files of a folder: every `results*.jsonl`, sorted by name.
pub fn results_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let rd = std::fs::read_dir(dir).map_err(|e| format!("{}: cannot read the folder: {e}", dir.display()))?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("results") && n.ends_with(".jsonl"))
        })
        .collect();
    files.sort();
    Ok(files)
}

/// Every row of every `results*.jsonl` in `dir` (see [`read_file`]).
pub fn read_dir(dir: &Path) -> Result<ReadRows, String> {
    let mut out = ReadRows::default();
    for f in results_files(dir)? {
        read_file(&f, &mut out)?;
    }
    Ok(out)
}

/// The CSV columns, in order (the curve is only in the JSON lines).
pub const CSV_COLUMNS: [&str; 24] = [
    "id",
    "spec",
    "kind",
    "task",
    "variant",
    "seed",
    "status",
    "success",
    "time_s",
    "nodes",
    "iterations",
    "regrasps",
    "final_distance",
    "packing_ratio",
    "metric_smoothed",
    "metric_exact",
    "contact_fraction",
    "samples",
    "metric_time_s",
    "settings",
    "git",
    "hostname",
    "cores",
    "error",
];

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// The rows as CSV (header, then one line per row; empty fields for absent values).
pub fn to_csv(rows: &[Row]) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    let o = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    let u = |v: Option<usize>| v.map_or(String::new(), |x| x.to_string());
    for r in rows {
        let settings: Vec<String> = r.settings.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let fields = [
            r.id.clone(),
            r.spec.clone(),
            r.kind.clone(),
            r.task.clone(),
            r.variant.clone(),
            r.seed.to_string(),
            r.status.clone(),
            r.success.to_string(),
            r.time_s.to_string(),
            u(r.nodes),
            u(r.iterations),
            u(r.regrasps),
            o(r.final_distance),
            o(r.packing_ratio),
            o(r.metric_smoothed),
            o(r.metric_exact),
            o(r.contact_fraction),
            u(r.samples),
            o(r.metric_time_s),
            settings.join("; "),
            r.git.clone(),
            r.machine.hostname.clone(),
            r.machine.cores.to_string(),
            r.error.clone().unwrap_or_default(),
        ];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}
