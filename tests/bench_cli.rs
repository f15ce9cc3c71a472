//! `contactplan bench` on any task: the shipped bimanual task and a user's task file get drawn
//! states (seeded), the three reference tasks keep their fixed states, a bad task file is bad
//! input (exit 2), and the table's columns line up whatever the task names' lengths.

use assert_cmd::Command;
use contactplan::bench::{self, StateSource};
use contactplan::task::Task;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

/// The five operations every task is timed on.
const OPS: [&str; 5] =
    ["exact_step", "exact_step_clarabel", "smoothed_step", "smoothed_step_b", "smoothed_step_ab"];

/// A user's task: a box pushed by a two-joint point pusher, with a name longer than the table's
/// default column.
const USER_TASK: &str = r#"
[task]
name = "a_users_rather_long_pushing_task"
plane = "xy"
[[bodies]]
name = "box"
role = "object"
joint = "planar"
mass = 2.0
inertia = 0.05
friction = 0.4
shapes = [{ type = "box", size = [0.4, 0.3] }]
[[bodies]]
name = "pusher"
role = "robot"
friction = 0.4
joints = [
  { name = "px", type = "prismatic", axis = [1.0, 0.0], limits = [-1.0, 1.0], kp = 100.0 },
  { name = "py", type = "prismatic", axis = [0.0, 1.0], limits = [-1.0, 1.0], kp = 100.0 },
]
shapes = [{ type = "sphere", radius = 0.05 }]
[query]
start = [0.0, 0.0, 0.0, -0.6, 0.0]
goal = [0.5, 0.0, 0.0]
object_bounds = [[-1.0, 1.0], [-1.0, 1.0], [-3.2, 3.2]]
"#;

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty scratch folder.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench_cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn bench(dir: &Path, args: &[&str]) -> Output {
    Command::cargo_bin("contactplan").unwrap().current_dir(dir).arg("bench").args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The JSON of a successful `bench --json` run.
fn bench_json(dir: &Path, args: &[&str]) -> Value {
    let o = bench(dir, &[args, &["--json", "--rounds", "3"]].concat());
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{args:?}: not JSON ({e}): {}", text(&o)))
}

/// Every operation is listed for `task` with finite positive timings and iterations.
fn assert_every_op_timed(v: &Value, task: &str) {
    let rows: Vec<&Value> = v["results"].as_array().unwrap().iter().filter(|r| r["task"] == task).collect();
    let ops: Vec<&str> = rows.iter().map(|r| r["op"].as_str().unwrap()).collect();
    assert_eq!(ops, OPS, "{task}: {v}");
    for r in rows {
        for key in ["median_us", "min_us", "mean_iterations"] {
            let x = r[key].as_f64().unwrap_or(f64::NAN);
            assert!(x.is_finite() && x > 0.0, "{task} {}: {key} = {x}", r["op"]);
        }
        assert!(r["min_us"].as_f64() <= r["median_us"].as_f64(), "{r}");
    }
}

/// The entry of `task` in the JSON's `tasks` list.
fn task_entry<'a>(v: &'a Value, task: &str) -> &'a Value {
    v["tasks"].as_array().unwrap().iter().find(|t| t["task"] == task).unwrap_or_else(|| panic!("{task}: {v}"))
}

#[test]
fn the_bimanual_task_and_a_user_task_are_benchmarked_on_drawn_states() {
    let dir = scratch("any-task");
    std::fs::write(dir.join("mine.toml"), USER_TASK).unwrap();
    let bimanual = manifest().join("planners/planar_bimanual.toml");
    let v = bench_json(&dir, &["--task", bimanual.to_str().unwrap(), "--task", "mine.toml"]);
    for task in ["planar_bimanual", "a_users_rather_long_pushing_task"] {
        assert_every_op_timed(&v, task);
        let t = task_entry(&v, task);
        assert_eq!(t["source"], "drawn", "{t}");
        assert_eq!(t["seed"], 0, "{t}");
        let n = t["states"].as_u64().unwrap();
        assert!(n >= 1 && n <= bench::STATES as u64 && t["in_contact"].as_u64().unwrap() <= n, "{t}");
    }
    // The shipped bimanual task finds its states in contact.
    assert_eq!(task_entry(&v, "planar_bimanual")["in_contact"], bench::STATES, "{v}");
}

#[test]
fn drawn_states_are_determined_by_the_seed_and_reference_tasks_keep_theirs() {
    let bimanual = Task::load(&manifest().join("planners/planar_bimanual.toml")).unwrap();
    let (a, source) = bench::states(&bimanual, 7).unwrap();
    assert_eq!(source, StateSource::Drawn { seed: 7, in_contact: bench::STATES });
    assert_eq!(a.len(), bench::STATES);
    assert_eq!(bench::states(&bimanual, 7).unwrap().0, a, "the same seed draws the same states");
    assert_ne!(bench::states(&bimanual, 8).unwrap().0, a, "another seed draws other states");
    let m = &bimanual.model;
    for s in &a {
        assert_eq!((s.q.len(), s.u.len()), (m.n_q, m.n_a));
        assert_eq!(s.q[..m.n_u_obj], bimanual.query.start[..m.n_u_obj], "the object at its start pose");
        let gap = bench::min_object_robot_phi(m, &s.q);
        assert!(gap <= bimanual.sampler.contact_distance, "in contact: {gap}");
    }
    // The README's reference tasks: their fixed states, whatever the seed (the timings'
    // workloads do not change).
    for name in ["planar_pushing", "planar_hand", "allegro_hand_ball"] {
        let task = Task::load(&manifest().join("planners").join(format!("{name}.toml"))).unwrap();
        assert!(bench::has_reference_states(&task), "{name}");
        let (s, source) = bench::states(&task, 7).unwrap();
        assert_eq!(source, StateSource::Reference, "{name}");
        assert_eq!(s, bench::representative_states(&task), "{name}");
        assert_eq!(s.len(), bench::STATES, "{name}");
    }
}

#[test]
fn a_bad_task_file_is_bad_input_named_by_file() {
    let dir = scratch("bad-task");
    std::fs::write(dir.join("broken.toml"), USER_TASK.replace("mass = 2.0", "mass = -2.0")).unwrap();
    std::fs::write(dir.join("not_toml.toml"), "[task\nname = ").unwrap();
    for file in ["broken.toml", "not_toml.toml", "missing.toml"] {
        let o = bench(&dir, &["--task", file, "--rounds", "3"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {}", text(&o));
        assert!(err.contains("error") && err.contains(file.trim_end_matches(".toml")), "{file}: {err}");
        assert!(o.stdout.is_empty(), "nothing measured: {}", text(&o));
    }
}

/// The character offsets at which the columns of a table row start (after a run of spaces).
fn column_starts(row: &str) -> Vec<usize> {
    let chars: Vec<char> = row.chars().collect();
    let mut starts = vec![0];
    for i in 1..chars.len() {
        if chars[i] != ' ' && chars[i - 1] == ' ' {
            starts.push(i);
        }
    }
    starts
}

#[test]
fn the_table_aligns_its_columns_to_the_longest_task_name() {
    let dir = scratch("table");
    std::fs::write(dir.join("mine.toml"), USER_TASK).unwrap();
    let o = bench(&dir, &["--task", "planar_pushing", "--task", "mine.toml", "--rounds", "3"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    let header = lines.iter().position(|l| l.starts_with("task ")).unwrap_or_else(|| panic!("{out}"));
    let rows: Vec<&str> =
        lines[header + 1..].iter().copied().filter(|l| OPS.iter().any(|op| l.contains(op))).collect();
    assert_eq!(rows.len(), 2 * OPS.len(), "{out}");
    // The task and op columns are left-aligned: each row's op starts at the same offset as the
    // header's; the numbers are right-aligned: each row ends its three numbers at the header's ends.
    let op_at = |l: &str| column_starts(l)[1];
    let ends = |l: &str| -> Vec<usize> {
        let s = column_starts(l);
        s.iter().skip(2).map(|&i| i + l[i..].find(' ').unwrap_or(l.len() - i)).collect()
    };
    let head = lines[header];
    let head_ends = vec![head.find("(us)").unwrap() + 4, head.rfind("(us)").unwrap() + 4, head.len()];
    for r in &rows {
        assert_eq!(op_at(r), op_at(head), "\n{head}\n{r}");
        assert_eq!(ends(r), head_ends, "\n{head}\n{r}");
    }
    assert!(rows.iter().any(|r| r.starts_with("a_users_rather_long_pushing_task ")), "{out}");
    assert!(out.contains("drawn with seed 0") && out.contains("(reference)"), "{out}");
}
