//! `contactplan bench`: measures the step operations on this machine, single-threaded.

use super::common::{load_task, print_json};
use super::format::{fixed, num, vector};
use anyhow::{Result, anyhow};
use contactplan::bench::{BenchState, representative_states};
use contactplan::dynamics::{DynamicsSettings, ExactSolver, Gradients, Simulator, StepOutput, StepRequest};
use contactplan::task::Task;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `contactplan bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Tasks to measure (reference task names or files with the same names; repeat the flag for
    /// several) [default: planar_pushing and planar_hand].
    #[arg(long)]
    task: Vec<PathBuf>,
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

struct Measurement {
    /// Tasks to measure (reference task names or files with the same names; repeat the flag for
    /// several) [default: planar_pushing and planar_hand].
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

pub fn run(a: BenchArgs) -> Result<()> {
    if a.rounds < 3 {
        return Err(anyhow!("--rounds = {}: must be >= 3", a.rounds));
    }
    let tasks: Vec<Task> = if a.task.is_empty() {
        vec![
            Task::builtin("planar_pushing").expect("built-in"),
            Task::builtin("planar_hand").expect("built-in"),
        ]
    } else {
        a.task.iter().map(|p| load_task(Some(p))).collect::<Result<_>>()?
    };
    // Every task checked before the first measurement.
    let mut checked = Vec::new();
    for task in &tasks {
        let states = representative_states(task);
        if states.is_empty() {
            return Err(anyhow!(
                "--task {}: benchmarks have representative states for planar_pushing, planar_hand and allegro_hand_ball only (task.name = \"{}\")",
                task.origin,
                task.model.name
            ));
        }
        let kappa = a.kappa.unwrap_or(task.dynamics.kappa);
        if !(kappa.is_finite() && kappa > 0.0) {
            return Err(anyhow!("--kappa = {}: must be finite and > 0", num(kappa)));
        }
        checked.push((task, states, kappa));
    }
    super::common::start_work();
    let mut results = Vec::new();
    for (task, states, kappa) in checked {
        let clarabel = DynamicsSettings { exact_solver: ExactSolver::Clarabel, ..task.dynamics.clone() };
        let ops: [(&'static str, DynamicsSettings, StepRequest); 5] = [
            ("exact_step", task.dynamics.clone(), StepRequest::exact()),
            ("exact_step_clarabel", clarabel, StepRequest::exact()),
            ("smoothed_step", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::None)),
            ("smoothed_step_b", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::B)),
            ("smoothed_step_ab", task.dynamics.clone(), StepRequest::smoothed(kappa, Gradients::AB)),
        ];
        for (op, settings, req) in ops {
            let (median_us, min_us, iterations) = measure(task, settings, &states, req, a.rounds)?;
            results.push(Measurement { task: task.model.name.clone(), op, median_us, min_us, iterations });
        }
    }
    if a.json {
        let rows: Vec<_> = results
            .iter()
            .map(|m| json!({"task": m.task, "op": m.op, "median_us": m.median_us, "min_us": m.min_us, "mean_iterations": m.iterations}))
            .collect();
        print_json(&json!({ "results": rows, "threads": 1, "rounds": a.rounds }));
    } else {
        println!(
            "Time per step call, single-threaded: median and minimum over {} rounds, in microseconds;",
            a.rounds
        );
        println!("iterations: the solver's mean iterations per step over the task's representative states.");
        println!("{:<16} {:<22} {:>12} {:>10} {:>12}", "task", "op", "median (us)", "min (us)", "iterations");
        for m in &results {
            println!(
                "{:<16} {:<22} {:>12} {:>10} {:>12}",
                m.task,
                m.op,
                fixed(m.median_us, 2),
                fixed(m.min_us, 2),
                fixed(m.iterations, 1)
            );
        }
        println!(
            "single-threaded, {} rounds per operation, 8 representative in-contact states per task",
            a.rounds
        );
    }
    Ok(())
}
