//! The summary of an experiment, computed from its result rows alone (so `--summarize` rebuilds
//! it from the files): per task and variant the success rate, medians and quartiles, the
//! closest-distance curve over seeds; written as `summary.json` and `summary.md`.

use super::results::Row;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::fmt::Write as _;

/// The `p` quantile (`0 <= p <= 1`) of `v` by linear interpolation between the order statistics
/// (the "type 7" definition of R and numpy's default): position `p (n - 1)` in the sorted values.
/// `None` for no values.
pub fn quantile(v: &[f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let pos = p * (s.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(s[lo] + (s[hi] - s[lo]) * (pos - lo as f64))
}

/// Median, quartiles and mean of a set of values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Number of values.
    pub n: usize,
    /// Median ([`quantile`] 0.5); `null` without values.
    pub median: Option<f64>,
    /// First quartile (0.25).
    pub q1: Option<f64>,
    /// Third quartile (0.75).
    pub q3: Option<f64>,
    /// Mean.
    pub mean: Option<f64>,
}

impl Stats {
    /// The statistics of `v`.
    pub fn of(v: &[f64]) -> Stats {
        let mean = (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        Stats { n: v.len(), median: quantile(v, 0.5), q1: quantile(v, 0.25), q3: quantile(v, 0.75), mean }
    }
}

/// The closest distance to the goal against iteration over a group's seeds (Pang et al. Fig. 11).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Iterations done at each point (0: the start).
    pub iterations: Vec<usize>,
    /// Mean over the seeds.
    pub mean: Vec<f64>,
    /// Standard deviation over the seeds (population).
    pub std: Vec<f64>,
    /// First quartile over the seeds.
    pub q1: Vec<f64>,
    /// Third quartile over the seeds.
    pub q3: Vec<f64>,
}

/// Points of a curve.
pub const CURVE_POINTS: usize = 101;

/// The distance after `k` iterations of a run's change-point curve.
pub fn curve_at(points: &[(usize, f64)], k: usize) -> f64 {
    let mut d = f64::NAN;
    for &(i, v) in points {
        if i > k {
            break;
        }
        d = v;
    }
    d
}

/// The curve of a set of runs: `CURVE_POINTS` evenly spaced iteration counts from 0 to the most
/// iterations any run made; a run that stopped earlier keeps its last distance.
pub fn curve(runs: &[&Vec<(usize, f64)>], max_iterations: usize) -> Curve {
    let n = CURVE_POINTS.min(max_iterations + 1);
    let iterations: Vec<usize> = if n <= 1 {
        vec![0]
    } else {
        (0..n).map(|j| ((j as f64) * max_iterations as f64 / (n - 1) as f64).round() as usize).collect()
    };
    let mut c =
        Curve { iterations: Vec::new(), mean: Vec::new(), std: Vec::new(), q1: Vec::new(), q3: Vec::new() };
    for &k in &iterations {
        let v: Vec<f64> = runs.iter().map(|p| curve_at(p, k)).filter(|d| d.is_finite()).collect();
        if v.is_empty() {
            continue;
        }
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / v.len() as f64;
        c.iterations.push(k);
        c.mean.push(mean);
        c.std.push(var.sqrt());
        c.q1.push(quantile(&v, 0.25).unwrap_or(f64::NAN));
        c.q3.push(quantile(&v, 0.75).unwrap_or(f64::NAN));
    }
    c
}

/// The numbers of one task x variant cell.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    /// Task label.
    pub task: String,
    /// Variant name.
    pub variant: String,
    /// Runs recorded.
    pub runs: usize,
    /// Runs that succeeded (planner: reached the goal; sampler: a finite metric).
    pub succeeded: usize,
    /// Runs that failed with an error.
    pub errors: usize,
    /// `succeeded / runs`.
    pub success_rate: f64,
    /// Wall time (s): planner runs that reached the goal (time to goal); every sampler run.
    pub time_s: Stats,
    /// Planner: nodes of the runs that reached the goal.
    pub nodes: Option<Stats>,
    /// Planner: iterations of the runs that reached the goal.
    pub iterations: Option<Stats>,
    /// Planner: regrasps of every run (error rows excluded).
    pub regrasps: Option<Stats>,
    /// Planner: final distance to the goal of every run.
    pub final_distance: Option<Stats>,
    /// Planner: packing ratio of every run.
    pub packing_ratio: Option<Stats>,
    /// Planner: the closest distance against iteration.
    pub curve: Option<Curve>,
    /// Sampler: the n-best metric (smoothed) of every run with a finite one.
    pub metric_smoothed: Option<Stats>,
    /// Sampler: the same on the exact dynamics.
    pub metric_exact: Option<Stats>,
    /// Sampler: fraction of the samples in contact.
    pub contact_fraction: Option<Stats>,
}

/// The summary of an experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment's name (of the first row).
    pub spec: String,
    /// `planner` or `sampler`.
    pub kind: String,
    /// Rows summarized.
    pub runs: usize,
    /// Git revisions the rows came from.
    pub git: Vec<String>,
    /// Machines the rows ran on (`hostname (cores cores)`).
    pub machines: Vec<String>,
    /// Per task, per variant, in the spec's order.
    pub groups: Vec<Group>,
    /// Failed runs: `id: error`.
    pub failures: Vec<String>,
}

/// Summarizes rows (each run once): groups in the spec's order of tasks and variants.
pub fn summarize(rows: &[Row]) -> Summary {
    let mut keys: Vec<(usize, usize, String, String)> =
        rows.iter().map(|r| (r.task_index, r.variant_index, r.task.clone(), r.variant.clone())).collect();
    keys.sort();
    keys.dedup();
    let mut groups = Vec::new();
    for (_, _, task, variant) in &keys {
        let g: Vec<&Row> = rows.iter().filter(|r| &r.task == task && &r.variant == variant).collect();
        let ok: Vec<&Row> = g.iter().copied().filter(|r| r.status != "error").collect();
        let succ: Vec<&Row> = g.iter().copied().filter(|r| r.success).collect();
        let planner = g.iter().any(|r| r.kind == "planner");
        let of = |rs: &[&Row], f: &dyn Fn(&Row) -> Option<f64>| {
            Stats::of(&rs.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
        };
        let runs = g.len();
        let (time_s, nodes, iterations, regrasps, final_distance, packing_ratio, curve_) = if planner {
            let curves: Vec<&Vec<(usize, f64)>> =
                ok.iter().filter_map(|r| r.best_distance.as_ref()).collect();
            let max_it = ok.iter().filter_map(|r| r.iterations).max().unwrap_or(0);
            (
                of(&succ, &|r| Some(r.time_s)),
                Some(of(&succ, &|r| r.nodes.map(|v| v as f64))),
                Some(of(&succ, &|r| r.iterations.map(|v| v as f64))),
                Some(of(&ok, &|r| r.regrasps.map(|v| v as f64))),
                Some(of(&ok, &|r| r.final_distance)),
                Some(of(&ok, &|r| r.packing_ratio)),
                (!curves.is_empty()).then(|| curve(&curves, max_it)),
            )
        } else {
            (of(&ok, &|r| Some(r.time_s)), None, None, None, None, None, None)
        };
        let sampler = !planner;
        groups.push(Group {
            task: task.clone(),
            variant: variant.clone(),
            runs,
            succeeded: succ.len(),
            errors: runs - ok.len(),
            success_rate: if runs > 0 { succ.len() as f64 / runs as f64 } else { 0.0 },
            time_s,
            nodes,
            iterations,
            regrasps,
            final_distance,
            packing_ratio,
            curve: curve_,
            metric_smoothed: sampler.then(|| of(&ok, &|r| r.metric_smoothed)),
            metric_exact: sampler.then(|| of(&ok, &|r| r.metric_exact)),
            contact_fraction: sampler.then(|| of(&ok, &|r| r.contact_fraction)),
        });
    }
    let git: BTreeSet<String> = rows.iter().map(|r| r.git.clone()).collect();
    let machines: BTreeSet<String> =
        rows.iter().map(|r| format!("{} ({} cores)", r.machine.hostname, r.machine.cores)).collect();
    let mut sorted: Vec<&Row> = rows.iter().collect();
    sorted.sort_by_key(|r| (r.task_index, r.variant_index, r.seed));
    Summary {
        spec: rows.first().map_or(String::new(), |r| r.spec.clone()),
        kind: rows.first().map_or(String::new(), |r| r.kind.clone()),
        runs: rows.len(),
        git: git.into_iter().collect(),
        machines: machines.into_iter().collect(),
        groups,
        failures: sorted
            .iter()
            .filter(|r| r.status == "error")
            .map(|r| format!("{}: {}", r.id, r.error.clone().unwrap_or_default()))
            .collect(),
    }
}

/// ` (n errors)` after a run count, or nothing.
fn errors_note(errors: usize) -> String {
    if errors > 0 { format!(" ({})", crate::text::plural(errors, "error")) } else { String::new() }
}

fn num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => crate::text::num(x),
        _ => "-".into(),
    }
}

/// `median [q1, q3]`.
fn miq(s: &Option<Stats>) -> String {
    match s {
        Some(s) if s.n > 0 => format!("{} [{}, {}]", num(s.median), num(s.q1), num(s.q3)),
        _ => "-".into(),
    }
}

/// The summary as Markdown tables, one per task; `plots` are the PNG files beside it.
pub fn markdown(s: &Summary, description: Option<&str>, plots: &[String]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "# Experiment `{}` ({})\n", s.spec, s.kind);
    if let Some(d) = description {
        let _ = writeln!(o, "{}\n", d.trim());
    }
    let _ = writeln!(
        o,
        "{}; git {}; {} {}. Medians with the interquartile range `[q1, q3]` over seeds.\n",
        crate::text::plural(s.runs, "run"),
        s.git.join(", "),
        crate::text::plural_noun(s.machines.len(), "machine"),
        s.machines.join(", ")
    );
    let tasks: Vec<&String> = {
        let mut t: Vec<&String> = Vec::new();
        for g in &s.groups {
            if !t.contains(&&g.task) {
                t.push(&g.task);
            }
        }
        t
    };
    for task in tasks {
        let _ = writeln!(o, "## {task}\n");
        let gs: Vec<&Group> = s.groups.iter().filter(|g| &g.task == task).collect();
        if s.kind == "planner" {
            let _ = writeln!(
                o,
                "| variant | success | nodes to goal | iterations to goal | time to goal (s) | regrasps | final distance | packing ratio |"
            );
            let _ = writeln!(o, "|---|---|---|---|---|---|---|---|");
            for g in gs {
                let err = errors_note(g.errors);
                let _ = writeln!(
                    o,
                    "| {} | {}/{} ({}%){} | {} | {} | {} | {} | {} | {} |",
                    g.variant,
                    g.succeeded,
                    g.runs,
                    crate::text::num(100.0 * g.success_rate),
                    err,
                    miq(&g.nodes),
                    miq(&g.iterations),
                    miq(&Some(g.time_s.clone())),
                    miq(&g.regrasps),
                    miq(&g.final_distance),
                    miq(&g.packing_ratio)
                );
            }
        } else {
            let _ = writeln!(
                o,
                "| variant | runs | n-best metric (smoothed) | n-best metric (exact) | sampler time (s) | in contact |"
            );
            let _ = writeln!(o, "|---|---|---|---|---|---|");
            for g in gs {
                let err = errors_note(g.errors);
                let _ = writeln!(
                    o,
                    "| {} | {}{} | {} | {} | {} | {} |",
                    g.variant,
                    g.runs,
                    err,
                    miq(&g.metric_smoothed),
                    miq(&g.metric_exact),
                    miq(&Some(g.time_s.clone())),
                    miq(&g.contact_fraction)
                );
            }
        }
        o.push('\n');
    }
    if s.kind == "planner" {
        let _ = writeln!(
            o,
            "Nodes, iterations and time are over the runs that reached the goal; regrasps, final distance and packing ratio over every run (`-`: no run to take it over, e.g. nodes to goal when no run reached the goal). Packing ratio: the fraction of 100 uniform samples of the object bounds within distance 3 of some node under its reachability metric, with the metric's regularization in units of the bounds (so it does not depend on the task's scale).\n"
        );
    } else {
        let _ = writeln!(
            o,
            "n-best metric: the mean cost, after the capped one-step command, of the N samples with the lowest smoothed cost (smoothed: the report's definition; exact: the same samples on the exact dynamics). In contact: fraction of the samples whose final configuration is within the sampler's contact distance. `-`: no run with a finite value.\n"
        );
    }
    if !plots.is_empty() {
        let _ = writeln!(o, "## Plots\n");
        for p in plots {
            let _ = writeln!(o, "![{p}]({p})\n");
        }
    }
    if !s.failures.is_empty() {
        let _ = writeln!(o, "## Failed runs\n");
        for f in &s.failures {
            let _ = writeln!(o, "- {f}");
        }
    }
    o
}
