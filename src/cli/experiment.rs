//! `contactplan experiment`: a grid of tasks x variants x seeds from a spec file, run in
//! parallel, resumable and shardable; `--summarize DIR` rebuilds the summary from result files.

use super::common::{Interrupt, check_threads, print_json, progress_bar, progress_message, start_work};
use anyhow::{Result, anyhow, bail};
use contactplan::experiment::{self, Options, Shard, Spec};
use contactplan::text::plural;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Arguments of `contactplan experiment`.
#[derive(clap::Args, Debug)]
pub struct ExperimentArgs {
    /// The experiment spec (TOML; see planners/experiments/ and the README).
    #[arg(required_unless_present = "summarize")]
    pub spec: Option<PathBuf>,
    /// Output folder; created if missing (an explicit folder's parent must exist) [default:
    /// logs/experiments/<spec name>/].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run shard K of N (0 <= K < N): the runs whose grid index is K modulo N, results in
    /// results-<K>of<N>.jsonl [default: from SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN and
    /// SLURM_ARRAY_TASK_COUNT when set, else the whole grid].
    #[arg(long, allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// Runs in parallel (each run single-threaded), >= 1 [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Only rebuild summary.md, summary.json, results.csv and the plots of this folder from
    /// every results*.jsonl in it (no spec needed, nothing is run) [default: run the spec].
    #[arg(long, conflicts_with_all = ["spec", "out", "shard", "threads"])]
    pub summarize: Option<PathBuf>,
    /// Only check the spec and list what would run (runs of the shard, already recorded, pending);
    /// with --json as one JSON object.
    #[arg(long)]
    pub dry_run: bool,
    /// Print the summary (with --dry-run: the runs) as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// No progress bar and no hints: only results and errors.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Says on stderr each file written.
fn say_written(files: &[PathBuf]) {
    for f in files {
        errln!("wrote {}", f.display());
    }
}

fn print_summary(s: &experiment::Summary, json: bool, md: &str) {
    if json {
        print_json(serde_json::to_value(s).unwrap_or(serde_json::Value::Null));
    } else {
        out!("{md}");
    }
}

/// The output folder and whether the user gave it: messages name `--out DIR`, or "the default
/// output folder DIR" (never a flag the user did not give).
struct OutFolder {
    path: PathBuf,
    default: bool,
}

impl OutFolder {
    /// `--out`, checked (an existing path must be a folder; a new one's parent must exist), or the
    /// spec's default folder.
    fn choose(a: &ExperimentArgs, spec: &Spec) -> Result<OutFolder> {
        let Some(o) = &a.out else {
            let out = OutFolder { path: spec.default_out(), default: true };
            if out.path.exists() && !out.path.is_dir() {
                bail!("{}: is not a folder (give another folder with --out DIR)", out.name());
            }
            return Ok(out);
        };
        if o.exists() && !o.is_dir() {
            bail!("--out {}: is not a folder", o.display());
        }
        let parent = o.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !o.exists() && !parent.is_dir() {
            bail!(
                "--out {}: the folder {} does not exist (create it first: mkdir -p {})",
                o.display(),
                parent.display(),
                parent.display()
            );
        }
        Ok(OutFolder { path: o.clone(), default: false })
    }

    /// How messages name the folder.
    fn name(&self) -> String {
        if self.default {
            format!("the default output folder {}", self.path.display())
        } else {
            format!("--out {}", self.path.display())
        }
    }

    /// Creates the folder (and, for the default one, its parents) and checks that the shard's
    /// results file can be written, before the work starts (a failure is bad input, exit 2).
    fn create(&self, shard: Shard) -> Result<()> {
        let fix = if self.default { "give a folder with --out DIR" } else { "give another --out" };
        std::fs::create_dir_all(&self.path)
            .map_err(|e| anyhow!("{}: cannot create the folder: {e} ({fix})", self.name()))?;
        // A results file that exists must open for appending; else a file must be creatable (a
        // probe, removed again: nothing is left behind if the work does not start).
        let results = self.path.join(shard.results_file());
        let probe =
            if results.exists() { results.clone() } else { self.path.join(".contactplan-write-check") };
        std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(&probe)
            .map_err(|e| anyhow!("{}: cannot write {}: {e} ({fix})", self.name(), results.display()))?;
        if probe != results {
            let _ = std::fs::remove_file(&probe);
        }
        Ok(())
    }

    /// A library error, whose messages name the folder as `--out DIR`, as this folder's name.
    fn error(&self, e: String) -> anyhow::Error {
        let flag = format!("--out {}", self.path.display());
        match e.strip_prefix(&flag) {
            Some(rest) if self.default => anyhow!("{}{rest}", self.name()),
            _ => anyhow!(e),
        }
    }
}

pub fn run(a: ExperimentArgs) -> Result<()> {
    super::common::set_quiet(a.quiet);
    if let Some(dir) = &a.summarize {
        return summarize(dir, a.json);
    }
    check_threads(a.threads)?;
    let path = a.spec.clone().ok_or_else(|| anyhow!("give a spec file (or --summarize DIR)"))?;
    let spec = Spec::load(&path)?;
    let shard = choose_shard(a.shard.as_deref())?;
    let out = OutFolder::choose(&a, &spec)?;
    if a.dry_run {
        dry_run(&spec, shard, &out, a.json);
        return Ok(());
    }
    out.create(shard)?;
    let threads = a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let report = execute(&spec, shard, &out, threads)?;
    let mut written = vec![report.results_file.clone()];
    written.extend(report.written.iter().cloned());
    say_written(&written);
    let md = std::fs::read_to_string(out.path.join("summary.md")).unwrap_or_default();
    print_summary(&report.summary, a.json, &md);
    if !a.quiet {
        errln!(
            "experiment {}: shard {}/{}: {}, {} already recorded, {} run now ({} failed)",
            spec.name,
            shard.k,
            shard.n,
            plural(report.shard_runs, "run"),
            report.skipped,
            report.executed.len(),
            report.failed
        );
    }
    if report.interrupted {
        bail!(
            "interrupted: {} of {} of this shard are recorded; run the same command again to continue",
            report.skipped + report.executed.len(),
            plural(report.shard_runs, "run")
        );
    }
    Ok(())
}

/// `--summarize DIR`: the summary, the table and the plots rebuilt from the folder's results.
fn summarize(dir: &Path, json: bool) -> Result<()> {
    if !dir.is_dir() {
        bail!("--summarize {}: no such folder", dir.display());
    }
    if experiment::results::results_files(dir).map_err(|e| anyhow!(e))?.is_empty() {
        bail!("--summarize {}: no results*.jsonl files in the folder", dir.display());
    }
    start_work();
    let (s, written) = experiment::write_summary(dir, None).map_err(|e| anyhow!(e))?;
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap_or_default();
    say_written(&written);
    print_summary(&s, json, &md);
    Ok(())
}

/// `--shard K/N`, else the Slurm array's shard, else the whole grid.
fn choose_shard(flag: Option<&str>) -> Result<Shard> {
    Ok(match flag {
        Some(t) => Shard::parse(t).map_err(|e| anyhow!(e))?,
        None => match Shard::from_slurm(|k| std::env::var(k).ok()) {
            Some(r) => r.map_err(|e| anyhow!("--shard (from the Slurm environment): {e}"))?,
            None => Shard::ALL,
        },
    })
}

/// `--dry-run`: the runs of the shard, already recorded and pending (as text, or one JSON object).
fn dry_run(spec: &Spec, shard: Shard, out: &OutFolder, json: bool) {
    let done = experiment::results::read_dir(&out.path).unwrap_or_default();
    let pending = experiment::pending(spec, shard, &done);
    let shard_runs: Vec<String> =
        experiment::enumerate(spec).into_iter().filter(|k| shard.contains(k)).map(|k| k.id).collect();
    let pending_ids: Vec<&str> = pending.iter().map(|k| k.id.as_str()).collect();
    let is_pending: std::collections::HashSet<&str> = pending_ids.iter().copied().collect();
    let recorded: Vec<&str> =
        shard_runs.iter().map(String::as_str).filter(|id| !is_pending.contains(id)).collect();
    if json {
        print_json(json!({
            "experiment": spec.name,
            "kind": spec.kind.as_str(),
            "spec": spec.path.display().to_string(),
            "out": out.path.display().to_string(),
            "out_is_default": out.default,
            "grid": {
                "tasks": spec.tasks.iter().map(|t| t.label.as_str()).collect::<Vec<_>>(),
                "variants": spec.variants.iter().map(|v| v.name.as_str()).collect::<Vec<_>>(),
                "seeds": spec.seeds,
            },
            "shard": {"k": shard.k, "n": shard.n},
            "runs": shard_runs.len(),
            "recorded": recorded,
            "pending": pending_ids,
        }));
        return;
    }
    outln!(
        "experiment {} ({}): {} x {} x {}; shard {}/{}: {}, {} recorded in {}, {} pending",
        spec.name,
        spec.kind.as_str(),
        plural(spec.tasks.len(), "task"),
        plural(spec.variants.len(), "variant"),
        plural(spec.seeds.len(), "seed"),
        shard.k,
        shard.n,
        plural(shard_runs.len(), "run"),
        recorded.len(),
        out.path.display(),
        pending.len()
    );
    for id in pending_ids.iter().take(20) {
        outln!("  {id}");
    }
    if pending.len() > 20 {
        outln!("  ... and {} more", pending.len() - 20);
    }
}

/// Runs the pending runs of the shard with a progress bar (one hint line per run without a
/// terminal) and Ctrl-C stopping the runs in progress.
fn execute(spec: &Spec, shard: Shard, out: &OutFolder, threads: usize) -> Result<experiment::Report> {
    // A folder of another experiment, or of an edited spec, is bad input: refused before the work.
    experiment::check_out(spec, &out.path).map_err(|e| out.error(e))?;
    let total = experiment::enumerate(spec).into_iter().filter(|k| shard.contains(k)).count();
    let interrupt = Interrupt::install();
    let bar = progress_bar(total as u64, "runs");
    // Already recorded runs count as done on the bar.
    if let Ok(done) = experiment::results::read_dir(&out.path) {
        bar.set_position(total.saturating_sub(experiment::pending(spec, shard, &done).len()) as u64);
    }
    let progress = |row: &experiment::Row| {
        bar.inc(1);
        progress_message(&bar, "runs", &format!("last {} ({})", row.id, row.status));
        if bar.is_hidden() {
            // Without a terminal (a batch job's log, a test): one line per recorded run.
            super::common::hint(&format!("run {}: {} ({} of {total})", row.id, row.status, bar.position()));
        }
        if row.status == "error" {
            bar.suspend(|| errln!("run {} failed: {}", row.id, row.error.as_deref().unwrap_or("")));
        }
    };
    start_work();
    // The readiness signal the interruption tests wait for: the handler is installed.
    bar.suspend(|| {
        super::common::hint(
            "experiment: started (Ctrl-C stops the runs in progress, unrecorded; run the same command again to continue)",
        )
    });
    let options = Options {
        out: out.path.clone(),
        shard,
        threads,
        interrupt: Some(&interrupt.flag),
        progress: Some(&progress),
    };
    let report = experiment::run_experiment(spec, &options).map_err(|e| out.error(e))?;
    bar.finish_and_clear();
    Ok(report)
}
