//! `contactplan experiment` as a user meets it: an output folder it cannot create is bad input
//! (exit 2) named by `--out` (or as the default output folder when no `--out` was given), and
//! `--dry-run --json` prints one JSON object with the shard's recorded and pending runs.

use assert_cmd::Command;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

/// One task, one variant, two seeds, 5 nodes a run: a second of work.
const SPEC: &str = r#"
name = "tiny"
kind = "planner"
seeds = [0, 1]
[[tasks]]
task = "planar_pushing"
name = "push"
planner.max_nodes = 5
[[variants]]
name = "none"
planner.regrasp = "none"
"#;

/// A fresh scratch folder holding `spec.toml`.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("experiment_cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("spec.toml"), SPEC).unwrap();
    d
}

fn experiment(dir: &Path, args: &[&str]) -> Output {
    Command::cargo_bin("contactplan").unwrap().current_dir(dir).arg("experiment").args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn an_output_folder_that_cannot_be_created_is_bad_input_named_by_its_flag() {
    let dir = scratch("cannot-create");
    // The parent exists, the name is too long for any file system (even for root).
    let long = format!("runs/{}", "x".repeat(300));
    std::fs::create_dir(dir.join("runs")).unwrap();
    let o = experiment(&dir, &["spec.toml", "--out", &long, "--threads", "1", "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err.contains(&format!("--out {long}")) && err.contains("cannot create"), "{err}");
    assert!(!err.contains("experiment: started"), "checked before the work: {err}");
    assert_eq!(std::fs::read_dir(dir.join("runs")).unwrap().count(), 0, "nothing created");
}

#[test]
fn the_default_output_folder_is_named_as_such_not_as_a_flag() {
    let dir = scratch("default-out");
    // `logs` is a file: the default folder logs/experiments/tiny cannot be created.
    std::fs::write(dir.join("logs"), "not a folder").unwrap();
    let o = experiment(&dir, &["spec.toml", "--threads", "1", "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err.contains("the default output folder logs/experiments/tiny"), "{err}");
    assert!(err.contains("cannot create") && err.contains("give a folder with --out DIR"), "{err}");
    assert!(!err.contains("--out logs"), "no flag the user did not give: {err}");
    // The default folder that is a file.
    std::fs::remove_file(dir.join("logs")).unwrap();
    std::fs::create_dir_all(dir.join("logs/experiments")).unwrap();
    std::fs::write(dir.join("logs/experiments/tiny"), "not a folder").unwrap();
    let o = experiment(&dir, &["spec.toml", "--threads", "1", "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err.contains("the default output folder logs/experiments/tiny: is not a folder"), "{err}");
    // An explicit --out that is a file is named by its flag.
    let o = experiment(&dir, &["spec.toml", "--out", "logs/experiments/tiny", "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err.contains("--out logs/experiments/tiny: is not a folder"), "{err}");
}

/// The JSON of `experiment spec.toml --dry-run --json` with `args`.
fn dry_json(dir: &Path, args: &[&str]) -> Value {
    let o = experiment(dir, &[&["spec.toml", "--dry-run", "--json"][..], args].concat());
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("not one JSON object ({e}): {}", text(&o)))
}

fn ids(v: &Value) -> Vec<&str> {
    v.as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect()
}

#[test]
fn a_dry_run_with_json_prints_the_shards_runs_as_one_object() {
    let dir = scratch("dry-json");
    let v = dry_json(&dir, &["--out", "out"]);
    assert_eq!(v["experiment"], "tiny");
    assert_eq!(v["kind"], "planner");
    assert_eq!(v["out"], "out");
    assert_eq!(v["out_is_default"], false);
    assert_eq!(v["grid"]["tasks"], serde_json::json!(["push"]));
    assert_eq!(v["grid"]["variants"], serde_json::json!(["none"]));
    assert_eq!(v["grid"]["seeds"], serde_json::json!([0, 1]));
    assert_eq!((v["shard"]["k"].as_u64(), v["shard"]["n"].as_u64()), (Some(0), Some(1)));
    assert_eq!(v["runs"], 2);
    assert_eq!(ids(&v["pending"]), ["push/none/0", "push/none/1"]);
    assert!(ids(&v["recorded"]).is_empty());
    assert!(!dir.join("out").exists(), "a dry run creates nothing");
    // The second shard of two: its run only.
    let v = dry_json(&dir, &["--out", "out", "--shard", "1/2"]);
    assert_eq!((v["runs"].as_u64(), ids(&v["pending"])), (Some(1), vec!["push/none/1"]));
    // After the runs: both recorded, none pending; the default folder is said to be the default.
    let o = experiment(&dir, &["spec.toml", "--out", "out", "--threads", "1", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v = dry_json(&dir, &["--out", "out"]);
    assert_eq!(ids(&v["recorded"]), ["push/none/0", "push/none/1"], "{v}");
    assert!(ids(&v["pending"]).is_empty(), "{v}");
    let v = dry_json(&dir, &[]);
    assert_eq!(
        (v["out"].as_str(), v["out_is_default"].as_bool()),
        (Some("logs/experiments/tiny"), Some(true))
    );
    // Without --json the text stays, with singulars where they belong.
    let o = experiment(&dir, &["spec.toml", "--dry-run", "--out", "out", "--shard", "1/2"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("1 task x 1 variant x 2 seeds; shard 1/2: 1 run, 1 recorded in out, 0 pending"),
        "{out}"
    );
}

#[test]
fn a_folder_of_another_experiment_or_of_an_edited_spec_is_bad_input_before_the_work() {
    let dir = scratch("recorded");
    let o = experiment(&dir, &["spec.toml", "--out", "runs", "--threads", "1", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let recorded = std::fs::read_to_string(dir.join("runs/results.jsonl")).unwrap();
    // Another experiment into the same folder.
    std::fs::write(dir.join("other.toml"), SPEC.replace("name = \"tiny\"", "name = \"other\"")).unwrap();
    let o = experiment(&dir, &["other.toml", "--out", "runs", "--threads", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err.contains("--out runs: holds results of the experiment `tiny`"), "{err}");
    assert!(!err.contains("experiment: started"), "checked before the work: {err}");
    // The same experiment with edited settings.
    std::fs::write(dir.join("edited.toml"), SPEC.replace("planner.max_nodes = 5", "planner.max_nodes = 6"))
        .unwrap();
    let o = experiment(&dir, &["edited.toml", "--out", "runs", "--threads", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err.contains("is recorded with the overrides") && err.contains("planner.max_nodes = 6"), "{err}");
    assert!(!err.contains("experiment: started"), "checked before the work: {err}");
    assert_eq!(
        std::fs::read_to_string(dir.join("runs/results.jsonl")).unwrap(),
        recorded,
        "nothing appended"
    );
}
