//! The planar rope task (`planners/planar_rope.toml`): it loads with the rope of
//! `rope_planar_10.sdf` on a rough table and a U of goal points, A and B match finite differences
//! with a finger pushing the bent rope, a plan reaches the U and replays bit for bit under the
//! exact step (its regrasps release the rope and let it settle first), and its trajectory exports
//! without teleports and refines.

mod common;

use common::check_gradients;
use contactplan::dynamics::{Simulator, StepRequest};
use contactplan::planner::{Edge, PlanStatus, plan};
use contactplan::sampler::Admissible;
use contactplan::task::Task;
use contactplan::trajectory::TransitionSettings;
use contactplan::trajectory::transition::SETTLED;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

fn task_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/planar_rope.toml")
}

fn rope() -> Task {
    Task::load(&task_path()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_rope_task_has_the_sdf_rope_a_rough_table_and_a_u_of_goal_points() {
    let t = rope();
    let m = &t.model;
    let names = m.coordinate_names();
    assert_eq!(&names[..4], ["rope_x_joint", "rope_y_joint", "rope_theta", "bend_1"]);
    assert_eq!((m.n_u_obj, m.n_a), (12, 4));
    assert!(m.has_articulated_object() && m.object_force_varies());
    assert_eq!(m.support.as_ref().map(|s| s.mu), Some(1.0));
    assert_eq!(t.query.goal_points.len(), 3);
    assert!(t.refine.settle_steps > 0);
    // The start: the rope straight, the fingers clear of it; its goal cost is the U's depth.
    assert!(common::min_phi(m, &t.query.start) > 0.0);
    let g = t.goal_cost(&t.query.goal);
    assert!(g.distance(&t.query.start) > 0.3, "{}", g.distance(&t.query.start));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn rope_a_and_b_match_finite_differences_with_a_finger_pushing_it(
        bends in prop::collection::vec(-0.4f64..0.4, 9),
        fy in 0.025f64..0.04,
        du in prop::collection::vec(-0.03f64..0.03, 4),
    ) {
        // Finger 1 touching the bent rope from above near its middle, pushing down (-y); finger 2
        // away.
        let t = rope();
        let mut q = t.query.start.clone();
        q[3..12].copy_from_slice(&bends);
        q[12..].copy_from_slice(&[0.22, fy, 0.35, 0.3]);
        // Not in penetration (a finger deep in a capsule, near its axis, is not a state a plan
        // visits).
        prop_assume!(common::min_phi(&t.model, &q) > 0.0);
        let mut u: Vec<f64> = q[12..].iter().zip(&du).map(|(a, b)| a + b).collect();
        u[1] -= 0.03;
        check_gradients(&t, &q, &u, 100.0, 1e-4)?;
    }
}

/// The steps of a regrasp's motion (from `from`) that release the rope
/// ([`common::released_steps`]; `replay_path` checks that the rope stays still after them), with
/// every command of the motion within the cap.
fn check_release(t: &Task, from: &[f64], motion: &[(Vec<f64>, Vec<f64>)]) -> usize {
    let no = t.model.n_u_obj;
    let s = TransitionSettings::of_task(t);
    let mut q = from;
    for (k, (next, u)) in motion.iter().enumerate() {
        let far = common::max_diff(u, &q[no..]);
        assert!(far <= s.u_max * (1.0 + 1e-12), "step {k}: |u - q_a| = {far}");
        q = next;
    }
    common::released_steps(t, from, motion)
}

#[test]
fn a_plan_pushes_the_rope_into_the_u_and_replays_under_the_exact_step() {
    let t = rope();
    let goal = t.goal_cost(&t.query.goal);
    let r = plan(&t.plan_problem(&goal), 1, None, &mut ()).unwrap();
    assert_eq!(r.status, PlanStatus::Reached, "{}", r.final_distance);
    let end = &r.nodes[*r.path.last().unwrap()].q;
    assert!(goal.distance(end) <= t.planner.tolerance);
    assert!(common::replay_path(&t, &r, None) >= 1, "the test wants a regrasp");
    // Every regrasp lets go of the rope and lets it settle first; at least one plan's release
    // moves it (the rope springs back), and the robot then goes around it without touching it.
    let mut released = 0;
    for w in r.path.windows(2) {
        let b = &r.nodes[w[1]];
        if matches!(b.edge, Edge::Regrasp) && !b.motion.is_empty() {
            let mut start = w[0];
            while let (Edge::Regrasp, Some(p)) = (&r.nodes[start].edge, r.nodes[start].parent) {
                start = p;
            }
            released += usize::from(check_release(&t, &r.nodes[start].q, &b.motion) > 0);
        }
    }
    assert!(released >= 1, "no regrasp of the path moved the rope on release");
}

#[test]
fn a_released_bent_rope_springs_back_and_comes_to_rest() {
    // Finger 1 holding the rope bent round it: the release lifts the finger off, the rope springs
    // back (its hinges overcome the table's friction) and then stays where it came to rest.
    let t = rope();
    let no = t.model.n_u_obj;
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let mut q = t.query.start.clone();
    q[12..].copy_from_slice(&[0.25, 0.03, 0.6, 0.3]);
    for _ in 0..6 {
        let u = [q[12], q[13] - 0.05, q[14], q[15]];
        q = sim.step(&q, &u, &StepRequest::exact()).unwrap().q_next;
    }
    let bend = q[3..12].iter().fold(0.0_f64, |m, b| m.max(b.abs()));
    assert!(bend > 0.5, "the push bends the rope: {bend}");
    let s = TransitionSettings::of_task(&t);
    let limits = t.model.robot_limits();
    let (rest, moves) = s.released(&mut sim, &limits, &q).expect("the rope comes to rest");
    assert_eq!(moves.last().unwrap().0, rest);
    let sprang = common::max_diff(&rest[..no], &q[..no]);
    assert!(sprang > 1e-3, "the rope springs back: {sprang}");
    let mut adm = Admissible::new(&t.model, limits.clone(), 0.0);
    assert!(adm.movable_object_phi(&rest[..no], &rest[no..]) >= s.clearance);
    let after = sim.step(&rest, &rest[no..], &StepRequest::exact()).unwrap().q_next;
    assert!(common::max_diff(&after, &rest) <= SETTLED, "at rest");
    // Without settling the same regrasp has no motion: its lift-off moves the rope.
    let strict = TransitionSettings { settle_steps: 0, ..s };
    let qa = [0.25, 0.3, 0.6, 0.3];
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert!(strict.regrasp(&mut sim, &limits, &q, &mut rng, |_, _| Some(qa.to_vec())).is_err());
    let moves = s.regrasp(&mut sim, &limits, &q, &mut rng, |_, _| Some(qa.to_vec())).expect("with settling");
    let reached = common::max_diff(&moves.last().unwrap().0[no..], &qa);
    assert!(reached <= 1e-6, "the motion ends at the new grasp: {reached}");
}

#[test]
fn a_sampler_box_emptied_by_a_far_object_has_no_sample() {
    // The workspace is relative to the rope's first end: with the rope 2 m away, the box within
    // the joint limits is empty and the sampler finds nothing (it used to panic).
    let t = rope();
    let mut x = t.query.start[..t.model.n_u_obj].to_vec();
    x[0] = 2.0;
    let bounds = t.sampler.bounds(&t.model, &x);
    assert!(bounds.iter().any(|b| b[0] > b[1]));
    let mut adm = Admissible::new(&t.model, bounds, 0.0);
    assert_eq!(adm.sample(&x, &mut ChaCha8Rng::seed_from_u64(0), 100, None), None);
}

#[test]
fn the_rope_plan_exports_an_executable_trajectory_that_refines() {
    let dir = common::scratch_dir("rope", "refine");
    let traj = dir.join("rope.json");
    let task = task_path();
    let (task, traj) = (task.to_str().unwrap(), traj.to_str().unwrap());
    let o = common::contactplan(&["plan", task, "--seed", "1", "--no-log", "--trajectory", traj]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = common::contactplan(&["refine", traj, "--task", task, "--no-log", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = common::json_report(&o);
    let (before, after) =
        (v["final_distance_before"].as_f64().unwrap(), v["final_distance_after"].as_f64().unwrap());
    assert!(before <= 0.05 && after <= before + 1e-9, "{before} -> {after}");
    let t = contactplan::trajectory::Trajectory::read(Path::new(traj)).unwrap();
    assert!(!t.has_teleports(), "the export has no teleport");
    let rope = rope();
    let mut sim = Simulator::new(&rope.model, rope.dynamics.clone());
    assert_eq!(t.replay_error(&mut sim), 0.0, "bit for bit");
    let _ = std::fs::remove_dir_all(&dir);
}
