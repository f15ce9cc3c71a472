//! `[query] goal_points`: the cost, its gradient and the point Jacobian against finite
//! differences (an elastic rope, a free ball in 3D), the pose that meets the points, the errors
//! of bad goal points, and the planner, sampler and CLI on a goal given by points.

mod common;

use contactplan::goal::GoalCost;
use contactplan::task::Task;
use proptest::prelude::*;
use std::path::Path;

fn data(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

/// A task from `rel` with its `goal = [...]` line replaced by `points` (TOML).
fn with_points(text: &str, origin: &str, points: &str) -> Result<Task, String> {
    let start = text.find("\ngoal = [").expect("a goal line") + 1;
    let end = start + text[start..].find(']').unwrap() + 1;
    let t = format!("{}{points}{}", &text[..start], &text[end..]);
    Task::parse(&t, origin).map_err(|e| e.to_string())
}

fn rope(points: &str) -> Task {
    let text = std::fs::read_to_string(data("rope.toml")).unwrap();
    with_points(&text, &data("rope.toml").display().to_string(), points).unwrap_or_else(|e| panic!("{e}"))
}

/// Both ends and the middle of the rope (links of 5 cm along x).
const ROPE_POINTS: &str = r#"goal_points = [
  { body = "link_00", point = [0.0, 0.0], target = [0.1, 0.15] },
  { body = "link_04", point = [0.05, 0.0], target = [0.2, -0.02], weight = 2.0 },
  { body = "link_09", point = [0.05, 0.0], target = [0.3, 0.15] },
]"#;

const BALL_POINTS: &str = r#"goal_points = [
  { body = "ball", point = [0.05, 0.0, 0.0], target = [0.2, 0.1, 0.1] },
  { body = "ball", point = [0.0, 0.0, 0.05], target = [0.1, 0.15, 0.12], weight = 0.5 },
]"#;

fn ball() -> Task {
    let text = std::fs::read_to_string(data("ball_push_3d.toml")).unwrap();
    with_points(&text, &data("ball_push_3d.toml").display().to_string(), BALL_POINTS)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn cost_of(task: &Task) -> GoalCost {
    task.goal_cost(&task.query.goal)
}

/// A random object configuration of `task`: scalars in `[-0.5, 0.5]`, unit quaternions.
fn object_config(task: &Task, seed: &[f64]) -> Vec<f64> {
    let layout = task.model.object_layout();
    let mut x: Vec<f64> =
        (0..task.model.n_u_obj).map(|i| seed[i % seed.len()] * (1.0 + 0.1 * i as f64)).collect();
    layout.normalize(&mut x);
    x
}

/// The gradient against central differences in `q` coordinates (quaternion entries perturbed
/// as they are: the cost is defined off the unit sphere through the rotation matrix).
fn gradient_matches(task: &Task, x: &[f64]) -> Result<(), TestCaseError> {
    let g = cost_of(task);
    let mut grad = vec![0.0; x.len()];
    g.gradient(x, &mut grad);
    let h = 1e-6;
    for j in 0..x.len() {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        let fd = (g.cost(&xp) - g.cost(&xm)) / (2.0 * h);
        prop_assert!((fd - grad[j]).abs() <= 1e-6 * (1.0 + fd.abs()), "d/dx[{j}]: {} vs fd {fd}", grad[j]);
    }
    Ok(())
}

/// The point Jacobian against central differences along the retraction `x (+) h e_k`.
fn jacobian_matches(task: &Task, x: &[f64]) -> Result<(), TestCaseError> {
    let g = cost_of(task);
    let p = g.points.as_ref().unwrap();
    let layout = task.model.object_layout();
    let j = p.point_jacobian(x);
    let h = 1e-6;
    for k in 0..layout.n_v {
        let mut d = vec![0.0; layout.n_v];
        let (mut xp, mut xm) = (vec![0.0; layout.n_q], vec![0.0; layout.n_q]);
        d[k] = h;
        layout.retract(x, &d, &mut xp);
        d[k] = -h;
        layout.retract(x, &d, &mut xm);
        let (pp, pm) = (p.positions(&xp), p.positions(&xm));
        for i in 0..pp.len() {
            for c in 0..3 {
                let fd = (pp[i][c] - pm[i][c]) / (2.0 * h);
                let a = j.at(3 * i + c, k);
                prop_assert!(
                    (fd - a).abs() <= 1e-7 * (1.0 + fd.abs()),
                    "J[{}][{k}]: {a} vs fd {fd}",
                    3 * i + c
                );
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn rope_gradient_and_point_jacobian_are_exact(seed in prop::collection::vec(-0.5f64..0.5, 12)) {
        let task = rope(ROPE_POINTS);
        let x = object_config(&task, &seed);
        gradient_matches(&task, &x)?;
        jacobian_matches(&task, &x)?;
    }

    #[test]
    fn free_ball_gradient_and_point_jacobian_are_exact(seed in prop::collection::vec(-0.5f64..0.5, 7)) {
        let task = ball();
        let mut x = object_config(&task, &seed);
        x[0] += 1.0; // away from the zero quaternion
        task.model.object_layout().normalize(&mut x);
        gradient_matches(&task, &x)?;
        jacobian_matches(&task, &x)?;
    }
}

#[test]
fn cost_is_the_weighted_sum_of_the_residual_and_the_points_follow_the_kinematics() {
    let task = rope(ROPE_POINTS);
    let g = cost_of(&task);
    let x = object_config(&task, &[0.1, -0.2, 0.3, 0.05, -0.1]);
    let mut r = vec![0.0; g.residual_len()];
    g.residual(&x, &mut r);
    let sum: f64 = r.iter().zip(g.residual_weights()).map(|(e, w)| w * e * e).sum();
    assert!((sum - g.cost(&x)).abs() <= 1e-15 * (1.0 + sum), "{sum} vs {}", g.cost(&x));
    // The straight rope at the origin: its first link's origin at (x, y), the last link's end
    // 0.5 m along the rope direction.
    let mut x = vec![0.0; 12];
    x[0] = 0.1;
    x[1] = -0.2;
    x[2] = 0.3;
    let p = g.points.as_ref().unwrap().positions(&x);
    let end = [0.1 + 0.5 * 0.3f64.cos(), -0.2 + 0.5 * 0.3f64.sin(), 0.0];
    assert!((0..3).all(|k| (p[0][k] - [0.1, -0.2, 0.0][k]).abs() < 1e-12), "{:?}", p[0]);
    assert!((0..3).all(|k| (p[2][k] - end[k]).abs() < 1e-12), "{:?} vs {end:?}", p[2]);
}

#[test]
fn the_query_goal_is_a_pose_that_meets_the_points() {
    // Targets taken from a bent rope: the solved pose meets them (the points leave the rest of
    // the shape free, so it need not be that rope).
    let task = rope(ROPE_POINTS);
    let layout = task.model.object_layout();
    let bent: Vec<f64> = [0.05, 0.02, 0.1].into_iter().chain([0.3; 9]).collect();
    let probe = cost_of(&task);
    let pos = probe.points.as_ref().unwrap().positions(&bent);
    let spec = |i: usize, body: &str, px: f64| {
        format!("{{ body = \"{body}\", point = [{px}, 0.0], target = [{}, {}] }}", pos[i][0], pos[i][1])
    };
    let points = format!(
        "goal_points = [{}, {}, {}]",
        spec(0, "link_00", 0.0),
        spec(1, "link_04", 0.05),
        spec(2, "link_09", 0.05)
    );
    let task = rope(&points);
    let g = cost_of(&task);
    assert!(g.cost(&task.query.goal) < 1e-16, "cost {} at {:?}", g.cost(&task.query.goal), task.query.goal);
    let mut bounded = task.query.goal.clone();
    layout.normalize(&mut bounded);
    task.check_object_pose("goal", &bounded).unwrap();
}

#[test]
fn bad_goal_points_are_errors_naming_the_field() {
    let text = std::fs::read_to_string(data("rope.toml")).unwrap();
    let origin = data("rope.toml").display().to_string();
    let err = |points: &str| with_points(&text, &origin, points).unwrap_err();
    let has = |e: String, parts: &[&str]| {
        for p in parts {
            assert!(e.contains(p), "expected {p:?} in: {e}");
        }
    };
    has(
        err(r#"goal_points = [{ body = "nope", target = [0.0, 0.0] }]"#),
        &["query.goal_points[0].body", "nope", "link_00"],
    );
    has(
        err(r#"goal_points = [{ body = "finger1", target = [0.0, 0.0] }]"#),
        &["query.goal_points[0].body", "not an object"],
    );
    has(
        err(r#"goal_points = [{ body = "link_00", target = [0.0, 0.0, 0.0] }]"#),
        &["query.goal_points[0].target", "expected 2 values", "planar"],
    );
    has(
        err(r#"goal_points = [{ body = "link_00", point = [0.0, nan], target = [0.0, 0.0] }]"#),
        &["query.goal_points[0].point"],
    );
    has(
        err(r#"goal_points = [{ body = "link_00", target = [0.0, 0.0], weight = -1.0 }]"#),
        &["query.goal_points[0].weight", ">= 0"],
    );
    has(
        err(r#"goal_points = [{ body = "link_00", target = [0.0, 0.0], weight = 0.0 }]"#),
        &["not all be zero"],
    );
    has(err("goal_points = []"), &["query.goal_points", "at least one"]);
    has(
        err(r#"goal_points = [{ body = "link_00", target = [0.0, 0.0], colour = 1 }]"#),
        &["unknown field `colour`"],
    );
    // Both, or neither.
    has(
        err(&format!(
            "goal = [{}]\n{}",
            ["0.0"; 12].join(", "),
            r#"goal_points = [{ body = "link_00", target = [0.0, 0.0] }]"#
        )),
        &["either query.goal or query.goal_points"],
    );
    has(err(""), &["query.goal", "missing", "goal_points"]);
}

/// Planar pushing towards two corners of the box at the task's goal pose `(0, -1, 0)`: the
/// planner reaches it by the point cost, and its best node's corners are within tolerance.
fn pushing_by_corners() -> Task {
    let points = r#"goal_points = [
  { body = "box", point = [0.5, 0.5], target = [0.5, -0.5] },
  { body = "box", point = [-0.5, -0.5], target = [-0.5, -1.5] },
]"#;
    with_points(contactplan::task::PLANAR_PUSHING, "built-in:planar_pushing", points).unwrap()
}

#[test]
fn the_planner_reaches_a_goal_given_by_points() {
    let task = pushing_by_corners();
    assert!(
        (task.query.goal[1] + 1.0).abs() < 1e-6 && task.query.goal[2].abs() < 1e-6,
        "{:?}",
        task.query.goal
    );
    let goal = cost_of(&task);
    let p = task.plan_problem(&goal);
    let r = contactplan::planner::plan(&p, 1, None, &mut ()).unwrap();
    assert_eq!(r.status, contactplan::planner::PlanStatus::Reached, "{:?}", r.final_distance);
    let last = &r.nodes[*r.path.last().unwrap()].q;
    let corners = goal.points.as_ref().unwrap().positions(last);
    let d2 = (corners[0][0] - 0.5).powi(2)
        + (corners[0][1] + 0.5).powi(2)
        + (corners[1][0] + 0.5).powi(2)
        + (corners[1][1] + 1.5).powi(2);
    assert!(d2.sqrt() <= task.planner.tolerance + 1e-12, "corners {corners:?}");
    assert!((d2.sqrt() - r.final_distance).abs() < 1e-12);
    // The path replays under the exact step.
    common::replay_path(&task, &r, None);
}

#[test]
fn the_sampler_descends_on_the_point_cost() {
    let task = pushing_by_corners();
    let goal = cost_of(&task);
    let x = &task.query.start[..3];
    let settings =
        contactplan::sampler::SamplerSettings { samples: 8, iterations: 30, ..task.sampler.clone() };
    let p = contactplan::sampler::SamplerProblem {
        model: &task.model,
        dynamics: &task.dynamics,
        x,
        goal: &goal,
        settings: &settings,
        trajopt: &task.trajopt,
    };
    let run = contactplan::sampler::run(&p, 3, false, None).unwrap();
    let first: Vec<f64> = run.samples.iter().map(|s| s.initial_cost).collect();
    let last: Vec<f64> = run.samples.iter().map(|s| s.cost).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean(&last) < mean(&first), "{first:?} -> {last:?}");
}

/// `--goal-points FILE.json` on `plan`, `sample` and `metric`: the goal is the file's points
/// (the JSON reports them, and the plan's distance is theirs); bad files name the file.
#[test]
fn goal_points_from_a_json_file_on_the_command_line() {
    use assert_cmd::Command;
    let dir = std::env::temp_dir().join(format!("contactplan-goal-points-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("corners.json");
    std::fs::write(
        &file,
        r#"[{"body": "box", "point": [0.5, 0.5], "target": [0.5, -0.5]},
            {"body": "box", "point": [-0.5, -0.5], "target": [-0.5, -1.5], "weight": 1.0}]"#,
    )
    .unwrap();
    let run = |args: &[&str]| Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap();
    let f = file.to_str().unwrap();
    let o = run(&["plan", "--goal-points", f, "--seed", "1", "--no-log", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "reached");
    assert_eq!(v["goal_points"][1]["target"], serde_json::json!([-0.5, -1.5, 0.0]));
    // The same plan as the library's on the same points (seed 1).
    let task = pushing_by_corners();
    let goal = cost_of(&task);
    let r = contactplan::planner::plan(&task.plan_problem(&goal), 1, None, &mut ()).unwrap();
    assert_eq!(v["final_distance"].as_f64().unwrap(), r.final_distance);
    assert_eq!(v["nodes"].as_u64().unwrap() as usize, r.nodes.len());
    let o = run(&["sample", "--goal-points", f, "--samples", "4", "--iterations", "5", "--no-log", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["goal_points"].as_array().unwrap().len(), 2);
    // Not both a pose and points.
    let o = run(&["plan", "--goal-points", f, "--goal", "0,-1,0", "--no-log"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--goal-points"));
    // A malformed file, a robot body.
    std::fs::write(dir.join("bad.json"), "[{\"body\": \"box\"}]").unwrap();
    let o = run(&["plan", "--goal-points", dir.join("bad.json").to_str().unwrap(), "--no-log"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("bad.json") && e.contains("target"), "{e}");
    std::fs::write(dir.join("robot.json"), r#"[{"body": "pusher", "target": [0.0, 0.0]}]"#).unwrap();
    let o = run(&["plan", "--goal-points", dir.join("robot.json").to_str().unwrap(), "--no-log"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("robot.json[0].body") && e.contains("not an object"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
