//! Plan with the RRT from a task file and print the path.
//!
//! Loads a task file (default `planners/planar_pushing.toml`, or the path given as the first
//! argument), plans from the task's `[query] start` to its `[query] goal` with the task's
//! `[planner]` settings and seed 0, and prints:
//!
//! - the task, the start and the goal;
//! - the status (`reached`, `node_limit`, ...), the tree size and the final distance to the goal;
//! - the path, one line per node from the start: how it was reached (`start`, `command u = (..)`
//!   or `regrasp`), then the object pose and the robot configuration, named by coordinate.
//!
//! A run of consecutive regrasps is collapsed into the last, as `contactplan plan` reports it (a
//! regrasp's transition motion starts from the state before the run). The numbers are those of
//! `contactplan plan --seed 0` on the same task.
//!
//! ```sh
//! cargo run --release --example plan
//! cargo run --release --example plan -- planners/planar_hand.toml
//! ```

use contactplan::planner::{Edge, collapse_regrasps, plan};
use contactplan::task::Task;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let default = concat!(env!("CARGO_MANIFEST_DIR"), "/planners/planar_pushing.toml");
    let path = std::env::args().nth(1).map_or_else(|| PathBuf::from(default), PathBuf::from);
    let task = Task::load(&path)?;
    let m = &task.model;
    let goal = task.goal_cost(&task.query.goal);

    // The task's query and planner settings; `()` observes nothing, `None`: no Ctrl-C flag.
    let seed = 0;
    let result = plan(&task.plan_problem(&goal), seed, None, &mut ())?;

    println!("task {} ({}), seed {seed}", m.name, task.origin);
    println!("start {:?} -> goal {:?}", task.query.start, task.query.goal);
    println!(
        "{}: {} nodes, {} iterations; final distance {:.4}",
        result.status,
        result.nodes.len(),
        result.iterations,
        result.final_distance
    );
    let names = m.coordinate_names();
    let named = |range: std::ops::Range<usize>, q: &[f64]| -> String {
        range.map(|i| format!("{}={:.4}", names[i], q[i])).collect::<Vec<_>>().join(" ")
    };
    for (k, &i) in collapse_regrasps(&result.nodes, &result.path, m.n_u_obj).iter().enumerate() {
        let node = &result.nodes[i];
        let how = match &node.edge {
            Edge::Root => "start".to_string(),
            Edge::Command(u) => format!("command u = {u:.3?}"),
            Edge::Regrasp => "regrasp".to_string(),
        };
        println!(
            "{k:3} {how:<34} object {}  robot {}",
            named(0..m.n_u_obj, &node.q),
            named(m.n_u_obj..m.n_q, &node.q)
        );
    }
    Ok(())
}
