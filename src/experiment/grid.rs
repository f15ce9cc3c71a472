//! The grid of an experiment: every task x variant x seed run, enumerated in a fixed order with
//! a stable id, and the shard filter that spreads them over machines.

use super::spec::Spec;

/// One run of the grid.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunKey {
    /// Position in the grid's order (tasks, then variants, then seeds), from 0.
    pub index: usize,
    /// Stable id: `<task>/<variant>/<seed>` (labels from the spec).
    pub id: String,
    /// Task index in the spec.
    pub task: usize,
    /// Variant index in the spec.
    pub variant: usize,
    /// The run's seed.
    pub seed: u64,
}

/// The id of a run.
pub fn run_id(task: &str, variant: &str, seed: u64) -> String {
    format!("{task}/{variant}/{seed}")
}

/// Every run of the spec, in order: for each task, for each variant, for each seed.
pub fn enumerate(spec: &Spec) -> Vec<RunKey> {
    let mut runs = Vec::new();
    for (t, task) in spec.tasks.iter().enumerate() {
        for (v, variant) in spec.variants.iter().enumerate() {
            for &seed in &spec.seeds {
                let index = runs.len();
                runs.push(RunKey {
                    index,
                    id: run_id(&task.label, &variant.name, seed),
                    task: t,
                    variant: v,
                    seed,
                });
            }
        }
    }
    runs
}

/// Shard `k` of `n` (`0 <= k < n`): the runs whose grid index is `k` modulo `n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, from 0.
    pub k: usize,
    /// Number of shards, >= 1.
    pub n: usize,
}

impl Shard {
    /// The whole grid (shard 0 of 1).
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// Parses `K/N` (`0 <= K < N`).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {text}: expected K/N with 0 <= K < N (e.g. 0/4)");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) =
            (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if n == 0 || k >= n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// The shard of a Slurm job array task: `K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN`
    /// (min 0 when unset), `N = SLURM_ARRAY_TASK_COUNT`; `None` unless ID and COUNT are set.
    /// `get` reads a variable (`std::env::var` in the binary).
    pub fn from_slurm(get: impl Fn(&str) -> Option<String>) -> Option<Result<Shard, String>> {
        let id = get("SLURM_ARRAY_TASK_ID")?;
        let count = get("SLURM_ARRAY_TASK_COUNT")?;
        let min = get("SLURM_ARRAY_TASK_MIN").unwrap_or_else(|| "0".into());
        let parse = |name: &str, v: &str| {
            v.trim().parse::<usize>().map_err(|_| format!("{name} = {v}: expected a non-negative integer"))
        };
        Some((|| {
            let (id, count, min) = (
                parse("SLURM_ARRAY_TASK_ID", &id)?,
                parse("SLURM_ARRAY_TASK_COUNT", &count)?,
                parse("SLURM_ARRAY_TASK_MIN", &min)?,
            );
            if count == 0 || id < min || id - min >= count {
                return Err(format!(
                    "SLURM_ARRAY_TASK_ID = {id}, SLURM_ARRAY_TASK_MIN = {min}, SLURM_ARRAY_TASK_COUNT = {count}: the array must be contiguous (e.g. --array=0-{})",
                    count.max(1) - 1
                ));
            }
            Ok(Shard { k: id - min, n: count })
        })())
    }

    /// Whether run `r` belongs to this shard.
    pub fn contains(&self, r: &RunKey) -> bool {
        r.index % self.n == self.k
    }

    /// The results file of this shard: `results.jsonl` for the whole grid, else
    /// `results-<K>of<N>.jsonl`.
    pub fn results_file(&self) -> String {
        if self.n == 1 { "results.jsonl".into() } else { format!("results-{}of{}.jsonl", self.k, self.n) }
    }
}
