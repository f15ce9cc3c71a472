//! `contactplan bench`: measures the step operations on this machine, single-threaded.

use super::common::{load_task, print_json};
use super::format::{fixed, num, vector};
use anyhow::{Result, anyhow};
use contactplan::bench::{BenchState, StateSource};
use contactplan::dynamics::{DynamicsSettings, ExactSolver, Gradients, Simulator, StepOutput, StepRequest};
use contactplan::task::Task;
use contactplan::text::plural;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `contactplan bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Tasks to measure: built-in task names or task files (repeat the flag for several). The
    /// reference tasks planar_pushing, planar_hand and allegro_hand_ball use their fixed in-contact
    /// states; any other task 8 states drawn from its sampler's admissible set (see --seed)
    /// [default: planar_pushing and planar_hand].
    #[arg(long)]
    task: Vec<PathBuf>,
    /// Seed of the drawn states of tasks other than the reference tasks (the same seed draws the
    /// same states).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Timing rounds per operation (the median is reported), >= 3.
    #[arg(long, default_value_t = 31)]
    rounds: usize,
    /// Barrier weight of the smoothed operations, > 0 [default: each task file's [dynamics] kappa].
    #[arg(long)]
    kappa: Option<f64>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// One operation's timing on one task.
struct Measurement {
    /// The task's name.
    task: String,
    op: &'static str,
    median_us: f64,
    min_us: f64,
    iterations: f64,
}

fn measure(
    task: &Task,
    settings: DynamicsSettings,
    states: &[BenchState],
    req: StepRequest,
    rounds: usize,
) -> Result<(f64, f64, f64)> {
    let mut sim = Simulator::new(&task.model, settings);
    let mut out = StepOutput::default();
    let mut iterations = 0usize;
    for s in states {
        sim.step_into(&s.q, &s.u, &req, &mut out)?;
        if !out.status().is_ok() {
            return Err(anyhow!("benchmark state q = {} ended with status {}", vector(&s.q), out.status()));
        }
        iterations += out.iterations;
    }
    // Repeat each round until it lasts about 2 ms.
    let t = Instant::now();
    let mut reps = 0;
    while t.elapsed().as_secs_f64() < 2e-3 {
        for s in states {
            sim.step_into(&s.q, &s.u, &req, &mut out)?;
        }
        reps += 1;
    }
    let mut per_call = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..reps {
            for s in states {
                sim.step_into(&s.q, &s.u, &req, &mut out)?;
            }
        }
        per_call.push(t.elapsed().as_secs_f64() * 1e6 / (reps * states.len()) as f64);
    }
    per_call.sort_by(|a, b| a.total_cmp(b));
    Ok((per_call[per_call.len() / 2], per_call[0], iterations as f64 / states.len() as f64))
}

/// A task ready to measure: its states, where they came from, and the smoothed operations' kappa.
struct Prepared {
    task: Task,
    states: Vec<BenchState>,
    source: StateSource,
    kappa: f64,
}

pub fn run(a: BenchArgs) -> Result<()> {
    if a.rounds < 3 {
        return Err(anyhow!("--rounds = {}: must be >= 3", a.rounds));
    }
    let tasks = prepare(&a)?;
    super::common::start_work();
    let mut results = Vec::new();
    for p in &tasks {
        results.extend(measure_task(p, a.rounds)?);
    }
    if a.json {
        print_json_report(&tasks, &results, a.rounds);
    } else {
        print_table(&tasks, &results, a.rounds);
    }
    Ok(())
}

/// Loads every task and draws its states: every input checked before the first measurement.
fn prepare(a: &BenchArgs) -> Result<Vec<Prepared>> {
    let tasks: Vec<Task> = if a.task.is_empty() {
        vec![
            Task::builtin("planar_pushing").expect("built-in"),
            Task::builtin("planar_hand").expect("built-in"),
        ]
    } else {
        a.task.iter().map(|p| load_task(Some(p))).collect::<Result<_>>()?
    };
    let mut prepared = Vec::with_capacity(tasks.len());
    for task in tasks {
        let (states, source) =
            contactplan::bench::states(&task, a.seed).map_err(|e| anyhow!("--task {e}"))?;
        let kappa = a.kappa.unwrap_or(task.dynamics.kappa);
        if !(kappa.is_finite() && kappa > 0.0) {
            return Err(anyhow!("--kappa = {}: must be finite and > 0", num(kappa)));
        }
        prepared.push(Prepared { task, states, source, kappa });
    }
    Ok(prepared)
}

/// Times the five step operations on one task's states.
fn measure_task(p: &Prepared, rounds: usize) -> Result<Vec<Measurement>> {
    let (task, kappa) = (&p.task, p.kappa);
    let clarabel = DynamicsSettings { exact_solver: ExactSolver::Clarabel, ..task.dynamics.clone() };
    let ops: [(&'static str, DynamicsSettings, StepRequest); 5] = [
        ("exact_step", task.dynamics.clone(), StepRequest::exact()),
        ("exact_step_clarabel", clarabel, StepRequest::exact()),
        ("smoothed_step", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::None)),
        ("smoothed_step_b", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::B)),
        ("smoothed_step_ab", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::AB)),
    ];
    let mut results = Vec::with_capacity(ops.len());
    for (op, settings, req) in ops {
        let (median_us, min_us, iterations) = measure(task, settings, &p.states, req, rounds)?;
        results.push(Measurement { task: task.model.name.clone(), op, median_us, min_us, iterations });
    }
    Ok(results)
}

/// Where a task's states came from, for a person: `8 states in contact (reference)`, `8 states
/// drawn with seed 0, 6 in contact`.
fn source_text(p: &Prepared) -> String {
    let n = plural(p.states.len(), "state");
    match p.source {
        StateSource::Reference => format!("{n} in contact (reference)"),
        StateSource::Drawn { seed, in_contact } => {
            format!("{n} drawn with seed {seed}, {in_contact} in contact")
        }
    }
}

fn print_json_report(tasks: &[Prepared], results: &[Measurement], rounds: usize) {
    let rows: Vec<_> = results
        .iter()
        .map(|m| json!({"task": m.task, "op": m.op, "median_us": m.median_us, "min_us": m.min_us, "mean_iterations": m.iterations}))
        .collect();
    let states: Vec<_> = tasks
        .iter()
        .map(|p| {
            let (source, seed, in_contact) = match p.source {
                StateSource::Reference => ("reference", None, p.states.len()),
                StateSource::Drawn { seed, in_contact } => ("drawn", Some(seed), in_contact),
            };
            json!({"task": p.task.model.name, "file": p.task.origin, "states": p.states.len(), "source": source, "seed": seed, "in_contact": in_contact, "kappa": p.kappa})
        })
        .collect();
    print_json(json!({ "results": rows, "tasks": states, "threads": 1, "rounds": rounds }));
}

/// The table: the task column as wide as the longest task name, so every row's columns start at
/// the same offsets.
fn print_table(tasks: &[Prepared], results: &[Measurement], rounds: usize) {
    outln!("Time per step call, single-threaded: median and minimum over {rounds} rounds, in microseconds;");
    outln!("iterations: the solver's mean iterations per step over the task's representative states.");
    let w = results.iter().map(|m| m.task.chars().count()).chain([16]).max().unwrap_or(16);
    outln!("{:<w$} {:<22} {:>12} {:>10} {:>12}", "task", "op", "median (us)", "min (us)", "iterations");
    for m in results {
        outln!(
            "{:<w$} {:<22} {:>12} {:>10} {:>12}",
            m.task,
            m.op,
            fixed(m.median_us, 2),
            fixed(m.min_us, 2),
            fixed(m.iterations, 1)
        );
    }
    let sources: Vec<String> =
        tasks.iter().map(|p| format!("{}: {}", p.task.model.name, source_text(p))).collect();
    outln!("single-threaded, {} per operation; states: {}", plural(rounds, "round"), sources.join("; "));
}
