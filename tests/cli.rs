//! The command-line interface as scripts use it.

use assert_cmd::Command;
use serde_json::Value;

fn run_json(args: &[&str]) -> Value {
    let out = Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn step_prints_the_documented_json() {
    let v = run_json(&[
        "step",
        "--task",
        "planners/planar_pushing.toml",
        "--q",
        "0,0,0,-0.65,0",
        "--u",
        "-0.45,0.05",
        "--mode",
        "smoothed",
        "--kappa",
        "100",
        "--gradients",
        "--json",
    ]);
    assert_eq!(v["status"], "solved");
    assert_eq!(floats(&v["q_next"]).len(), 5);
    assert!(v["iterations"].as_u64().unwrap() > 0);
    let a = v["A"].as_array().unwrap();
    let b = v["B"].as_array().unwrap();
    assert_eq!(a.len(), 5);
    assert!(a.iter().all(|r| r.as_array().unwrap().len() == 5));
    assert_eq!(b.len(), 5);
    assert!(b.iter().all(|r| r.as_array().unwrap().len() == 2));
    let c = &v["contacts"].as_array().unwrap()[0];
    assert!((c["phi"].as_f64().unwrap() - 0.05).abs() < 1e-12);
    assert_eq!(floats(&c["normal"]), vec![1.0, 0.0]);
    // The pusher pushes the box in +x: the force on the box points +x.
    assert!(floats(&c["force"])[0] > 1.0);
    // The box moves in +x.
    assert!(floats(&v["q_next"])[0] > 0.01);
}

#[test]
fn step_defaults_to_planar_pushing_and_solves_exactly() {
    let v = run_json(&["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0.05", "--mode", "exact", "--json"]);
    assert_eq!(v["status"], "solved");
    assert!(v.get("A").is_none());
    let q = floats(&v["q_next"]);
    // The spring is pulled to u: the pusher stops where the box resists, box_x + 0.6 = pusher_x.
    assert!((q[3] - q[0] + 0.6).abs() < 1e-6, "{q:?}");
    let hand = run_json(&[
        "step",
        "--task",
        "planners/planar_hand.toml",
        "--q",
        "0,0.35,0,-0.7,-1,0.7,1",
        "--u",
        "-0.7,-1.1,0.7,1.1",
        "--json",
    ]);
    assert_eq!(floats(&hand["q_next"]).len(), 7);
    assert_eq!(hand["contacts"].as_array().unwrap().len(), 51);
}

#[test]
fn bench_prints_every_operation_for_both_tasks() {
    let v = run_json(&["bench", "--json", "--rounds", "3"]);
    let rows = v["results"].as_array().unwrap();
    for task in ["planar_pushing", "planar_hand"] {
        for op in ["exact_step", "smoothed_step", "smoothed_step_b", "smoothed_step_ab"] {
            let r = rows
                .iter()
                .find(|r| r["task"] == task && r["op"] == op)
                .unwrap_or_else(|| panic!("{task} {op}"));
            let us = r["median_us"].as_f64().unwrap();
            assert!(us > 0.0 && us.is_finite());
        }
    }
}

#[test]
fn every_shipped_task_file_loads_and_every_experiment_spec_checks() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let toml_files = |dir: &str| -> Vec<std::path::PathBuf> {
        let mut v: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        v.sort();
        v
    };
    let tasks = toml_files("planners");
    assert!(tasks.len() >= 4, "{tasks:?}");
    for t in &tasks {
        if let Err(e) = contactplan::task::Task::load(t) {
            panic!("{}: {e}", t.display());
        }
    }
    let specs = toml_files("planners/experiments");
    assert!(!specs.is_empty());
    let out = std::env::temp_dir().join(format!("contactplan-spec-check-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    for s in &specs {
        let o = Command::cargo_bin("contactplan")
            .unwrap()
            .arg("experiment")
            .arg(s)
            .arg("--dry-run")
            .arg("--out")
            .arg(out.join(s.file_stem().unwrap()))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}: {}", s.display(), String::from_utf8_lossy(&o.stderr));
    }
}
