//! `contactplan execute --controller mpc`: model-predictive control against open loop on planar
//! pushing, its determinism, its statistics and its flags; the momentum model against the
//! quasi-dynamic one on the planar hand.

mod common;

use common::{contactplan as run, json_report as report};

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch_dir("mpc", name)
}

/// Plans planar pushing (seed 0) and writes its trajectory into `dir`.
fn planned(dir: &std::path::Path) -> String {
    common::planned_pushing(dir, &["--teleports"])
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key}: {v}"))
}

/// The report without its wall-clock times.
fn timeless(mut r: serde_json::Value) -> serde_json::Value {
    r.as_object_mut().unwrap().remove("time_s");
    let m = r["mpc"].as_object_mut().unwrap();
    m.remove("mean_solve_s");
    m.remove("max_solve_s");
    r
}

#[test]
fn mpc_runs_its_own_commands_deterministically_with_consistent_statistics() {
    let dir = scratch("compare");
    let t = planned(&dir);
    let open = report(&run(&["execute", &t, "--json", "-q"]));
    let mpc = report(&run(&["execute", &t, "--controller", "mpc", "--json", "-q"]));
    assert_eq!(open["controller"], "open");
    assert!(open.get("mpc").is_none());
    assert_eq!(mpc["controller"], "mpc");
    // One solve per commanded step (the raw export, `--teleports`, has no transition steps), every one from a
    // rollout that succeeded, each at least one iteration, and no worse than its initial guess.
    let commanded: u64 =
        mpc["segments"].as_array().unwrap().iter().map(|s| s["commanded_steps"].as_u64().unwrap()).sum();
    let stats = &mpc["mpc"];
    assert_eq!(stats["solves"].as_u64(), Some(commanded));
    assert_eq!(stats["fallbacks"].as_u64(), Some(0));
    assert!(stats["iterations"].as_u64().unwrap() >= commanded);
    assert!(f(stats, "mean_final_cost") <= f(stats, "mean_initial_cost"));
    // In second-order dynamics the pushed box keeps its momentum (the quasi-dynamic plan's box
    // stops), so both drift metres from the plan, and MPC on the quasi-dynamic model is not
    // reliably nearer: measured on seeds 0-5 (2026-12-22, the planner's transition motions) it
    // ends nearer the goal on 4 of 6 (docs/execution.md). What holds is that its commands are
    // its own: the execution differs from open loop's.
    assert_ne!(mpc["q_final"], open["q_final"]);
    assert!(f(&mpc, "goal_distance").is_finite() && f(&open, "goal_distance").is_finite());
    // Deterministic: a second run gives the same report, but for its times.
    let again = report(&run(&["execute", &t, "--controller", "mpc", "--json", "-q"]));
    assert_eq!(timeless(again), timeless(mpc.clone()));
    // The horizon matters: one step of look-ahead gives other commands.
    let short = report(&run(&["execute", &t, "--controller", "mpc", "--horizon", "1", "--json", "-q"]));
    assert_ne!(short["q_final"], mpc["q_final"]);
    // Re-solving twice per step: twice the solves, other commands.
    let twice = report(&run(&["execute", &t, "--controller", "mpc", "--replans", "2", "--json", "-q"]));
    assert_eq!(twice["mpc"]["solves"].as_u64(), Some(2 * commanded));
    assert_ne!(twice["q_final"], mpc["q_final"]);
}

#[test]
fn mpc_text_report_names_the_controller() {
    let dir = scratch("text");
    let t = planned(&dir);
    let o = run(&["execute", &t, "--controller", "mpc", "--reset", "segments", "-q"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("MPC, reset at every segment"), "{text}");
    assert!(text.contains("solves"), "{text}");
}

#[test]
fn bad_mpc_flags_exit_2_naming_the_flag() {
    let dir = scratch("flags");
    let t = planned(&dir);
    for (extra, flag) in [
        (&["--controller", "mpc", "--horizon", "0"][..], "--horizon"),
        (&["--controller", "mpc", "--mpc-iterations", "0"][..], "--mpc-iterations"),
        (&["--controller", "mpc", "--command-weight", "-1"][..], "--command-weight"),
        (&["--controller", "mpc", "--kappa", "0"][..], "--kappa"),
        (&["--controller", "mpc", "--max-speed", "nan"][..], "--max-speed"),
        (&["--horizon", "3"][..], "--horizon"),
        (&["--controller", "mpc", "--replans", "0"][..], "--replans"),
        (&["--controller", "mpc", "--replans", "7"][..], "--replans"),
        (&["--replans", "2"][..], "--replans"),
        (&["--mpc-model", "quasi-dynamic"][..], "--mpc-model"),
        (&["--mpc-substeps", "4"][..], "--mpc-substeps"),
        (&["--velocity-weight", "1"][..], "--velocity-weight"),
        (&["--controller", "mpc", "--mpc-substeps", "0"][..], "--mpc-substeps"),
        (&["--controller", "mpc", "--velocity-weight", "-1"][..], "--velocity-weight"),
    ] {
        let mut args = vec!["execute", t.as_str(), "-q"];
        args.extend_from_slice(extra);
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(flag), "{extra:?}: {err}");
    }
}

/// The median of the contact segments' rotation errors in a report.
fn median_rotation(r: &serde_json::Value) -> f64 {
    let mut e: Vec<f64> = r["segments"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| !s["transition"].as_bool().unwrap_or(false))
        .map(|s| f(s, "rotation_error"))
        .collect();
    assert!(!e.is_empty());
    e.sort_by(f64::total_cmp);
    e[e.len() / 2]
}

/// On the planar hand, whose ball nothing damps in second order, the momentum model (the
/// measured velocity carried in) tracks each segment far closer than the quasi-dynamic model and
/// open loop: measured on seeds 1-10 (docs/execution.md), a median rotation error of 0.027 rad
/// against 0.153 and 0.264; on this seed 0.018 against 0.293 and 0.304.
#[test]
fn the_momentum_model_tracks_the_planar_hand_closer_than_the_quasi_dynamic_one() {
    let dir = scratch("hand");
    let t = dir.join("hand.json").display().to_string();
    let o = run(&["plan", "planar_hand", "--seed", common::HAND_SEED, "--no-log", "-q", "--trajectory", &t]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let exec = |extra: &[&str]| {
        let mut args = vec!["execute", t.as_str(), "--reset", "segments", "--json", "-q"];
        args.extend_from_slice(extra);
        median_rotation(&report(&run(&args)))
    };
    let open = exec(&[]);
    let quasi = exec(&["--controller", "mpc", "--mpc-model", "quasi-dynamic"]);
    let momentum = exec(&["--controller", "mpc"]);
    assert!(momentum < 0.1, "momentum model: median {momentum} rad");
    assert!(
        momentum < 0.5 * quasi && momentum < 0.5 * open,
        "momentum {momentum}, quasi-dynamic {quasi}, open {open}"
    );
}
