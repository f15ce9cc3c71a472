//! The Allegro hand turning a ball (DESIGN.md section 7), end to end: the task file with its SDF
//! models, `step` in 3D, goals given as a quaternion or as roll-pitch-yaw, the sampler's results
//! (within the joint limits, penetrating by at most 1 mm), and a plan that reaches yaw pi and
//! replays bit-exactly through the exact step.

mod common;

use assert_cmd::Command;
use contactplan::dynamics::{Gradients, Simulator, StepRequest};
use contactplan::math::quat_angle;
use contactplan::planner::{PlanStatus, plan};
use contactplan::sampler::{self, SamplerProblem};
use contactplan::task::Task;
use serde_json::Value;

fn path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/allegro_hand_ball.toml")
}

fn task() -> Task {
    Task::load(&path()).unwrap()
}

fn csv(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",")
}

fn cli(args: &[&str]) -> Value {
    let out = Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_task_loads_the_hand_and_the_ball() {
    let t = task();
    let m = &t.model;
    assert_eq!((m.n_q, m.n_v, m.n_u_obj, m.n_v_obj, m.n_a), (23, 22, 7, 6, 16));
    let names = m.coordinate_names();
    assert_eq!(
        &names[..7],
        ["sphere_qw", "sphere_qx", "sphere_qy", "sphere_qz", "sphere_x", "sphere_y", "sphere_z"]
    );
    assert_eq!(names[7], "joint_0");
    assert_eq!(names[22], "joint_15");
    // 19 hand geometries (palm box, 18 spheres) and the ball.
    assert_eq!(m.geometries.len(), 20);
    assert!(m.kp.iter().all(|&k| k == 100.0));
    assert_eq!(m.max_distance, 0.025);
}

#[test]
fn step_prints_3d_contacts_and_b_in_q_coordinates() {
    let t = task();
    let q = csv(&t.query.start);
    let mut u = t.query.start[7..].to_vec();
    u[1] += 0.1;
    let p = path();
    let v =
        cli(&["step", "--task", p.to_str().unwrap(), "--q", &q, "--u", &csv(&u), "--gradients", "--json"]);
    assert_eq!(v["status"], "solved");
    let q_next: Vec<f64> = v["q_next"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(q_next.len(), 23);
    let norm: f64 = q_next[..4].iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-12);
    let b = v["B"].as_array().unwrap();
    assert_eq!((b.len(), b[0].as_array().unwrap().len()), (23, 16));
    let a = v["A"].as_array().unwrap();
    assert_eq!((a.len(), a[0].as_array().unwrap().len()), (23, 23));
    let contacts = v["contacts"].as_array().unwrap();
    assert!(!contacts.is_empty());
    for c in contacts {
        let n: Vec<f64> = c["normal"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        assert_eq!(n.len(), 3);
        assert!((n.iter().map(|x| x * x).sum::<f64>().sqrt() - 1.0).abs() < 1e-9);
        assert_eq!(c["force"].as_array().unwrap().len(), 3);
        assert!(c["phi"].as_f64().unwrap() <= 0.025);
    }
}

#[test]
fn a_goal_as_roll_pitch_yaw_equals_the_same_goal_as_a_quaternion() {
    let p = path();
    let yaw: f64 = 0.8;
    let quat = format!("{:?},0,0,{:?},-0.081,0.001,0.071", (0.5 * yaw).cos(), (0.5 * yaw).sin());
    let rpy = format!("0,0,{yaw:?},-0.081,0.001,0.071");
    let common = [
        "sample",
        "--task",
        p.to_str().unwrap(),
        "--samples",
        "4",
        "--iterations",
        "5",
        "--best",
        "2",
        "--json",
        "--threads",
        "1",
    ];
    let mut a: Vec<&str> = common.to_vec();
    a.extend(["--goal", &quat]);
    let mut b: Vec<&str> = common.to_vec();
    b.extend(["--goal-rpy", &rpy]);
    let (va, vb) = (cli(&a), cli(&b));
    assert_eq!(va["samples"], 4);
    assert_eq!(va["best"].as_array().unwrap().len(), 2, "{va}");
    assert_eq!(va["best"], vb["best"]);
    // Not both.
    let mut c: Vec<&str> = common.to_vec();
    c.extend(["--goal", &quat, "--goal-rpy", &rpy]);
    let out = Command::cargo_bin("contactplan").unwrap().args(&c).output().unwrap();
    assert!(!out.status.success());
}

#[test]
fn the_sampler_returns_configurations_within_the_limits_and_barely_penetrating() {
    let t = task();
    let m = &t.model;
    let mut settings = t.sampler.clone();
    settings.samples = 8;
    settings.iterations = 20;
    settings.best = 4;
    let goal = t.goal_cost(&m.object_from_sampling(&[0.0, 0.0, 0.6, -0.081, 0.001, 0.071]));
    let x = t.query.start[..7].to_vec();
    let p = SamplerProblem {
        model: m,
        dynamics: &t.dynamics,
        x: &x,
        goal: &goal,
        settings: &settings,
        trajopt: &t.trajopt,
    };
    let r = sampler::run(&p, 7, false, None).unwrap();
    assert_eq!(r.samples.len(), 8);
    let limits = m.robot_limits();
    let mut cons = contactplan::dynamics::Constraints::<f64>::default();
    for s in &r.samples {
        let q_a = &s.final_q[..];
        assert!(q_a.iter().zip(&limits).all(|(v, l)| *v >= l[0] && *v <= l[1]), "{q_a:?}");
        let q: Vec<f64> = x.iter().chain(q_a).copied().collect();
        cons.build(m, t.dynamics.friction_cone, t.dynamics.n_d, t.dynamics.h, &q);
        let deepest = cons.contacts.iter().map(|c| c.phi).fold(f64::INFINITY, f64::min);
        assert!(deepest >= -1e-3, "penetrates by {deepest}");
    }
}

#[test]
fn the_hand_turns_the_ball_by_pi_and_the_path_replays_through_the_exact_step() {
    let t = task();
    let m = &t.model;
    let goal = t.goal_cost(&t.query.goal);
    let p = t.plan_problem(&goal);
    let r = plan(&p, 1, None, &mut ()).unwrap();
    assert_eq!(r.status, PlanStatus::Reached, "final distance {}", r.final_distance);
    let end = &r.nodes[r.best].q;
    let angle = quat_angle(&end[..4].try_into().unwrap(), &[0.0, 0.0, 0.0, 1.0]);
    assert!(angle <= 0.1, "rotation error {angle}");
    let regrasps =
        common::replay_path(&t, &r, Some(t.planner.max_object_travel.expect("the task bounds the travel")));
    assert!(regrasps >= 1, "turning by pi needs regrasps");
    // The linearization of the start: B in q coordinates (23 rows).
    let mut sim = Simulator::new(m, t.dynamics.clone());
    let out =
        sim.step(&t.query.start, &t.query.start[7..], &StepRequest::smoothed(100.0, Gradients::B)).unwrap();
    assert_eq!(out.b.as_ref().unwrap().rows, 23);
}

#[test]
fn a_landscape_over_two_finger_joints_has_values_and_masks_the_penetrating_cells() {
    use contactplan::landscape::{LandscapeMethod, LandscapeSpec, compute};
    let t = task();
    let m = &t.model;
    let names = m.coordinate_names();
    let axis = |n: &str| names[7..].iter().position(|x| x == n).unwrap();
    let limits = m.robot_limits();
    let (a, b) = (axis("joint_1"), axis("joint_13"));
    let spec = LandscapeSpec {
        axes: [a, b],
        ranges: [limits[a], limits[b]],
        resolution: 8,
        base: t.query.start[7..].to_vec(),
        method: LandscapeMethod::Analytic { kappa: 100.0 },
        seed: 0,
        margin: t.sampler.margin,
    };
    let goal = t.goal_cost(&t.query.goal);
    let l = compute(m, &t.dynamics, &t.query.start[..7], &goal, &spec, None).unwrap();
    assert_eq!(l.values.len(), 64);
    assert!(l.penetrating > 0 && l.penetrating < 64, "{} penetrating", l.penetrating);
    assert!(l.values.iter().filter(|v| v.is_finite()).count() + l.penetrating + l.failed == 64);
    assert!(l.values.iter().filter(|v| v.is_finite()).all(|v| *v > 0.0));
}

/// The dense exact cone step (constraint generation over the contacts, then the whole problem)
/// against Clarabel on the whole problem, over random grasps and commands: the same next
/// configuration, and no impulse on a contact that the dense step left out.
#[test]
fn dense_exact_cone_step_agrees_with_clarabel_on_random_grasps() {
    use contactplan::dynamics::{DynamicsSettings, ExactSolver};
    use rand::{RngExt, SeedableRng};
    let t = task();
    let m = &t.model;
    let clarabel = DynamicsSettings { exact_solver: ExactSolver::Clarabel, ..t.dynamics.clone() };
    let mut dense = Simulator::new(m, t.dynamics.clone());
    let mut reference = Simulator::new(m, clarabel);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut compared = 0;
    for _ in 0..60 {
        let mut q = t.query.start.clone();
        let yaw: f64 = rng.random_range(-3.0..3.0);
        q[..4].copy_from_slice(&[(0.5 * yaw).cos(), 0.0, 0.0, (0.5 * yaw).sin()]);
        for x in &mut q[m.n_u_obj..] {
            *x += rng.random_range(-0.05..0.05);
        }
        let u: Vec<f64> = q[m.n_u_obj..].iter().map(|x| x + rng.random_range(-0.2..0.2)).collect();
        let req = StepRequest { contacts: true, ..StepRequest::exact() };
        let a = dense.step(&q, &u, &req).unwrap();
        let b = reference.step(&q, &u, &req).unwrap();
        if !b.status().is_ok() {
            continue;
        }
        assert!(a.status().is_ok(), "{:?} vs {:?}", a.status, b.status);
        let diff = a.q_next.iter().zip(&b.q_next).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        // Sticking contacts make the step nearly degenerate, where v converges more slowly than
        // the residuals: the whole dense problem and Clarabel differ by up to 4e-7 here, the
        // subset solve and the whole dense problem by up to 7e-7 (seed 11).
        assert!(diff < 5e-6, "q = {q:?} u = {u:?}: {diff}");
        assert_eq!(a.contacts.len(), b.contacts.len());
        // Forces (N) per contact, zero ones included.
        for (ca, cb) in a.contacts.iter().zip(&b.contacts) {
            assert_eq!(ca.pair, cb.pair);
            let df = (0..3).map(|i| (ca.force[i] - cb.force[i]).abs()).fold(0.0, f64::max);
            assert!(df < 1e-4 * (1.0 + cb.force.iter().map(|x| x.abs()).sum::<f64>()), "{ca:?} vs {cb:?}");
        }
        compared += 1;
    }
    assert!(compared >= 50, "{compared} of 60 compared");
}
