//! `contactplan experiment`: a grid of tasks x variants x seeds from a spec file, run in
//! parallel, resumable and shardable; `--summarize DIR` rebuilds the summary from result files.

use super::common::{Interrupt, check_threads, print_json, progress_bar, progress_message, start_work};
use anyhow::{Result, anyhow, bail};
use contactplan::experiment::{self, Options, Shard, Spec};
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
    /// Only check the spec and list what would run (runs of the shard, already recorded, pending).
    #[arg(long)]
    pub dry_run: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// No progress bar and no hints: only results and errors.
    #[arg(long, short)]
    pub quiet: bool,
}

fn say_written(files: &[PathBuf]) {
    for f in files {
        eprintln!("wrote {}", f.display());
    }
}

fn print_summary(s: &experiment::Summary, json: bool, md: &str) {
    if json {
        print_json(&serde_json::to_value(s).unwrap_or(serde_json::Value::Null));
    } else {
        print!("{md}");
    }
}

pub fn run(a: ExperimentArgs) -> Result<()> {
    super::common::set_quiet(a.quiet);
    if let Some(dir) = &a.summarize {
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
        print_summary(&s, a.json, &md);
        return Ok(());
    }
    check_threads(a.threads)?;
    let path = a.spec.clone().ok_or_else(|| anyhow!("give a spec file (or --summarize DIR)"))?;
    let spec = Spec::load(&path)?;
    let shard = match &a.shard {
        Some(t) => Shard::parse(t).map_err(|e| anyhow!(e))?,
        None => match Shard::from_slurm(|k| std::env::var(k).ok()) {
            Some(r) => r.map_err(|e| anyhow!("--shard (from the Slurm environment): {e}"))?,
            None => Shard::ALL,
        },
    };
    let out = match &a.out {
        Some(o) => {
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
            o.clone()
        }
        None => spec.default_out(),
    };
    if a.dry_run {
        let done = experiment::results::read_dir(&out).unwrap_or_default();
        let pending = experiment::pending(&spec, shard, &done);
        let total = experiment::enumerate(&spec).into_iter().filter(|k| shard.contains(k)).count();
        println!(
            "experiment {} ({}): {} tasks x {} variants x {} seeds; shard {}/{}: {} runs, {} recorded in {}, {} pending",
            spec.name,
            spec.kind.as_str(),
            spec.tasks.len(),
            spec.variants.len(),
            spec.seeds.len(),
            shard.k,
            shard.n,
            total,
            total - pending.len(),
            out.display(),
            pending.len()
        );
        for k in pending.iter().take(20) {
            println!("  {}", k.id);
        }
        if pending.len() > 20 {
            println!("  ... and {} more", pending.len() - 20);
        }
        return Ok(());
    }
    let threads = a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let total = experiment::enumerate(&spec).into_iter().filter(|k| shard.contains(k)).count();
    let interrupt = Interrupt::install();
    let bar = progress_bar(total as u64, "runs");
    // Already recorded runs count as done on the bar.
    if let Ok(done) = experiment::results::read_dir(&out).or_else(|_| Ok::<_, String>(Default::default())) {
        bar.set_position(total.saturating_sub(experiment::pending(&spec, shard, &done).len()) as u64);
    }
    let progress = |row: &experiment::Row| {
        bar.inc(1);
        progress_message(&bar, "runs", &format!("last {} ({})", row.id, row.status));
        if bar.is_hidden() {
            // Without a terminal (a batch job's log, a test): one line per recorded run.
            super::common::hint(&format!("run {}: {} ({} of {total})", row.id, row.status, bar.position()));
        }
        if row.status == "error" {
            bar.suspend(|| eprintln!("run {} failed: {}", row.id, row.error.as_deref().unwrap_or("")));
        }
    };
    start_work();
    // The readiness signal the interruption tests wait for: the handler is installed.
    bar.suspend(|| {
        super::common::hint(
            "experiment: started (Ctrl-C stops the runs in progress, unrecorded; run the same command again to continue)",
        )
    });
    let report = experiment::run_experiment(
        &spec,
        &Options {
            out: out.clone(),
            shard,
            threads,
            interrupt: Some(&interrupt.flag),
            progress: Some(&progress),
        },
    )
    .map_err(|e| anyhow!(e))?;
    bar.finish_and_clear();
    let mut written = vec![report.results_file.clone()];
    written.extend(report.written.iter().cloned());
    say_written(&written);
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap_or_default();
    print_summary(&report.summary, a.json, &md);
    if !a.quiet {
        eprintln!(
            "experiment {}: shard {}/{}: {} runs, {} already recorded, {} run now ({} failed)",
            spec.name,
            shard.k,
            shard.n,
            report.shard_runs,
            report.skipped,
            report.executed.len(),
            report.failed
        );
    }
    if report.interrupted {
        bail!(
            "interrupted: {} of {} runs of this shard are recorded; run the same command again to continue",
            report.skipped + report.executed.len(),
            report.shard_runs
        );
    }
    Ok(())
}
