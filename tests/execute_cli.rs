//! `contactplan execute`: a planned trajectory run in second-order dynamics, its report, its
//! executed states, determinism and bad input.

mod common;

use common::{contactplan as run, json_report as report};

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch_dir("execute", name)
}

/// Plans planar pushing (seed 0) and writes its trajectory into `dir`.
fn planned(dir: &std::path::Path) -> String {
    common::planned_pushing(dir, &[])
}

#[test]
fn execute_reports_every_segment_and_writes_the_executed_states() {
    let dir = scratch("report");
    let t = planned(&dir);
    let states = dir.join("executed.csv").display().to_string();
    let r = report(&run(&["execute", &t, "--json", "-q", "--states", &states]));
    let traj: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&t).unwrap()).unwrap();
    let steps = traj["steps"].as_array().unwrap();
    assert_eq!(r["status"], "completed");
    assert_eq!(r["steps"].as_u64().unwrap() as usize, steps.len() - 1);
    let segments = r["segments"].as_array().unwrap();
    // One part per trajectory segment and kind of step (a transition motion and the contact
    // steps after it share a segment index) that has a command.
    let planned_parts: std::collections::BTreeSet<(u64, bool)> = steps
        .iter()
        .filter(|s| s.get("u").is_some())
        .map(|s| (s["segment"].as_u64().unwrap(), s["transition"] == true))
        .collect();
    assert_eq!(segments.len(), planned_parts.len());
    for s in segments {
        assert!(
            s["rotation_error"].as_f64().unwrap().is_finite() && s["peak_torque"].as_f64().unwrap() > 0.0
        );
    }
    // The export's transition motions are segments of their own, marked, and left out of the
    // contact segments' statistics.
    let transitions = segments.iter().filter(|s| s["transition"] == true).count();
    assert!(transitions > 0);
    assert_eq!(r["transition_segments"].as_u64(), Some(transitions as u64));
    let contact_max = segments
        .iter()
        .filter(|s| s["transition"] == false)
        .map(|s| s["rotation_error"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert_eq!(r["rotation_error"]["max"].as_f64(), Some(contact_max));
    assert_eq!(r["q_final"].as_array().unwrap().len(), 5);
    // The executed states: the plan's times, commands and segments; the first state the plan's,
    // the last the report's final state.
    let text = std::fs::read_to_string(&states).unwrap();
    assert_eq!(text.lines().count(), 2 + steps.len());
    let last: Vec<f64> =
        text.lines().last().unwrap().split(',').skip(4).take(5).map(|x| x.parse().unwrap()).collect();
    let q_final: Vec<f64> = r["q_final"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(last, q_final);
    // Deterministic: a second run gives the same numbers.
    let again = report(&run(&["execute", &t, "--json", "-q"]));
    assert_eq!(again["q_final"], r["q_final"]);
    assert_eq!(again["segments"], r["segments"]);
}

#[test]
fn resetting_segments_measures_each_against_the_plan() {
    let dir = scratch("reset");
    let t = planned(&dir);
    let chained = report(&run(&["execute", &t, "--json", "-q"]));
    let reset = report(&run(&["execute", &t, "--json", "-q", "--reset", "segments"]));
    assert_eq!(reset["reset"], "segments");
    let segs = reset["segments"].as_array().unwrap();
    // The first segment starts from the plan's first state either way.
    assert_eq!(segs[0], chained["segments"][0]);
    // A finer time step changes the numbers a little, not the structure.
    let fine = report(&run(&["execute", &t, "--json", "-q", "--reset", "segments", "--dt", "0.0005"]));
    assert_eq!(fine["segments"].as_array().unwrap().len(), segs.len());
    assert_eq!(fine["dt"].as_f64(), Some(0.0005));
}

#[test]
fn slow_motion_runs_every_step_longer_and_says_so() {
    let dir = scratch("slow");
    let t = planned(&dir);
    let args = ["execute", &t, "--json", "-q", "--reset", "segments"];
    let normal = report(&run(&args));
    let slow = report(&run(&[&args[..], &["--time-scale", "4"]].concat()));
    assert_eq!(normal["time_scale"].as_f64(), Some(1.0));
    assert_eq!(slow["time_scale"].as_f64(), Some(4.0));
    let segs = slow["segments"].as_array().unwrap();
    assert_eq!(segs.len(), normal["segments"].as_array().unwrap().len());
    // Slower sweeps need smaller joint torques against the same PD (less lag, less damping),
    // and the object ends elsewhere than at the plan's speed.
    let peak = |r: &serde_json::Value| r["peak_torque"].as_f64().unwrap();
    assert!(peak(&slow) < peak(&normal), "{} vs {}", peak(&slow), peak(&normal));
    assert_ne!(slow["q_final"], normal["q_final"]);
    let text = String::from_utf8(run(&["execute", &t, "-q", "--time-scale", "4"]).stdout).unwrap();
    assert!(text.contains("slow motion x4"), "{text}");
}

#[test]
fn bad_execute_input_names_the_flag_or_the_file() {
    let dir = scratch("bad");
    let t = planned(&dir);
    let cases: [(&[&str], &str); 7] = [
        (&["--dt", "0.03"], "--dt"),
        (&["--time-scale", "0"], "--time-scale"),
        (&["--time-scale", "inf"], "--time-scale"),
        (&["--time-scale", "1.0005"], "--time-scale"),
        (&["--dt", "-1"], "--dt"),
        (&["--damping-ratio", "nan"], "--damping-ratio"),
        (&["--task", "planar_hand"], "plan.json"),
    ];
    for (extra, named) in cases {
        let mut args = vec!["execute", &t];
        args.extend_from_slice(extra);
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(named), "{extra:?}: {err}");
    }
    let o = run(&["execute", "/nonexistent/plan.json"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_execution_log_is_a_valid_mcap_with_both_trajectories() {
    let dir = scratch("log");
    let t = planned(&dir);
    let log = dir.join("executed.mcap").display().to_string();
    report(&run(&["execute", &t, "--json", "-q", "--log", &log]));
    let inspected = report(&run(&["inspect", &log, "--json"]));
    let text = inspected.to_string();
    assert!(text.contains("/scene") && text.contains("/tree"), "{text}");
    let o = run(&["execute", &t, "--log", &log, "--no-log"]);
    assert_eq!(o.status.code(), Some(2));
}
