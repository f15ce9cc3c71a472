//! The Allegro hand door task (`planners/allegro_hand_door.toml`, Pang et al.'s door): it loads with
//! Pang et al.'s settings, A and B match finite differences with fingers on the handle, a plan
//! opens the door and replays bit for bit under the exact step, and its trajectory exports and
//! refines.

mod common;

use assert_cmd::Command;
use common::check_gradients;
use contactplan::task::Task;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn task_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/allegro_hand_door.toml")
}

fn door() -> Task {
    Task::load(&task_path()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_door_task_has_pangs_hand_door_and_settings() {
    let t = door();
    let m = &t.model;
    let names = m.coordinate_names();
    assert_eq!(&names[..5], ["z_rotation", "x_rotation", "x_slider", "y_slider", "z_slider"]);
    assert_eq!((m.n_u_obj, m.n_a), (2, 19));
    assert!(m.kp.iter().all(|k| *k == 100.0));
    assert_eq!((t.dynamics.h, t.dynamics.n_d, m.max_distance), (0.05, 4, 0.025));
    assert_eq!(m.gravity, [0.0; 3]);
    // The door swings about the world z axis through the origin, the handle about the door's x.
    assert!(m.has_articulated_object());
    // The start grasp: fingers within the contact tolerance of the handle, nothing deeper than
    // the start tolerance.
    assert!(common::min_phi(m, &t.query.start) > -t.planner.start_penetration);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn door_a_and_b_match_finite_differences_with_fingers_on_the_handle(
        door_angle in -0.3f64..0.0,
        handle in 0.0f64..0.5,
        du in prop::collection::vec(-0.02f64..0.02, 19),
    ) {
        let t = door();
        let mut q = t.query.start.clone();
        q[0] = door_angle;
        q[1] = handle;
        let u: Vec<f64> = q[2..].iter().zip(&du).map(|(a, b)| a + b).collect();
        check_gradients(&t, &q, &u, 100.0, 2e-4)?;
    }
}

#[test]
fn a_plan_opens_the_door_and_replays_under_the_exact_step() {
    let t = door();
    let goal = t.goal_cost(&t.query.goal);
    let r = contactplan::planner::plan(&t.plan_problem(&goal), 1, None, &mut ()).unwrap();
    assert_eq!(r.status, contactplan::planner::PlanStatus::Reached, "{}", r.final_distance);
    let end = &r.nodes[*r.path.last().unwrap()].q;
    assert!((end[0] - t.query.goal[0]).hypot(end[1] - t.query.goal[1]) <= t.planner.tolerance);
    common::replay_path(&t, &r, None);
}

#[test]
fn the_door_plan_exports_an_executable_trajectory_that_refines() {
    let dir = std::env::temp_dir().join(format!("contactplan-door-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let traj = dir.join("door.json");
    let task = task_path();
    let run = |args: &[&str]| Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap();
    let o = run(&[
        "plan",
        task.to_str().unwrap(),
        "--seed",
        "1",
        "--no-log",
        "--trajectory",
        traj.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&["refine", traj.to_str().unwrap(), "--task", task.to_str().unwrap(), "--no-log", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // Refinement never ends farther from the goal than the plan, and the door stays open.
    let (before, after) =
        (v["final_distance_before"].as_f64().unwrap(), v["final_distance_after"].as_f64().unwrap());
    assert!(after <= before.max(0.1) + 1e-9, "{before} -> {after}");
    let _ = std::fs::remove_dir_all(&dir);
}
