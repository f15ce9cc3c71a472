//! `contactplan experiment`: a tiny grid (planar pushing, two variants, two seeds, a small node
//! limit: deterministic) checks that the results are complete, that the summary equals a
//! recomputation from the results file, that an interrupted experiment resumes without redoing
//! finished runs (a cut-off last line included), and that two shards merge into the summary of
//! one unsharded run.

use assert_cmd::Command;
use contactplan::experiment::{self, Options, Shard, Spec};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const TINY: &str = r#"
name = "tiny"
kind = "planner"
seeds = [0, 1]

[[tasks]]
task = "planar_pushing"
planner.max_nodes = 200

[[variants]]
name = "goal"
planner.regrasp = "goal"

[[variants]]
name = "none"
set = { "planner.regrasp" = "none", "planner.metric" = "euclidean" }
"#;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("contactplan-experiment-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec_in(dir: &Path, text: &str) -> Spec {
    let p = dir.join("spec.toml");
    std::fs::write(&p, text).unwrap();
    Spec::load(&p).unwrap()
}

fn run(spec: &Spec, out: &Path, shard: Shard, threads: usize) -> experiment::Report {
    experiment::run_experiment(
        spec,
        &Options { out: out.to_path_buf(), shard, threads, interrupt: None, progress: None },
    )
    .unwrap()
}

fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn summary_json(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The linear-interpolation quantile, written out independently of the library.
fn q(mut v: Vec<f64>, p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let h = p * (v.len() as f64 - 1.0);
    let i = h.floor() as usize;
    let j = (i + 1).min(v.len() - 1);
    Some(v[i] + (h - i as f64) * (v[j] - v[i]))
}

/// The summary with every wall-time number removed (timings differ between runs).
fn without_times(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| !k.contains("time"))
                .map(|(k, v)| (k.clone(), without_times(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_times).collect()),
        other => other.clone(),
    }
}

fn ids(rows: &[Value]) -> BTreeSet<String> {
    rows.iter().map(|r| r["id"].as_str().unwrap().to_string()).collect()
}

#[test]
fn the_results_are_complete_and_the_summary_is_recomputed_from_them() {
    let dir = scratch("complete");
    let spec = spec_in(&dir, TINY);
    let out = dir.join("out");
    let report = run(&spec, &out, Shard::ALL, 2);
    assert_eq!((report.shard_runs, report.skipped, report.executed.len()), (4, 0, 4));
    let rows = lines(&out.join("results.jsonl"));
    assert_eq!(rows.len(), 4);
    let expect: BTreeSet<String> =
        ["planar_pushing/goal/0", "planar_pushing/goal/1", "planar_pushing/none/0", "planar_pushing/none/1"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    assert_eq!(ids(&rows), expect);
    for r in &rows {
        assert_eq!(r["spec"], "tiny");
        assert!(r["git"].as_str().is_some_and(|g| !g.is_empty()));
        assert!(r["machine"]["hostname"].as_str().is_some_and(|h| !h.is_empty()));
        assert!(r["machine"]["cores"].as_u64().unwrap() >= 1);
        assert!(r["error"].is_null(), "{r}");
        assert!(r["nodes"].as_u64().unwrap() <= 200);
        let p = r["packing_ratio"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p));
        // The curve starts at the start's distance and never grows.
        let c = r["best_distance"].as_array().unwrap();
        assert_eq!(c[0][0], 0);
        let d: Vec<f64> = c.iter().map(|p| p[1].as_f64().unwrap()).collect();
        assert!(d.windows(2).all(|w| w[1] < w[0]));
        assert_eq!(*d.last().unwrap(), r["final_distance"].as_f64().unwrap());
        assert_eq!(r["settings"]["planner.max_nodes"], "200");
    }
    // The goal-conditioned runs reach the goal (so the medians below are over real values).
    assert!(rows.iter().filter(|r| r["variant"] == "goal").all(|r| r["status"] == "reached"));
    // Without regrasps the variant never regrasps.
    assert!(rows.iter().filter(|r| r["variant"] == "none").all(|r| r["regrasps"] == 0));
    // The summary against a recomputation from the rows.
    let s = summary_json(&out);
    assert_eq!(s["runs"], 4);
    let groups = s["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2);
    for (g, variant) in groups.iter().zip(["goal", "none"]) {
        assert_eq!(g["variant"], variant);
        let mine: Vec<&Value> = rows.iter().filter(|r| r["variant"] == variant).collect();
        let reached: Vec<&&Value> = mine.iter().filter(|r| r["status"] == "reached").collect();
        assert_eq!(g["runs"], 2);
        assert_eq!(g["succeeded"].as_u64().unwrap() as usize, reached.len());
        assert_eq!(g["success_rate"].as_f64().unwrap(), reached.len() as f64 / 2.0);
        let field = |rs: &[&Value], k: &str| rs.iter().map(|r| r[k].as_f64().unwrap()).collect::<Vec<f64>>();
        let reached: Vec<&Value> = reached.into_iter().copied().collect();
        for (k, rs) in
            [("nodes", &reached), ("iterations", &reached), ("regrasps", &mine), ("packing_ratio", &mine)]
        {
            let v = field(rs, k);
            for (stat, p) in [("median", 0.5), ("q1", 0.25), ("q3", 0.75)] {
                assert_eq!(g[k][stat].as_f64(), q(v.clone(), p), "{variant} {k} {stat}");
            }
            assert_eq!(g[k]["n"].as_u64().unwrap() as usize, v.len());
        }
        let t = field(&reached, "time_s");
        assert_eq!(g["time_s"]["median"].as_f64(), q(t, 0.5));
        // The curve at iteration 0 is the start's distance of every seed.
        assert_eq!(g["curve"]["iterations"][0], 0);
        assert_eq!(g["curve"]["mean"][0].as_f64().unwrap(), mine[0]["best_distance"][0][1].as_f64().unwrap());
    }
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.starts_with("id,spec,kind,task,variant,seed,status,success"));
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| goal |") && md.contains("| none |"), "{md}");
    assert!(out.join("curve-planar_pushing.png").is_file());
}

#[test]
fn an_interrupted_experiment_resumes_without_redoing_finished_runs() {
    let dir = scratch("resume");
    let spec = spec_in(&dir, TINY);
    let full = dir.join("full");
    run(&spec, &full, Shard::ALL, 1);
    let text = std::fs::read_to_string(full.join("results.jsonl")).unwrap();
    let all: Vec<&str> = text.lines().collect();
    // A kill after two rows, in the middle of writing the third.
    let part = dir.join("part");
    std::fs::create_dir_all(&part).unwrap();
    let cut = &all[2][..all[2].len() / 2];
    std::fs::write(part.join("results.jsonl"), format!("{}\n{}\n{cut}", all[0], all[1])).unwrap();
    let report = run(&spec, &part, Shard::ALL, 2);
    assert_eq!(report.skipped, 2);
    let done: BTreeSet<String> = ids(&lines(&full.join("results.jsonl"))[..2]);
    let rerun: BTreeSet<String> = report.executed.iter().cloned().collect();
    assert_eq!(rerun.len(), 2);
    assert!(rerun.is_disjoint(&done), "finished runs were redone: {rerun:?}");
    // The cut-off line is gone, every run is there once, and each equals the uninterrupted one
    // (apart from timings).
    let rows = lines(&part.join("results.jsonl"));
    assert_eq!(rows.len(), 4);
    assert_eq!(ids(&rows), ids(&lines(&full.join("results.jsonl"))));
    let reference = lines(&full.join("results.jsonl"));
    for r in &rows {
        let f = reference.iter().find(|x| x["id"] == r["id"]).unwrap();
        assert_eq!(without_times(r), without_times(f));
    }
    assert_eq!(without_times(&summary_json(&part)), without_times(&summary_json(&full)));
    // Once complete, a rerun runs nothing.
    let again = run(&spec, &part, Shard::ALL, 2);
    assert!(again.executed.is_empty());
    assert_eq!(lines(&part.join("results.jsonl")).len(), 4);
    // An edited spec does not silently reuse runs recorded with other settings.
    let edited = spec_in(&dir, &TINY.replace("planner.max_nodes = 200", "planner.max_nodes = 150"));
    let e = experiment::run_experiment(
        &edited,
        &Options { out: part.clone(), shard: Shard::ALL, threads: 1, interrupt: None, progress: None },
    )
    .unwrap_err();
    assert!(e.contains("planner.max_nodes = 200") && e.contains("planner.max_nodes = 150"), "{e}");
    assert_eq!(lines(&part.join("results.jsonl")).len(), 4);
}

#[test]
fn two_shards_merge_into_the_summary_of_one_unsharded_run() {
    let dir = scratch("shards");
    let spec = spec_in(&dir, TINY);
    let whole = dir.join("whole");
    run(&spec, &whole, Shard::ALL, 2);
    let sharded = dir.join("sharded");
    let a = run(&spec, &sharded, Shard { k: 0, n: 2 }, 1);
    let b = run(&spec, &sharded, Shard { k: 1, n: 2 }, 1);
    assert_eq!((a.executed.len(), b.executed.len()), (2, 2));
    let ra = lines(&sharded.join("results-0of2.jsonl"));
    let rb = lines(&sharded.join("results-1of2.jsonl"));
    assert!(ids(&ra).is_disjoint(&ids(&rb)));
    assert_eq!(without_times(&summary_json(&sharded)), without_times(&summary_json(&whole)));
    // Concatenated into one file elsewhere, `--summarize` gives the same summary exactly.
    let merged = dir.join("merged");
    std::fs::create_dir_all(&merged).unwrap();
    let cat = std::fs::read_to_string(sharded.join("results-0of2.jsonl")).unwrap()
        + &std::fs::read_to_string(sharded.join("results-1of2.jsonl")).unwrap();
    std::fs::write(merged.join("results.jsonl"), cat).unwrap();
    let out = Command::cargo_bin("contactplan")
        .unwrap()
        .args(["experiment", "--json", "--summarize"])
        .arg(&merged)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let printed: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(printed, summary_json(&merged));
    assert_eq!(summary_json(&merged), summary_json(&sharded));
}

#[test]
fn the_slurm_array_variables_choose_the_shard() {
    let dir = scratch("slurm");
    std::fs::write(dir.join("spec.toml"), TINY).unwrap();
    let out = dir.join("out");
    let o = Command::cargo_bin("contactplan")
        .unwrap()
        .args(["experiment", "-q"])
        .arg(dir.join("spec.toml"))
        .arg("--out")
        .arg(&out)
        .env("SLURM_ARRAY_TASK_ID", "4")
        .env("SLURM_ARRAY_TASK_MIN", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = lines(&out.join("results-1of2.jsonl"));
    let grid = experiment::enumerate(&Spec::load(&dir.join("spec.toml")).unwrap());
    let expect: BTreeSet<String> = grid.iter().filter(|k| k.index % 2 == 1).map(|k| k.id.clone()).collect();
    assert_eq!(ids(&rows), expect);
    assert!(Shard::from_slurm(|_| None).is_none());
    assert!(Shard::parse("2/2").is_err() && Shard::parse("x").is_err());
    assert_eq!(Shard::parse("1/3"), Ok(Shard { k: 1, n: 3 }));
}

#[test]
fn bad_specs_name_the_file_the_key_and_the_value() {
    let dir = scratch("bad");
    let p = dir.join("bad.toml");
    let err = |text: &str| {
        std::fs::write(&p, text).unwrap();
        Spec::load(&p).unwrap_err().to_string()
    };
    let base = "name = \"b\"\nkind = \"planner\"\nseeds = 1\n[[tasks]]\ntask = \"planar_pushing\"\n";
    let e = err(&format!("{base}[[variants]]\nname = \"v\"\nplanner.regrasp = \"goals\"\n"));
    assert!(e.contains("bad.toml") && e.contains("planner.regrasp") && e.contains("goals"), "{e}");
    let e = err(&format!("{base}[[variants]]\nname = \"v\"\nplanner.max_nodez = 3\n"));
    assert!(e.contains("bad.toml") && e.contains("max_nodez"), "{e}");
    let e = err(&format!("{base}[[variants]]\nname = \"v\"\nset = {{ \"planner.max_nodes\" = \"many\" }}\n"));
    assert!(e.contains("bad.toml") && e.contains("planner.max_nodes") && e.contains("many"), "{e}");
    let e = err(&format!("{base}[[variants]]\nname = \"v\"\nset = {{ \"max_nodes\" = 3 }}\n"));
    assert!(e.contains("bad.toml") && e.contains("max_nodes") && e.contains("<section>.<field>"), "{e}");
    let e = err(&format!("{base}[[variants]]\nname = \"v\"\nplanner.tolerance = -1.0\n"));
    assert!(e.contains("planner.tolerance") && e.contains("-1"), "{e}");
    let e =
        err(&format!("{base}[[variants]]\nname = \"v\"\nper_task.pushing = {{ \"sampler.samples\" = 3 }}\n"));
    assert!(e.contains("per_task.pushing") && e.contains("planar_pushing"), "{e}");
    let e = err("name = \"b\"\nkind = \"planer\"\nseeds = 1\n");
    assert!(e.contains("kind") && e.contains("planer"), "{e}");
    let e = err("kind = \"planner\"\nseeds = 1\n[[tasks]]\ntask = \"pushing\"\n[[variants]]\nname = \"v\"\n");
    assert!(e.contains("tasks[0].task") && e.contains("pushing"), "{e}");
    let e = err("kind = \"planner\"\nseed = 1\n");
    assert!(e.contains("seed"), "{e}");
    // The binary: exit code 2, nothing written.
    let o = Command::cargo_bin("contactplan")
        .unwrap()
        .args(["experiment"])
        .arg(&p)
        .arg("--out")
        .arg(dir.join("never"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!dir.join("never").exists());
}

#[test]
fn sampler_experiments_report_the_n_best_metric_and_the_contact_fraction() {
    let dir = scratch("sampler");
    let spec = spec_in(
        &dir,
        r#"
kind = "sampler"
seeds = 2
[[tasks]]
task = "planar_pushing"
sampler.samples = 6
sampler.iterations = 5
sampler.best = 2
query.goal = [2.0, 0.0, 0.0]
[[variants]]
name = "gd"
sampler.optimizer = "gd"
[[variants]]
name = "adam"
sampler.optimizer = "adam"
per_task.planar_pushing = { "sampler.iterations" = 3 }
"#,
    );
    let out = dir.join("out");
    run(&spec, &out, Shard::ALL, 2);
    let rows = lines(&out.join("results.jsonl"));
    assert_eq!(rows.len(), 4);
    // The per-task override of one variant reaches its runs only.
    for r in &rows {
        let it = r["settings"].get("sampler.iterations").and_then(|v| v.as_str());
        assert_eq!(it, Some(if r["variant"] == "adam" { "3" } else { "5" }), "{r}");
        assert!(r["samples"].as_u64().unwrap() >= 1 && r["metric_exact"].as_f64().is_some());
    }
    let s = summary_json(&out);
    for g in s["groups"].as_array().unwrap() {
        let mine: Vec<f64> = rows
            .iter()
            .filter(|r| r["variant"] == g["variant"])
            .map(|r| r["metric_smoothed"].as_f64().unwrap())
            .collect();
        assert_eq!(g["metric_smoothed"]["median"].as_f64(), q(mine, 0.5));
        let c = g["contact_fraction"]["median"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&c));
    }
    assert!(out.join("metric-planar_pushing.png").is_file());
}
