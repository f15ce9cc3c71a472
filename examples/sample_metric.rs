//! The goal-conditioned contact sampler on planar pushing, then the n-best metric of its samples.
//!
//! The box sits at the origin and the goal is 1 m below it (the task's `[query]`). The sampler
//! draws 20 pusher positions around the box (seed 0) and moves each by 200 descent steps of the
//! task's `[sampler]` (analytic gradients of the smoothed dynamics) towards where a push moves
//! the box to the goal. Every final configuration is then scored like a planner node: the capped
//! one-step command `u_r*` and the goal cost after it, on the smoothed and on the exact
//! dynamics. Prints:
//!
//! - the run: samples, iterations, time, how many ended in contact with the box;
//! - the N = 5 best samples by that cost (the task's `best`), each with its pusher position,
//!   the sampler's own cost, the smoothed and exact costs after `u_r*`, and `u_r*`;
//! - the n-best metric (the mean smoothed cost of those N) of the initial and of the final
//!   samples, on the smoothed and on the exact dynamics: the descent lowers it from about 1.0
//!   (the random initial positions barely move the box) to about 0.9.
//!
//! The numbers are those of `contactplan sample --samples 20 --iterations 200`.
//!
//! ```sh
//! cargo run --release --example sample_metric
//! ```

use contactplan::sampler::{self, SamplerProblem, SamplerSettings};
use contactplan::task::Task;
use contactplan::trajopt::{evaluate_all, n_best};

fn main() -> anyhow::Result<()> {
    let task = Task::builtin("planar_pushing").expect("a built-in task");
    let m = &task.model;
    let x = &task.query.start[..m.n_u_obj];
    let goal = task.goal_cost(&task.query.goal);
    // A small budget: 20 samples x 200 iterations (the task asks for 50 x 700).
    let settings = SamplerSettings { samples: 20, iterations: 200, ..task.sampler.clone() };
    let problem = SamplerProblem {
        model: m,
        dynamics: &task.dynamics,
        x,
        goal: &goal,
        settings: &settings,
        trajopt: &task.trajopt,
    };
    // Seed 0; `false`: no per-iteration record; `None`: no progress callback.
    let run = sampler::run(&problem, 0, false, None)?;
    let in_contact = run.samples.iter().filter(|s| s.in_contact).count();
    println!(
        "{} samples x {} iterations in {:.3} s; {in_contact} end in contact",
        run.samples.len(),
        settings.iterations,
        run.time_s
    );

    // The n-best metric: each full configuration (object pose, then the robot) after its capped
    // one-step command; the N lowest smoothed costs define it.
    let full = |qa: &[f64]| -> Vec<f64> { x.iter().chain(qa).copied().collect() };
    let finals: Vec<Vec<f64>> = run.samples.iter().map(|s| full(&s.final_q)).collect();
    let initials: Vec<Vec<f64>> = run.samples.iter().map(|s| full(&s.initial)).collect();
    let evals = evaluate_all(m, &task.dynamics, &goal, &task.trajopt, &finals);
    let initial_evals = evaluate_all(m, &task.dynamics, &goal, &task.trajopt, &initials);
    let (best, initial_best) = (n_best(&evals, settings.best), n_best(&initial_evals, settings.best));
    println!("best {} after the capped command u_r*:", best.indices.len());
    for &i in &best.indices {
        let (s, e) = (&run.samples[i], &evals[i]);
        println!(
            "  pusher {:.4?}  sampler cost {:.6}  smoothed {:.6}  exact {:.6}  u_r* {:.4?}",
            s.final_q, s.cost, e.cost_smoothed, e.cost_exact, e.u_r
        );
    }
    println!(
        "n-best metric (N = {}): initial {:.6} -> final {:.6} (exact dynamics: {:.6} -> {:.6})",
        best.indices.len(),
        initial_best.smoothed,
        best.smoothed,
        initial_best.exact,
        best.exact
    );
    Ok(())
}
