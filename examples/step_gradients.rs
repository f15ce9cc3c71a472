//! One smoothed step of planar pushing with its gradients A and B, and a finite-difference check.
//!
//! The pusher starts 0.1 m left of the box (the task's start `q = [box_x, box_y, box_theta,
//! pusher_x, pusher_y] = [0, 0, 0, -0.7, 0]`) and is commanded 0.3 m to the right and 0.1 m up
//! (`u = [-0.4, 0.1]`, absolute pusher positions). One log-barrier smoothed step (the task's
//! `kappa`) returns the next configuration `q+` with `A = dq+/dq` and `B = dq+/du`. Prints:
//!
//! - the step's status, `q` and `q+`;
//! - `A` (5 x 5) and `B` (5 x 2), each with its shape, one row per line;
//! - the first column of `B` beside its central finite difference
//!   `(q+(u + d e_0) - q+(u - d e_0)) / 2d` with `d = 1e-6`, and their largest difference
//!   (about 1e-11: the analytic gradient and the difference quotient agree).
//!
//! ```sh
//! cargo run --release --example step_gradients
//! ```

use contactplan::dynamics::{Gradients, Simulator, StepRequest};
use contactplan::math::DenseMat;
use contactplan::task::Task;

fn main() -> anyhow::Result<()> {
    let task = Task::builtin("planar_pushing").expect("a built-in task");
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let q = task.query.start.clone();
    let u = [-0.4, 0.1];

    let out = sim.step(&q, &u, &StepRequest::smoothed(task.dynamics.kappa, Gradients::AB))?;
    let (a, b) = (out.a.as_ref().expect("A was asked for"), out.b.as_ref().expect("B was asked for"));
    println!("smoothed step (kappa = {}): {}", task.dynamics.kappa, out.status());
    println!("q  = {q:.5?}");
    println!("q+ = {:.5?}", out.q_next);
    print_matrix("A = dq+/dq", a);
    print_matrix("B = dq+/du", b);

    // Column 0 of B against a central difference of q+ in u[0] (smoothed steps, no gradients).
    let d = 1e-6;
    let next = |sim: &mut Simulator, du: f64| -> anyhow::Result<Vec<f64>> {
        let shifted = [u[0] + du, u[1]];
        Ok(sim.step(&q, &shifted, &StepRequest::smoothed(task.dynamics.kappa, Gradients::None))?.q_next)
    };
    let (plus, minus) = (next(&mut sim, d)?, next(&mut sim, -d)?);
    println!("column 0 of B (d q+ / d u[0]) beside its finite difference (d = {d:e}):");
    let mut worst = 0.0_f64;
    for (r, name) in task.model.coordinate_names().iter().enumerate() {
        let fd = (plus[r] - minus[r]) / (2.0 * d);
        worst = worst.max((fd - b.at(r, 0)).abs());
        println!("  {name:<10} B {:>10.6}  finite difference {fd:>10.6}", b.at(r, 0));
    }
    println!("largest difference {worst:.2e}");
    Ok(())
}

/// A matrix with its shape, one row per line.
fn print_matrix(name: &str, m: &DenseMat) {
    println!("{name} ({} x {}):", m.rows, m.cols);
    for r in 0..m.rows {
        println!("  {:>9.5?}", m.row(r));
    }
}
