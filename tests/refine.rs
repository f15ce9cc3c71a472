//! Trajectory refinement: the refined trajectory replays bit for bit under the exact step, ends
//! no farther from the goal than the planned path, keeps regrasps admissible, reports what it
//! did consistently, and shortens planar-hand paths.

mod common;

use contactplan::dynamics::Simulator;
use contactplan::planner::{PlanStatus, plan};
use contactplan::task::Task;
use contactplan::trajectory::Trajectory;
use contactplan::trajectory::refine::{
    RefineSettings, RefineStatus, refine, refine_interruptible, smoothness,
};

fn planned(task: &Task, seed: u64) -> Trajectory {
    let g = task.goal_cost(&task.query.goal);
    let r = plan(&task.plan_problem(&g), seed, None, &mut ()).unwrap();
    assert_eq!(r.status, PlanStatus::Reached);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    // The raw export (teleports), which the refinement splits into contact segments.
    Trajectory::from_path(&mut sim, &r.nodes, &r.path, 1).unwrap().with_teleports(&mut sim).unwrap()
}

fn refined(task: &Task, t: &Trajectory) -> (Trajectory, contactplan::trajectory::refine::RefineReport) {
    let g = task.goal_cost(&task.query.goal);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    refine(&mut sim, t, &task.refine_problem(&g), &task.refine)
}

#[test]
fn refined_trajectories_replay_exactly_end_no_farther_and_report_what_they_did() {
    let (mut shorter, mut target) = (0, 0);
    // Planar-hand seeds that reach the goal at its 3000 nodes (0 and 1 do not since regrasp nodes
    // are where their transition motions end, 2026-12-22).
    for (task, seeds) in [(common::pushing(), vec![0, 1, 2]), (common::hand(), vec![3, 5, 6])] {
        for seed in seeds {
            let t = planned(&task, seed);
            let (r, report) = refined(&task, &t);
            let name = format!("{} seed {seed}", task.model.name);
            r.validate(&task.model).unwrap_or_else(|e| panic!("{name}: {e}"));
            let mut sim = Simulator::new(&task.model, task.dynamics.clone());
            assert_eq!(r.replay_error(&mut sim), 0.0, "{name}: bit for bit");
            let g = task.goal_cost(&task.query.goal);
            let last = |t: &Trajectory| g.distance(&t.steps.last().unwrap().q);
            assert!(last(&r) <= last(&t), "{name}: {} > {}", last(&r), last(&t));
            assert!(last(&r) <= task.planner.tolerance, "{name}: still reaches the goal");
            // The report is the trajectories' own numbers.
            let count = |t: &Trajectory| t.steps.iter().filter(|s| s.u.is_some()).count();
            assert_eq!((report.steps_before, report.steps_after), (count(&t), count(&r)), "{name}");
            assert_eq!(report.final_distance_before, last(&t));
            assert_eq!(report.final_distance_after, last(&r));
            // Smoothness counts the commands in contact (transition motions are reported apart).
            let total = |t: &Trajectory| {
                let mut per: Vec<Vec<Vec<f64>>> = Vec::new();
                for s in &t.steps {
                    per.resize(per.len().max(s.segment + 1), Vec::new());
                    if let (Some(u), false) = (&s.u, s.transition) {
                        per[s.segment].push(u.clone());
                    }
                }
                per.iter().map(|c| smoothness(c)).sum::<f64>()
            };
            assert!((report.smoothness_before - total(&t)).abs() < 1e-12, "{name}");
            assert!((report.smoothness_after - total(&r)).abs() < 1e-12, "{name}");
            let segments_after = r.steps.last().unwrap().segment + 1;
            assert_eq!(report.segments.len(), segments_after, "{name}");
            let original = t.steps.last().unwrap().segment + 1;
            // Each refined segment replaces a run of original ones, in order, covering them all.
            let spans: Vec<[usize; 2]> = report.segments.iter().filter_map(|s| s.original_segments).collect();
            assert_eq!(spans.first().map(|s| s[0]), Some(0), "{name}");
            assert_eq!(spans.last().map(|s| s[1]), Some(original - 1), "{name}");
            for w in spans.windows(2) {
                assert_eq!(w[1][0], w[0][1] + 1, "{name}: {spans:?}");
            }
            let steps_before: usize = report.segments.iter().map(|s| s.steps_before).sum();
            assert_eq!(steps_before, report.steps_before, "{name}");
            // The regrasps kept are original regrasp configurations, in order (the object where
            // the refined motion left it); every regrasp state admissible.
            let regrasps = |t: &Trajectory| {
                t.steps
                    .iter()
                    .filter(|s| s.regrasp)
                    .map(|s| s.q[task.model.n_u_obj..].to_vec())
                    .collect::<Vec<_>>()
            };
            let (kept, all) = (regrasps(&r), regrasps(&t));
            let mut it = all.iter();
            assert!(kept.iter().all(|q| it.any(|o| o == q)), "{name}: regrasps out of order or new");
            for s in r.steps.iter().filter(|s| s.regrasp) {
                assert!(
                    common::min_phi(&task.model, &s.q) >= -task.planner.start_penetration - 1e-12,
                    "{name}"
                );
            }
            // No idle tail: the last command step of every segment but the final one moves
            // the object (the robot wandering off before the next regrasp is cut).
            let no = task.model.n_u_obj;
            for k in 1..r.steps.len() {
                let (a, b) = (&r.steps[k - 1], &r.steps[k]);
                if b.regrasp && a.u.is_some() {
                    let prev = &r.steps[k - 2];
                    let moved = a.q[..no].iter().zip(&prev.q[..no]).any(|(x, y)| (x - y).abs() > 1e-12);
                    assert!(moved, "{name}: idle step {} before a regrasp", k - 1);
                }
            }
            // Every command within the refinement's cap of the robot's position at its step.
            let cap = task.refine_problem(&g).u_max;
            for k in 1..r.steps.len() {
                if let Some(u) = &r.steps[k].u {
                    for (x, qa) in u.iter().zip(&r.steps[k - 1].q[no..]) {
                        assert!(
                            (x - qa).abs() <= cap * (1.0 + 1e-12),
                            "{name}: step {k} beyond the cap {cap}"
                        );
                    }
                }
            }
            assert!(report.passes >= 1 && report.passes <= task.refine.passes, "{name}");
            if report.status == RefineStatus::Refined && report.steps_after < report.steps_before {
                shorter += 1;
            }
            let fewer = report.steps_after as f64 <= 0.7 * report.steps_before as f64;
            if report.status == RefineStatus::Refined
                && (fewer || 2.0 * report.smoothness_after <= report.smoothness_before)
            {
                target += 1;
            }
        }
    }
    assert!(
        shorter >= 4,
        "the paths get shorter (measured 2026-12-22: pushing 26 -> 26, 31 -> 26, 28 -> 27, hand 56 -> 28, 57 -> 31, 42 -> 32); {shorter} of 6 did"
    );
    // The line on every path (pushing gets smoother, 69-98%; the hand 24-50% fewer steps,
    // 2x smoother where fewer than 30%).
    assert_eq!(target, 6, "30% fewer steps or 2x smoother on every path; {target} of 6");
}

#[test]
fn the_refinement_does_not_depend_on_the_thread_count() {
    // Candidates and gradients run in parallel; the first kept candidate in a fixed order wins.
    let task = common::hand();
    let t = planned(&task, 3);
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| refined(&task, &t))
    };
    let ((a, ra), (b, rb)) = (on(1), on(3));
    assert_eq!(a, b);
    assert_eq!(
        (ra.steps_after, ra.smoothness_after, ra.passes),
        (rb.steps_after, rb.smoothness_after, rb.passes)
    );
    let iterations = |r: &contactplan::trajectory::refine::RefineReport| {
        r.segments.iter().map(|s| s.iterations).collect::<Vec<_>>()
    };
    assert_eq!(iterations(&ra), iterations(&rb));
}

/// A refinement whose interrupt flag is already set stops before its first segment: the
/// original, unchanged, with the status `interrupted` and no pass kept.
#[test]
fn an_interrupted_refinement_returns_the_original_when_no_pass_completed() {
    let task = common::hand();
    let t = planned(&task, 3);
    let g = task.goal_cost(&task.query.goal);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let flag = std::sync::atomic::AtomicBool::new(true);
    let (r, report) = refine_interruptible(&mut sim, &t, &task.refine_problem(&g), &task.refine, &flag);
    assert_eq!(report.status, RefineStatus::Interrupted);
    assert_eq!((report.passes, report.attempts), (0, 0));
    assert_eq!(r.steps, t.steps);
    assert_eq!(
        (report.steps_before, report.steps_after),
        (report.steps_after, t.steps.iter().filter(|s| s.u.is_some()).count())
    );
    assert_eq!(report.final_distance_after, report.final_distance_before);
    assert_eq!(r.replay_error(&mut sim), 0.0);
}

#[test]
fn refinement_settings_are_validated_by_name() {
    for (s, field) in [
        (RefineSettings { iterations: 0, ..Default::default() }, "refine.iterations"),
        (RefineSettings { goal_weight: 0.0, ..Default::default() }, "refine.goal_weight"),
        (RefineSettings { smoothness_weight: f64::NAN, ..Default::default() }, "refine.smoothness_weight"),
        (RefineSettings { kappa: Some(-1.0), ..Default::default() }, "refine.kappa"),
        (RefineSettings { shorten: vec![0.5, 1.0], ..Default::default() }, "refine.shorten"),
        (RefineSettings { segment_tolerance: Some(0.0), ..Default::default() }, "refine.segment_tolerance"),
        (RefineSettings { merge: 0, ..Default::default() }, "refine.merge"),
        (RefineSettings { stall_steps: 0, ..Default::default() }, "refine.stall_steps"),
        (RefineSettings { clearance: f64::INFINITY, ..Default::default() }, "refine.clearance"),
        (RefineSettings { passes: 0, ..Default::default() }, "refine.passes"),
        (RefineSettings { variants: 0, ..Default::default() }, "refine.variants"),
        (RefineSettings { max_speed: Some(f64::NAN), ..Default::default() }, "refine.max_speed"),
        (RefineSettings { max_speed: Some(0.0), ..Default::default() }, "refine.max_speed"),
    ] {
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
    RefineSettings::default().validate().unwrap();
    // In a task file, unknown keys and bad values name the section.
    let text = common::pushing().source.clone() + "\n[refine]\niterations = 0\n";
    let e = Task::parse(&text, "t.toml").unwrap_err().to_string();
    assert!(e.contains("refine.iterations"), "{e}");
    let text = common::pushing().source.clone() + "\n[refine]\nsteps = 3\n";
    let e = Task::parse(&text, "t.toml").unwrap_err().to_string();
    assert!(e.contains("steps"), "{e}");
}

/// Runs the binary with `args`.
fn contactplan(args: &[&str]) -> std::process::Output {
    assert_cmd::Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap()
}

/// Runs the binary with `args` and checks that it succeeded.
fn contactplan_ok(args: &[&str]) -> std::process::Output {
    let o = contactplan(args);
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    o
}

fn path(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

/// The message count of each channel of a log that `inspect` finds valid.
fn message_counts(log: &std::path::Path) -> std::collections::BTreeMap<String, usize> {
    let o = contactplan(&["inspect", path(log), "--json"]);
    let i: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(i["valid"], true, "{i}");
    let channels = i["channels"].as_array().unwrap().iter();
    channels
        .map(|c| (c["topic"].as_str().unwrap().to_string(), c["message_count"].as_u64().unwrap() as usize))
        .collect()
}

#[test]
fn the_refine_command_reads_a_planned_trajectory_and_writes_the_refined_one() {
    let dir = std::env::temp_dir().join(format!("contactplan-refine-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (planned_file, out) = (dir.join("planned.csv"), dir.join("refined.json"));
    // The raw export (regrasps as teleports): what `plan --refine` refines.
    contactplan_ok(&common::raw_hand_plan(path(&planned_file)));
    // The built-in task comes from the trajectory's task name.
    let o = contactplan_ok(&["refine", path(&planned_file), "--json", "--trajectory", path(&out)]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r = Trajectory::read(&out).unwrap();
    let task = common::hand();
    // The file's commands: the refined ones and the transition motions that replace its regrasps.
    let transition_steps = v["transitions"]["steps"].as_u64().unwrap() as usize;
    assert_eq!(
        v["steps_after"].as_u64().unwrap() as usize + transition_steps,
        r.steps.iter().filter(|s| s.u.is_some()).count()
    );
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    assert_eq!(r.replay_error(&mut sim), 0.0);
    // --plot draws the before/after figure; --no-log is accepted (the default made explicit).
    let png = dir.join("refine.png");
    let o = contactplan_ok(&["refine", path(&planned_file), "--plot", path(&png), "--no-log"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("refined: "), "{text}");
    // ... but not together with --log (bad input, exit code 2, nothing written).
    let log = dir.join("refine.mcap");
    let o = contactplan(&["refine", path(&planned_file), "--log", path(&log), "--no-log"]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--no-log"));
    assert!(!log.exists());
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "{} bytes", bytes.len());
    // plan --refine gives the same refinement of the same path.
    let o =
        contactplan(&["plan", "planar_hand", "--seed", common::HAND_SEED, "--no-log", "--refine", "--json"]);
    let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["steps_before", "steps_after", "final_distance_after", "smoothness_after"] {
        assert_eq!(p["refine"][key], v[key], "{key}");
    }
    // A trajectory of another task is refused by name.
    let o = contactplan(&["refine", path(&planned_file), "--task", "planar_pushing"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("planned.csv") && err.contains("coordinates"), "{err}");
}

#[test]
fn plan_refine_replays_the_refined_trajectory_in_the_log_after_the_path() {
    let dir = std::env::temp_dir().join(format!("contactplan-refine-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (log, traj) = (dir.join("plan.mcap"), dir.join("refined.json"));
    let o = contactplan_ok(&[
        "plan",
        "planar_hand",
        "--seed",
        common::HAND_SEED,
        "--refine",
        "--json",
        "--log",
        path(&log),
        "--trajectory",
        path(&traj),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let refined = Trajectory::read(&traj).unwrap();
    // The start scene, the path replay (the reported path, each regrasp's transition motion step
    // by step), then the refined states.
    let replayed: usize = v["path"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["transition_steps"].as_u64().unwrap_or(1).max(1) as usize)
        .sum();
    assert_eq!(message_counts(&log)["/scene"], 1 + replayed + refined.steps.len());
    // `refine --log` on the planned trajectory: the planned then the refined states, on a
    // finished log.
    let planned = dir.join("planned.json");
    contactplan_ok(&common::raw_hand_plan(path(&planned)));
    let (log2, out2) = (dir.join("refine.mcap"), dir.join("refined2.json"));
    contactplan_ok(&["refine", path(&planned), "--log", path(&log2), "--trajectory", path(&out2), "-q"]);
    let count = message_counts(&log2);
    let (before, after) = (Trajectory::read(&planned).unwrap(), Trajectory::read(&out2).unwrap());
    assert_eq!(count["/scene"], before.steps.len() + after.steps.len());
    assert_eq!(count["/tree"], 2, "one line per trajectory");
    assert_eq!(after, refined, "the same refinement as plan --refine");
}

#[test]
fn a_stalled_segment_gets_a_sampler_regrasp_reached_by_a_collision_free_transition() {
    // Constructed: the pusher beside the box's left face, one step towards it; the goal is the
    // box 1 m down (the task's goal). One step from the left cannot move the box down: the
    // segment's optimization stalls far from the goal.
    let task = common::pushing();
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let q0 = vec![0.0, 0.0, 0.0, -0.7, 0.0];
    let q1 = sim.step(&q0, &[-0.65, 0.0], &contactplan::dynamics::StepRequest::exact()).unwrap().q_next;
    let step = |t: f64, q: Vec<f64>, u: Option<Vec<f64>>| contactplan::trajectory::TrajectoryStep {
        t,
        q,
        u,
        segment: 0,
        regrasp: false,
        transition: false,
    };
    let t = Trajectory {
        task: task.model.name.clone(),
        h: task.dynamics.h,
        coordinates: task.model.coordinate_names(),
        commands: vec!["pusher_x".into(), "pusher_y".into()],
        increments: 1,
        steps: vec![step(0.0, q0, None), step(task.dynamics.h, q1, Some(vec![-0.65, 0.0]))],
    };
    t.validate(&task.model).unwrap();
    let (r, report) = refined(&task, &t);
    r.validate(&task.model).unwrap();
    let stalled: Vec<_> = report.segments.iter().filter(|s| s.stall_regrasp).collect();
    assert!(!stalled.is_empty(), "{report:?}");
    assert!(stalled[0].transition_steps > 0);
    assert!(report.final_distance_after < report.final_distance_before, "{report:?}");
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    assert_eq!(r.replay_error(&mut sim), 0.0, "bit for bit, transitions included");
    // The transition: the object still until the closing step, the pusher clear of the box.
    let no = task.model.n_u_obj;
    let moves: Vec<usize> = (0..r.steps.len()).filter(|&k| r.steps[k].transition).collect();
    assert_eq!(moves.len(), stalled.iter().map(|s| s.transition_steps).sum::<usize>());
    let mut adm = contactplan::sampler::Admissible::new(&task.model, task.model.robot_limits(), 0.0);
    for w in moves.windows(2).filter(|w| w[1] == w[0] + 1) {
        let (a, b) = (&r.steps[w[0]].q, &r.steps[w[1]].q);
        assert_eq!(a[..no], b[..no], "the object moves during the transition");
        assert!(adm.object_phi(&a[..no], &a[no..]) >= 0.5 * task.refine.clearance, "step {} touches", w[0]);
    }
    // The new segment starts at the transition.
    let first = moves[0];
    assert_eq!(r.steps[first].segment, r.steps[first - 1].segment + 1);
}
