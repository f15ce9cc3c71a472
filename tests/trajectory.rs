//! Robot-ready trajectories from planned paths: every command replays bit for bit under the
//! exact step, segments split at regrasps, and the JSON and CSV files read back to the same bits.

mod common;

use contactplan::dynamics::Simulator;
use contactplan::planner::{Edge, PlanProblem, PlanStatus, RolloutMode, collapse_regrasps, plan};
use contactplan::task::Task;
use contactplan::trajectory::Trajectory;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan-trajectory-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn planned(task: &Task, seed: u64, rollout: RolloutMode) -> (contactplan::planner::PlanResult, Trajectory) {
    let g = task.goal_cost(&task.query.goal);
    let settings = contactplan::planner::PlannerSettings { rollout, ..task.planner.clone() };
    let r = plan(&PlanProblem { settings: &settings, ..task.plan_problem(&g) }, seed, None, &mut ()).unwrap();
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let t = Trajectory::from_path(&mut sim, &r.nodes, &r.path, 1).unwrap();
    (r, t)
}

#[test]
fn exported_paths_replay_bit_for_bit_and_round_trip_through_json_and_csv() {
    let bimanual =
        Task::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("planners/planar_bimanual.toml")).unwrap();
    for (task, seed) in [(common::pushing(), 0), (common::hand(), 2), (bimanual, 1)] {
        let (r, t) = planned(&task, seed, RolloutMode::Exact);
        assert_eq!(r.status, PlanStatus::Reached, "{}", task.model.name);
        t.validate(&task.model).unwrap();
        let mut sim = Simulator::new(&task.model, task.dynamics.clone());
        assert_eq!(t.replay_error(&mut sim), 0.0, "{}: bit for bit", task.model.name);
        // The states are the tree's (exact rollouts), regrasps collapsed as `plan` reports them;
        // a regrasp the planner checked is its transition motion (states and commands as the
        // tree keeps them), one it did not (planar bimanual) a teleport.
        let name = &task.model.name;
        let reported = collapse_regrasps(&r.nodes, &r.path, task.model.n_u_obj);
        let (mut k, mut regrasps) = (0, 0);
        for &i in &reported {
            match &r.nodes[i].edge {
                Edge::Root => assert_eq!(k, 0),
                Edge::Command(u) => {
                    k += 1;
                    assert_eq!(t.steps[k].u.as_ref(), Some(u), "{name} step {k}");
                    assert!(!t.steps[k].transition && !t.steps[k].regrasp);
                }
                Edge::Regrasp => {
                    regrasps += 1;
                    let motion = &r.nodes[i].motion;
                    if motion.is_empty() {
                        k += 1;
                        assert!(t.steps[k].regrasp && t.steps[k].u.is_none(), "{name} step {k}");
                    }
                    for (q, u) in motion {
                        k += 1;
                        let s = &t.steps[k];
                        assert!(s.transition && !s.regrasp, "{name} step {k}");
                        assert_eq!((&s.q, s.u.as_ref()), (q, Some(u)), "{name} step {k}");
                        assert_eq!(s.segment, regrasps);
                    }
                }
            }
            assert_eq!(t.steps[k].q, r.nodes[i].q, "{name} step {k}");
            assert_eq!(t.steps[k].t, k as f64 * task.dynamics.h);
            assert_eq!(t.steps[k].segment, regrasps);
        }
        assert_eq!(k + 1, t.steps.len(), "{name}");
        let checked = task.planner.check_transitions;
        assert_eq!(t.has_teleports(), !checked, "{name}: teleports exactly where unchecked");
        assert!(regrasps >= 1, "{}: the test wants a path with a regrasp", task.model.name);
        for ext in ["json", "csv"] {
            let file = scratch(&format!("{}.{ext}", task.model.name));
            t.write(&file).unwrap();
            let back = Trajectory::read(&file).unwrap();
            assert_eq!(back, t, "{} {ext}", task.model.name);
        }
        // The JSON has the documented shape: u absent on the first and the regrasp steps.
        let v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(scratch(&format!("{}.json", task.model.name))).unwrap(),
        )
        .unwrap();
        assert_eq!(v["task"], task.model.name.as_str());
        assert_eq!(v["h"], task.dynamics.h);
        let steps = v["steps"].as_array().unwrap();
        assert!(steps[0].get("u").is_none());
        for s in steps {
            assert_eq!(s.get("u").is_none(), s["regrasp"].as_bool().unwrap() || s == &steps[0]);
            for key in ["t", "q", "segment", "regrasp", "transition"] {
                assert!(s.get(key).is_some(), "{key}");
            }
        }
    }
}

#[test]
fn a_path_of_smoothed_rollouts_is_exported_with_exact_steps() {
    let task = common::pushing();
    let (r, t) = planned(&task, 0, RolloutMode::Smoothed);
    assert!(r.path.len() > 2);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    assert_eq!(t.replay_error(&mut sim), 0.0);
    t.validate(&task.model).unwrap();
    // The tree's states are smoothed-step results: the exported ones differ from them.
    let reported = collapse_regrasps(&r.nodes, &r.path, task.model.n_u_obj);
    let differs = t.steps.iter().zip(&reported).any(|(s, &i)| s.q != r.nodes[i].q);
    assert!(differs, "smoothed and exact steps agree to the bit: the test proves nothing");
}

#[test]
fn replay_error_and_validate_catch_edited_trajectories() {
    let task = common::pushing();
    let (_, t) = planned(&task, 0, RolloutMode::Exact);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let k = t.steps.iter().position(|s| s.u.is_some()).unwrap();
    let mut moved = t.clone();
    moved.steps[k].q[0] += 1e-9;
    assert!(moved.replay_error(&mut sim) >= 1e-9 * 0.99);
    // The raw export has regrasp steps (the default export's are transition motions).
    let mut teleport = t.with_teleports(&mut sim).unwrap();
    let g = teleport.steps.iter().position(|s| s.regrasp).unwrap();
    teleport.steps[g].q[0] += 0.1;
    assert_eq!(teleport.replay_error(&mut sim), f64::INFINITY, "a regrasp that moves the object");
    type Edit = Box<dyn Fn(&mut Trajectory)>;
    let cases: Vec<(Edit, &str)> = vec![
        (Box::new(|t| t.steps[1].t = 0.5), "steps[1].t"),
        (Box::new(|t| t.steps[1].segment = 7), "steps[1].segment"),
        (Box::new(|t| t.steps[0].u = Some(vec![0.0, 0.0])), "steps[0].u"),
        (Box::new(|t| t.steps[2].q.pop().map(|_| ()).unwrap_or(())), "steps[2].q"),
        (Box::new(|t| t.steps[2].q[1] = f64::NAN), "steps[2].q"),
        (Box::new(|t| t.coordinates[0] = "x".into()), "coordinates"),
        (Box::new(|t| t.h = 0.0), "h = 0"),
    ];
    for (edit, expect) in cases {
        let mut bad = t.clone();
        edit(&mut bad);
        let e = bad.validate(&task.model).unwrap_err();
        assert!(e.contains(expect), "`{expect}` missing from: {e}");
    }
}

#[test]
fn malformed_csv_is_an_error_naming_the_line_and_column() {
    let task = common::pushing();
    let (_, t) = planned(&task, 0, RolloutMode::Exact);
    let good = t.to_csv();
    let lines: Vec<&str> = good.lines().collect();
    let with_line = |k: usize, line: &str| {
        let mut l = lines.clone();
        l[k] = line;
        l.join("\n")
    };
    let third: Vec<&str> = lines[2].split(',').collect();
    let cell = |c: usize, v: &str| {
        let mut row = third.clone();
        row[c] = v;
        with_line(2, &row.join(","))
    };
    for (text, expect) in [
        (String::new(), "empty"),
        (with_line(0, "t,segment"), "line 1"),
        (with_line(1, "t,segment,regrasp"), "line 2"),
        (with_line(1, &lines[1].replace("q_box_x", "box_x")), "q_<name> or u_<name>"),
        (cell(4, "abc"), "line 3, column q_box_x"),
        (cell(2, "yes"), "line 3, column regrasp"),
        (cell(1, "-1"), "column segment"),
        (with_line(2, "0,0"), "line 3: 2 cells"),
    ] {
        let e = Trajectory::from_csv(&text).unwrap_err();
        assert!(e.contains(expect), "`{expect}` missing from: {e}");
    }
}

#[test]
fn plan_writes_the_trajectory_it_reports() {
    let file = scratch("cli.json");
    let out = assert_cmd::Command::cargo_bin("contactplan")
        .unwrap()
        .args(["plan", "--no-log", "--json", "--trajectory"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["trajectory"], file.display().to_string());
    let t = Trajectory::read(&file).unwrap();
    let task = common::pushing();
    t.validate(&task.model).unwrap();
    let q: Vec<Vec<f64>> = v["path"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect();
    // The trajectory is the reported path with each regrasp's transition motion before it (the
    // motion's last state is the regrasp node's).
    let ours: Vec<Vec<f64>> = (0..t.steps.len())
        .filter(|&k| !t.steps[k].transition || t.steps.get(k + 1).is_none_or(|n| !n.transition))
        .map(|k| t.steps[k].q.clone())
        .collect();
    assert_eq!(ours, q, "the trajectory is the reported path");
    assert!(t.steps.iter().any(|s| s.transition) && !t.has_teleports());
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    assert_eq!(t.replay_error(&mut sim), 0.0);
}

#[test]
fn incremental_rollouts_are_planned_exported_and_replayed_with_their_sub_steps() {
    let task = common::pushing();
    let g = task.goal_cost(&task.query.goal);
    let settings = contactplan::planner::PlannerSettings { increments: 3, ..task.planner.clone() };
    let r = plan(&PlanProblem { settings: &settings, ..task.plan_problem(&g) }, 0, None, &mut ()).unwrap();
    assert_eq!(r.status, PlanStatus::Reached);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let t = Trajectory::from_path(&mut sim, &r.nodes, &r.path, 3).unwrap();
    assert_eq!(t.increments, 3);
    // Bit for bit with its sub-steps, the tree's end state; not with one step per command.
    assert_eq!(t.replay_error(&mut sim), 0.0);
    assert_eq!(t.steps.last().unwrap().q, r.nodes[r.best].q);
    let single = Trajectory { increments: 1, ..t.clone() };
    assert!(single.replay_error(&mut sim) > 1e-9, "one step per command replays it: the test proves nothing");
    // The files keep it (and a trajectory of one step per command writes none).
    for ext in ["json", "csv"] {
        let file = scratch(&format!("increments.{ext}"));
        t.write(&file).unwrap();
        assert_eq!(Trajectory::read(&file).unwrap(), t, "{ext}");
    }
    assert!(
        std::fs::read_to_string(scratch("increments.csv"))
            .unwrap()
            .lines()
            .next()
            .unwrap()
            .ends_with(", increments 3")
    );
    let (_, plain) = planned(&task, 0, RolloutMode::Exact);
    assert!(!serde_json::to_string(&plain).unwrap().contains("increments"));
    // The raw export replays too; the refinement refuses it by name (exit code 2).
    let raw = t.with_teleports(&mut sim).unwrap();
    assert_eq!(raw.replay_error(&mut sim), 0.0);
    let file = scratch("increments-raw.json");
    raw.write(&file).unwrap();
    let o =
        assert_cmd::Command::cargo_bin("contactplan").unwrap().args(["refine"]).arg(&file).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("increments = 3"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The library's refinement returns it as it is.
    let (same, report) =
        contactplan::trajectory::refine::refine(&mut sim, &raw, &task.refine_problem(&g), &task.refine);
    assert_eq!(same, raw);
    assert_eq!((report.status, report.passes), (contactplan::trajectory::refine::RefineStatus::Unchanged, 0));
    // 0 is bad input, named.
    let bad = contactplan::planner::PlannerSettings { increments: 0, ..task.planner.clone() };
    assert!(bad.validate().unwrap_err().to_string().contains("planner.increments"));
}
