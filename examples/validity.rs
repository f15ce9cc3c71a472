//! How physically valid a plan's steps are: every contact step of a planned trajectory run in the
//! second-order simulator, against the quasi-dynamic models that could have predicted it.
//!
//! The report's roadmap item 2 asks whether incremental rollouts (a command reached over `n`
//! sub-steps of the exact step, `dynamics::rollout`) are needed; [experiments.md] answered it
//! with the sampler's metric. This example answers it with physical validity as the measure. It
//! plans a task (default `planners/allegro_hand_ball.toml`, seed 1; or the task file and seed
//! given as arguments), exports the path with its transition motions, and for every contact step
//! `(q, u)` of it compares, from the same `q` at rest:
//!
//! - the plant: the second-order simulator (the task's `[dynamics.second_order]`, effort limits
//!   off, as the plans ignore them) over `h`, the joint PD tracking the first-order hold from
//!   `q_a` to `u`, as `contactplan execute` runs it;
//! - the planner's model: one exact quasi-dynamic step (the trajectory's next state);
//! - incremental rollouts of 2, 5 and 10 exact sub-steps.
//!
//! For each model it prints the median and 90th percentile, over the steps, of the object's
//! rotation error (rad) and position error (mm) against the plant. A model whose errors are
//! smaller predicts the plant better; equal errors say the sub-steps are not needed.
//!
//! ```sh
//! cargo run --release --example validity
//! cargo run --release --example validity -- planners/planar_hand.toml 3
//! ```
//!
//! [experiments.md]: ../docs/experiments.md

use contactplan::dynamics::{SecondOrder, SecondOrderOutput, Simulator, StepRequest, rollout};
use contactplan::execute::object_errors;
use contactplan::planner::plan;
use contactplan::task::Task;
use contactplan::trajectory::Trajectory;
use std::path::PathBuf;

/// The incremental rollouts compared with the one exact step.
const INCREMENTS: [usize; 3] = [2, 5, 10];

fn main() -> anyhow::Result<()> {
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/planners/allegro_hand_ball.toml");
    let path = std::env::args().nth(1).map_or_else(|| PathBuf::from(default), PathBuf::from);
    let seed: u64 = std::env::args().nth(2).map_or(Ok(1), |s| s.parse())?;
    let task = Task::load(&path)?;
    let m = &task.model;
    let goal = task.goal_cost(&task.query.goal);
    let result = plan(&task.plan_problem(&goal), seed, None, &mut ())?;
    let mut sim = Simulator::new(m, task.dynamics.clone());
    let traj = Trajectory::from_path(&mut sim, &result.nodes, &result.path, task.planner.increments)?;
    println!(
        "task {}, seed {seed}: {}, {} steps of h = {} s",
        m.name,
        result.status,
        traj.steps.len(),
        traj.h
    );

    let mut settings = task.dynamics.second_order.clone();
    settings.effort_limits = false;
    let substeps = settings.substeps(traj.h).map_err(anyhow::Error::msg)?;
    let mut plant = SecondOrder::new(m, &task.dynamics, settings);
    let mut out = SecondOrderOutput::default();
    let models: Vec<String> = std::iter::once("one exact step".to_string())
        .chain(INCREMENTS.iter().map(|n| format!("{n} sub-steps")))
        .collect();
    let mut errors: Vec<Vec<(f64, f64)>> = vec![Vec::new(); models.len()];
    let no = m.n_u_obj;
    for k in 1..traj.steps.len() {
        let (prev, step) = (&traj.steps[k - 1], &traj.steps[k]);
        let Some(u) = step.u.as_ref().filter(|_| !step.transition) else { continue };
        let Some(real) = plant_step(&mut plant, &mut out, &prev.q, u, substeps) else { continue };
        let mut predicted = vec![step.q.clone()];
        for n in INCREMENTS {
            let mut o = Default::default();
            predicted.push(rollout(&mut sim, &prev.q, u, n, &StepRequest::exact(), &mut o)?.q);
        }
        for (e, p) in errors.iter_mut().zip(&predicted) {
            e.push(object_errors(m, &real[..no], &p[..no]));
        }
    }
    println!("{} contact steps; object error against the plant, median / 90th percentile:", errors[0].len());
    println!("{:<16} {:>18} {:>18}", "model", "rotation (rad)", "position (mm)");
    for (name, e) in models.iter().zip(&errors) {
        let (rot, pos) = (spread(e.iter().map(|x| x.0)), spread(e.iter().map(|x| 1e3 * x.1)));
        println!("{name:<16} {:>8.4} / {:<7.4} {:>8.2} / {:<7.2}", rot.0, rot.1, pos.0, pos.1);
    }
    Ok(())
}

/// The plant from `q` at rest over one step of `substeps` second-order steps, the joint PD
/// tracking the first-order hold from `q_a` to `u`: the configuration it ends in, `None` when a
/// second-order step fails.
fn plant_step(
    plant: &mut SecondOrder<'_>,
    out: &mut SecondOrderOutput,
    q: &[f64],
    u: &[f64],
    substeps: usize,
) -> Option<Vec<f64>> {
    let m = plant.model();
    let (mut q, mut v) = (q.to_vec(), vec![0.0; m.n_v]);
    let r0 = q[m.n_u_obj..].to_vec();
    let h = substeps as f64 * plant.settings().dt;
    let r_dot: Vec<f64> = u.iter().zip(&r0).map(|(u, r)| (u - r) / h).collect();
    for i in 1..=substeps {
        let s = i as f64 / substeps as f64;
        let r: Vec<f64> = r0.iter().zip(u).map(|(a, b)| a + s * (b - a)).collect();
        plant.step_into(&q, &v, &r, &r_dot, out).ok()?;
        if !out.status().is_ok() {
            return None;
        }
        q.clone_from(&out.q_next);
        v.clone_from(&out.v_next);
    }
    Some(q)
}

/// The median and the 90th percentile (nearest rank) of `values`; NaN when there are none.
fn spread(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let mut v: Vec<f64> = values.collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    (rank(0.5), rank(0.9))
}
