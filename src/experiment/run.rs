//! One run of the grid: a planning run, or a sampler run with its n-best metric, turned into a
//! result row. Numerical failures and panics become rows with status `error`.

use super::grid::RunKey;
use super::results::{Machine, Row};
use super::spec::{Kind, Spec};
use crate::planner::{
    Iteration, Node, PACKING_RADIUS, PACKING_SAMPLES, PlanObserver, PlanStatus, packing_ratio, plan,
};
use crate::sampler::{self, SamplerProblem};
use crate::task::Task;
use crate::trajopt::{evaluate_all, n_best};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// The RNG stream of the packing-ratio samples (distinct from the planner's stream 0).
const PACKING_STREAM: u64 = 1 << 40;

/// What every row of one invocation shares.
#[derive(Clone, Debug)]
pub struct RunContext {
    /// The git revision.
    pub git: String,
    /// This machine.
    pub machine: Machine,
}

/// Records the closest distance to the goal whenever it shrinks.
struct Curve {
    points: Vec<(usize, f64)>,
}

impl PlanObserver for Curve {
    fn iteration(&mut self, it: &Iteration, _tree: &[Node]) {
        let last = self.points.last().map_or(f64::INFINITY, |p| p.1);
        if it.best_distance < last {
            self.points.push((it.iteration + 1, it.best_distance));
        }
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Executes run `key` of `spec` (on the current rayon pool) and returns its row; `None` when it
/// was interrupted (`interrupt` set: the run is not finished and must not be recorded).
pub fn execute(spec: &Spec, key: &RunKey, ctx: &RunContext, interrupt: Option<&AtomicBool>) -> Option<Row> {
    let task = &spec.cells[key.task][key.variant];
    let mut row = Row {
        id: key.id.clone(),
        spec: spec.name.clone(),
        kind: spec.kind.as_str().into(),
        task: spec.tasks[key.task].label.clone(),
        task_index: key.task,
        variant: spec.variants[key.variant].name.clone(),
        variant_index: key.variant,
        seed: key.seed,
        status: "error".into(),
        success: false,
        time_s: 0.0,
        nodes: None,
        iterations: None,
        regrasps: None,
        final_distance: None,
        packing_ratio: None,
        best_distance: None,
        metric_smoothed: None,
        metric_exact: None,
        contact_fraction: None,
        samples: None,
        metric_time_s: None,
        settings: spec.overrides_text(key.task, key.variant),
        spec_file: spec.path.display().to_string(),
        git: ctx.git.clone(),
        machine: ctx.machine.clone(),
        error: None,
    };
    let t0 = Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match spec.kind {
        Kind::Planner => planner_run(task, key.seed, interrupt, &mut row),
        Kind::Sampler => sampler_run(task, key.seed, &mut row),
    }));
    match outcome {
        Ok(Ok(true)) => Some(row),
        Ok(Ok(false)) => None,
        Ok(Err(e)) => {
            row.status = "error".into();
            row.success = false;
            row.error = Some(e);
            row.time_s = t0.elapsed().as_secs_f64();
            Some(row)
        }
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            row.status = "error".into();
            row.success = false;
            row.error = Some(format!("panic: {msg}"));
            row.time_s = t0.elapsed().as_secs_f64();
            Some(row)
        }
    }
}

/// Fills the planner fields; `Ok(false)` when interrupted.
fn planner_run(
    task: &Task,
    seed: u64,
    interrupt: Option<&AtomicBool>,
    row: &mut Row,
) -> Result<bool, String> {
    let goal = task.goal_cost(&task.query.goal);
    let problem = task.plan_problem(&goal);
    let mut curve = Curve { points: vec![(0, goal.distance(&task.query.start))] };
    let r = plan(&problem, seed, interrupt, &mut curve).map_err(|e| e.to_string())?;
    if r.status == PlanStatus::Interrupted {
        return Ok(false);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(PACKING_STREAM);
    let layout = task.model.object_layout();
    let packing = packing_ratio(
        &r.nodes,
        &layout,
        &task.query.object_bounds,
        PACKING_SAMPLES,
        PACKING_RADIUS,
        task.planner.eps,
        &mut rng,
    );
    row.status = r.status.as_str().into();
    row.success = r.status == PlanStatus::Reached;
    row.time_s = r.time_s;
    row.nodes = Some(r.nodes.len());
    row.iterations = Some(r.iterations);
    row.regrasps = Some(r.regrasps);
    row.final_distance = finite(r.final_distance);
    row.packing_ratio = finite(packing);
    row.best_distance = Some(curve.points);
    Ok(true)
}

/// Fills the sampler fields: the sampler at the task's start object pose towards its goal, then
/// the n-best metric of its final samples (`sampler.best` of them).
fn sampler_run(task: &Task, seed: u64, row: &mut Row) -> Result<bool, String> {
    let m = &task.model;
    let x = task.query.start[..m.n_u_obj].to_vec();
    let goal = task.goal_cost(&task.query.goal);
    let problem = SamplerProblem {
        model: m,
        dynamics: &task.dynamics,
        x: &x,
        goal: &goal,
        settings: &task.sampler,
        trajopt: &task.trajopt,
    };
    let run = sampler::run(&problem, seed, false, None).map_err(|e| e.to_string())?;
    let t1 = Instant::now();
    let finals: Vec<Vec<f64>> =
        run.samples.iter().map(|s| x.iter().chain(&s.final_q).copied().collect()).collect();
    let evals = evaluate_all(m, &task.dynamics, &goal, &task.trajopt, &finals);
    let nb = n_best(&evals, task.sampler.best);
    row.metric_time_s = Some(t1.elapsed().as_secs_f64());
    row.status = "done".into();
    row.success = nb.smoothed.is_finite();
    row.time_s = run.time_s;
    row.metric_smoothed = finite(nb.smoothed);
    row.metric_exact = finite(nb.exact);
    row.contact_fraction = finite(run.contact_fraction());
    row.samples = Some(run.samples.len());
    Ok(true)
}
