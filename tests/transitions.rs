//! Executable trajectories: every regrasp of an exported trajectory becomes a transition motion
//! (lift off, collision-free move, close) with the object still, every step an exact step within
//! the command cap, the whole replaying bit for bit; `--teleports` keeps the raw export; the
//! planner adds only regrasps that have such a motion.

mod common;

use contactplan::dynamics::Simulator;
use contactplan::planner::{PlanFailure, PlanProblem, PlanResult, PlanStatus, plan};
use contactplan::task::Task;
use contactplan::trajectory::{Trajectory, TransitionSettings};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan-transitions-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Plans `task` with `seed` (regrasps checked for a transition, as `plan` does) and exports the
/// path: the executable trajectory (the planner's transition motions) and the raw one (teleports).
fn planned(task: &Task, seed: u64) -> (PlanResult, Trajectory, Trajectory) {
    let g = task.goal_cost(&task.query.goal);
    let r = plan(&task.plan_problem(&g), seed, None, &mut ()).unwrap();
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let exec = Trajectory::from_path(&mut sim, &r.nodes, &r.path, 1).unwrap();
    let raw = exec.with_teleports(&mut sim).unwrap();
    (r, exec, raw)
}

/// Checks the executable trajectory `exec` made from the raw `raw`: `teleports` teleports left,
/// one transition motion per other regrasp, the object still until each closing, commands
/// within the cap, no state of a motion penetrating beyond the planner's start tolerance,
/// bit-for-bit replay.
fn check_executable(task: &Task, raw: &Trajectory, exec: &Trajectory, teleports: usize) {
    let name = &task.model.name;
    let no = task.model.n_u_obj;
    let s = TransitionSettings::of_task(task);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    exec.validate(&task.model).unwrap();
    assert_eq!(exec.replay_error(&mut sim), 0.0, "{name}: bit for bit");
    let left = exec.steps.iter().filter(|st| st.regrasp).count();
    assert_eq!(left, teleports, "{name}: teleports left");
    assert_eq!(exec.has_teleports(), teleports > 0);
    let commands = exec.steps.iter().skip(1).filter(|st| st.u.is_some()).count();
    assert_eq!(commands + teleports + 1, exec.steps.len(), "{name}: a step without a command");
    let regrasps = raw.steps.iter().filter(|st| st.regrasp).count();
    let motions =
        (1..exec.steps.len()).filter(|&k| exec.steps[k].transition && !exec.steps[k - 1].transition).count();
    assert!(regrasps >= 1, "{name}: the test wants a path with a regrasp");
    assert_eq!(motions + teleports, regrasps, "{name}: one transition motion per regrasp");
    assert_eq!(exec.steps.last().unwrap().segment, raw.steps.last().unwrap().segment, "{name}");
    for k in 1..exec.steps.len() {
        let (a, b) = (&exec.steps[k - 1], &exec.steps[k]);
        if !b.transition {
            continue;
        }
        // The closing: the motion's last `closing_steps` steps.
        let left = exec.steps[k..].iter().take_while(|st| st.transition).count();
        let closing = left <= s.closing_steps;
        if !closing {
            let moved = common::max_diff(&a.q[..no], &b.q[..no]);
            assert!(moved <= 1e-9, "{name} step {k}: the object moved by {moved} during a transition");
        }
        let u = b.u.as_ref().unwrap();
        let far = common::max_diff(u, &a.q[no..]);
        assert!(far <= s.u_max * (1.0 + 1e-12), "{name} step {k}: |u - q_a| = {far} > {}", s.u_max);
        let phi = common::min_phi(&task.model, &b.q);
        assert!(phi >= -s.penetration - 1e-9, "{name} step {k}: penetrates by {}", -phi);
    }
}

#[test]
fn exported_regrasps_are_the_planners_transition_motions_and_replay_the_tree_bit_for_bit() {
    for (task, seed) in [(common::pushing(), 0), (common::hand(), 2)] {
        let name = task.model.name.clone();
        let (r, exec, raw) = planned(&task, seed);
        assert_eq!(r.status, PlanStatus::Reached, "{name}");
        // No teleport: every regrasp is the motion the planner checked, and the trajectory ends
        // in the tree's best state, bit for bit (the closing steps' nudges are the tree's too).
        check_executable(&task, &raw, &exec, 0);
        assert_eq!(exec.steps.last().unwrap().q, r.nodes[r.best].q, "{name}: the tree's end state");
        let mut sim = Simulator::new(&task.model, task.dynamics.clone());
        let s = TransitionSettings::of_task(&task);
        // The export of an executable trajectory is itself: no motion to insert, the planner's
        // counted by the trajectory.
        let (again, counts) =
            exec.with_transitions(&mut sim, &s, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        assert_eq!(again, exec, "{name}");
        assert_eq!((counts.inserted, counts.teleports, counts.steps), (0, 0, 0), "{name}");
        let regrasps = raw.steps.iter().filter(|st| st.regrasp).count();
        let transition_steps = exec.steps.iter().filter(|st| st.transition).count();
        assert_eq!(exec.transition_motions(), (regrasps, transition_steps), "{name}");
        // From the raw export, motions are made again from the re-simulated states; those that
        // cannot be made are counted as teleports, the same for the same seed.
        let (remade, counts) =
            raw.with_transitions(&mut sim, &s, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        check_executable(&task, &raw, &remade, counts.teleports);
        let (twice, _) = raw.with_transitions(&mut sim, &s, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        assert_eq!(twice, remade);
        // And back: teleports at the motions, the contact commands unchanged.
        let back = exec.with_teleports(&mut sim).unwrap();
        back.validate(&task.model).unwrap();
        assert_eq!(back.replay_error(&mut sim), 0.0);
        assert_eq!(back, raw);
        assert_eq!(back.segment_commands(), exec.with_teleports(&mut sim).unwrap().segment_commands());
    }
}

#[test]
fn a_regrasp_without_a_transition_is_kept_as_a_teleport_and_counted() {
    let task = common::pushing();
    let (_, _, raw) = planned(&task, 0);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    // A command cap with which no lift-off gets clear within its steps.
    let s = TransitionSettings { u_max: 1e-9, ..TransitionSettings::of_task(&task) };
    let (t, counts) = raw.with_transitions(&mut sim, &s, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let regrasps = raw.steps.iter().filter(|st| st.regrasp).count();
    assert_eq!((counts.inserted, counts.teleports, counts.steps), (0, regrasps, 0));
    assert_eq!(t, raw, "the raw export re-simulated is itself");
}

#[test]
fn the_planner_adds_only_regrasps_with_a_transition_deterministically() {
    let task = common::hand();
    let g = task.goal_cost(&task.query.goal);
    let settings = contactplan::planner::PlannerSettings { max_nodes: 300, ..task.planner.clone() };
    let p = PlanProblem { settings: &settings, ..task.plan_problem(&g) };
    let a = plan(&p, 3, None, &mut ()).unwrap();
    let b = plan(&p, 3, None, &mut ()).unwrap();
    assert_eq!(a.nodes.len(), b.nodes.len());
    assert!(a.nodes.iter().zip(&b.nodes).all(|(x, y)| x.q == y.q), "the same tree for the same seed");
    assert!(a.regrasps > 0);
    // A cap with which no lift-off gets clear: every regrasp the sampler finds is refused and
    // counted.
    let impossible = TransitionSettings { u_max: 1e-9, ..TransitionSettings::of_task(&task) };
    let none = plan(&PlanProblem { transition: Some(impossible), ..p }, 3, None, &mut ()).unwrap();
    assert_eq!(none.regrasps, 0);
    assert!(none.failures.count(PlanFailure::Transition) > 0);
    assert!(none.nodes.iter().all(|n| !matches!(n.edge, contactplan::planner::Edge::Regrasp)));
    // Unchecked: no transition failure is counted.
    let unchecked = plan(&PlanProblem { transition: None, ..p }, 3, None, &mut ()).unwrap();
    assert_eq!(unchecked.failures.transition, 0);
    assert!(unchecked.regrasps > 0);
}

fn run(args: &[&str]) -> std::process::Output {
    assert_cmd::Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap()
}

#[test]
fn plan_exports_transitions_by_default_and_teleports_with_the_flag() {
    let task = common::pushing();
    let exec_file = scratch("exec.json").display().to_string();
    let raw_file = scratch("raw.csv").display().to_string();
    let o = run(&["plan", "--seed", "0", "--no-log", "-q", "--json", "--trajectory", &exec_file]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let exec = Trajectory::read(std::path::Path::new(&exec_file)).unwrap();
    let o =
        run(&["plan", "--seed", "0", "--no-log", "-q", "--json", "--trajectory", &raw_file, "--teleports"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let w: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let raw = Trajectory::read(std::path::Path::new(&raw_file)).unwrap();
    // --teleports: the raw export of the library's path for the same seed, bit for bit, and the
    // default the planner's motions.
    let (_, library, library_raw) = planned(&task, 0);
    assert_eq!(raw, library_raw);
    assert_eq!(exec, library);
    assert!(w["transitions"].is_null());
    let inserted = v["transitions"]["inserted"].as_u64().unwrap() as usize;
    assert_eq!(inserted, raw.steps.iter().filter(|s| s.regrasp).count());
    assert_eq!(v["transitions"]["teleports"], 0);
    assert_eq!(
        v["transitions"]["steps"].as_u64().unwrap() as usize,
        exec.steps.iter().filter(|s| s.transition).count()
    );
    check_executable(&task, &raw, &exec, 0);
    // Text: the trajectory line says what became of the regrasps.
    let o = run(&["plan", "--seed", "0", "--no-log", "-q", "--trajectory", &exec_file]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains(&format!("{inserted} transition motion")), "{text}");
    assert!(text.contains("without a transition"), "the failures line counts them: {text}");
    // refine --trajectory: transitions by default (its input has them: refined as teleports).
    let refined = scratch("refined.json").display().to_string();
    let o = run(&["refine", &exec_file, "--json", "-q", "--trajectory", &refined]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let t = Trajectory::read(std::path::Path::new(&refined)).unwrap();
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    assert_eq!(t.replay_error(&mut sim), 0.0);
    assert!(r["transitions"]["inserted"].is_u64(), "{r}");
    assert_eq!(
        t.has_teleports(),
        r["transitions"]["teleports"].as_u64().unwrap() > 0,
        "teleports left exactly when counted"
    );
    let o = run(&["refine", &exec_file, "--json", "-q", "--trajectory", &refined, "--teleports"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(r["transitions"].is_null());
    let t = Trajectory::read(std::path::Path::new(&refined)).unwrap();
    assert!(t.steps.iter().all(|s| !s.transition || s.u.is_some()));
    assert!(t.has_teleports() || t.steps.iter().all(|s| !s.regrasp), "raw: regrasps are teleports");
}

#[test]
fn execute_runs_an_executable_trajectory() {
    let file = scratch("execute.json").display().to_string();
    let o = run(&["plan", "--seed", "0", "--no-log", "-q", "--trajectory", &file]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&["execute", &file, "--json", "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["status"], "completed", "{r}");
    let t = Trajectory::read(std::path::Path::new(&file)).unwrap();
    assert_eq!(r["steps"].as_u64().unwrap() as usize, t.steps.len() - 1);
}
