//! Soak: long plans through the CLI binary with a log. A 10,000-node plan on planar pushing and a
//! 5,000-node plan on the Allegro hand (ignored: about half a minute in release; run with
//! `cargo test --release --test soak -- --ignored --nocapture`), and a 2000-node pushing plan
//! that checks the same mechanism on every test run. Each asserts: the node limit is what ends
//! the run; peak memory (`peak_rss_bytes`, the process's `VmHWM`) grows at most linearly with the
//! tree, at a bound derived from the size of a node; the MCAP log is under 50 MB and `contactplan
//! inspect` calls it valid; the nearest-node query time is reported per 1000 nodes, cumulative and
//! non-decreasing; and (the ignored soaks) the query time per 1000 nodes grows sub-linearly with
//! the tree: the slope of its log against the log of the tree size (a least-squares fit over
//! every block of 1000 nodes) is below 1, the slope of a brute-force search. A fit over all
//! blocks, not the ratio of two of them: the times are wall times, and on a shared machine a
//! single block's is noisy. The tests run one at a time (a lock), so that the soaks do not
//! compete with each other for the cores.
//!
//! The goal must not end the run before the node limit, so each plan uses a copy of its task file
//! whose `planner.tolerance` is 1e-9 (a weighted squared distance no node reaches); everything
//! else, the query included, is the task's.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

/// Held by every test: one plan at a time.
static SERIAL: Mutex<()> = Mutex::new(());

/// The log size limit of issue 10 (bytes).
const LOG_LIMIT: u64 = 50 * 1000 * 1000;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("contactplan-soak-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A copy of `planners/<file>` in `dir` with an unreachable tolerance, its model files named by
/// absolute path. Returns its path and the loaded task.
fn unreachable_task(dir: &Path, file: &str) -> (PathBuf, contactplan::task::Task) {
    let planners = Path::new(env!("CARGO_MANIFEST_DIR")).join("planners");
    let text = std::fs::read_to_string(planners.join(file)).unwrap();
    assert_eq!(text.matches("\ntolerance = 0.1").count(), 1, "{file}: one planner tolerance");
    let text = text
        .replace("\ntolerance = 0.1", "\ntolerance = 1e-9")
        .replace("file = \"models/", &format!("file = \"{}/models/", planners.display()));
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    let task = contactplan::task::Task::load(&path).unwrap();
    assert_eq!(task.planner.tolerance, 1e-9);
    (path, task)
}

/// Bytes of heap data one tree node holds, over-estimated: its state `q`, its command, the
/// linearization (`c`, `B`, `B` on the object tangent space, `n_q` rows each counted in full), and
/// the reachability metric twice (the node's and the nearest-node index's copy: `c_u` and
/// `Sigma^-1`), plus 256 bytes of vector headers, allocator headers and index entries.
fn node_bytes(m: &contactplan::model::Model) -> u64 {
    let (n_q, n_a, n_u, n_v) = (m.n_q, m.n_a, m.n_u_obj, m.n_v_obj);
    let floats = 2 * n_q + n_a + 2 * n_q * n_a + 2 * (n_u + n_v * n_v);
    (8 * floats + 256) as u64
}

struct Run {
    json: Value,
    wall_s: f64,
    log_bytes: u64,
}

/// `contactplan plan TASK --max-nodes N --json --log LOG` with limits that only the node count
/// reaches; checks the log with `contactplan inspect`.
fn plan(task: &Path, nodes: usize, log: &Path) -> Run {
    let bin = assert_cmd::cargo::cargo_bin("contactplan");
    let t0 = Instant::now();
    let out = Command::new(&bin)
        .arg("plan")
        .arg(task)
        .args(["--seed", "0", "--max-nodes", &nodes.to_string(), "--max-iterations", "100000000"])
        // An hour: far beyond any soak, so that the node limit ends the run (the tasks set none).
        .args(["--time-limit", "3600", "--json", "--quiet", "--log"])
        .arg(log)
        .output()
        .unwrap();
    let wall_s = t0.elapsed().as_secs_f64();
    // Not reached: exit code 3.
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["status"], "node_limit", "the node limit ends the run");
    let n = json["nodes"].as_u64().unwrap() as usize;
    assert!((nodes..nodes + 16).contains(&n), "{n} nodes for a limit of {nodes}");
    let log_bytes = std::fs::metadata(log).unwrap().len();
    assert!(log_bytes < LOG_LIMIT, "the log has {log_bytes} bytes");
    let inspect = Command::new(&bin).arg("inspect").arg(log).arg("--json").output().unwrap();
    assert!(inspect.status.success(), "inspect: {}", String::from_utf8_lossy(&inspect.stderr));
    let report: Value = serde_json::from_slice(&inspect.stdout).unwrap();
    assert_eq!(report["valid"], true, "{report}");
    assert_eq!(report["summary_present"], true, "{report}");
    Run { json, wall_s, log_bytes }
}

/// The nearest-node timings of a run's JSON: cumulative at every 1000 nodes (one entry per
/// multiple the tree reached, non-decreasing, within the total and the run's time), and per
/// 1000 nodes (their differences). Returns the per-1000 times.
fn nearest_times(v: &Value) -> Vec<f64> {
    let nodes = v["nodes"].as_u64().unwrap() as usize;
    let total = v["nearest_time_s"].as_f64().unwrap();
    let cumulative: Vec<f64> =
        v["nearest_seconds_cumulative"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let per: Vec<f64> =
        v["nearest_seconds_per_1000_nodes"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(cumulative.len(), nodes / contactplan::planner::NEAREST_TIMING_NODES, "{v}");
    assert_eq!(per.len(), cumulative.len());
    assert!(cumulative[0] > 0.0, "queries take time: {cumulative:?}");
    assert!(cumulative.windows(2).all(|w| w[0] <= w[1]), "non-decreasing: {cumulative:?}");
    let last = *cumulative.last().unwrap();
    assert!(last <= total && total <= v["time_s"].as_f64().unwrap(), "{last} <= {total} <= time_s");
    let mut sum = 0.0;
    for (p, c) in per.iter().zip(&cumulative) {
        assert!(*p >= 0.0, "{per:?}");
        sum += p;
        assert!((sum - c).abs() <= 1e-9 * c.max(1.0), "the per-1000 times add up to {c}: {per:?}");
    }
    per
}

/// Peak RSS within `base` (a 100-node run of the same task: the binary, the task, the sampler)
/// plus 4 times the node estimate per node (vector doubling, allocator fragmentation).
fn check_memory(v: &Value, base: u64, m: &contactplan::model::Model) -> (u64, u64) {
    let nodes = v["nodes"].as_u64().unwrap();
    let peak = v["peak_rss_bytes"].as_u64();
    if !cfg!(target_os = "linux") {
        assert!(v["peak_rss_bytes"].is_null());
        return (0, 0);
    }
    let peak = peak.expect("peak_rss_bytes on Linux");
    let bound = base + 4 * nodes * node_bytes(m);
    assert!(peak <= bound, "peak RSS {peak} bytes > {bound} ({base} + 4 x {nodes} x {})", node_bytes(m));
    (peak, bound)
}

fn baseline(task: &Path, dir: &Path) -> u64 {
    let r = plan_small(task, dir);
    if cfg!(target_os = "linux") { r["peak_rss_bytes"].as_u64().unwrap() } else { 0 }
}

fn plan_small(task: &Path, dir: &Path) -> Value {
    let out = Command::new(assert_cmd::cargo::cargo_bin("contactplan"))
        .arg("plan")
        .arg(task)
        .args(["--max-nodes", "100", "--max-iterations", "100000000", "--json", "--quiet", "--log"])
        .arg(dir.join("base.mcap"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The least-squares slope of `ln per[k]` against `ln` of the block's mean tree size
/// (`(k + 1/2) * 1000` nodes): 1 for a query time linear in the tree size (brute force), about 0
/// for a logarithmic one.
fn log_log_slope(per: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = per.iter().enumerate().map(|(k, t)| ((k as f64 + 0.5).ln(), t.ln())).collect();
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

fn report(name: &str, r: &Run, mem: (u64, u64), per: &[f64], at: &[usize]) {
    let v = &r.json;
    let mb = |b: u64| b as f64 / 1e6;
    println!(
        "soak {name}: {} nodes, {} iterations in {:.1} s wall ({:.1} s planning); peak RSS {:.1} MB (bound {:.1} MB); log {:.2} MB, valid",
        v["nodes"],
        v["iterations"],
        r.wall_s,
        v["time_s"].as_f64().unwrap(),
        mb(mem.0),
        mb(mem.1),
        mb(r.log_bytes)
    );
    let times: Vec<String> = at.iter().map(|&k| format!("{}k: {:.1} ms", k, 1e3 * per[k - 1])).collect();
    let all: Vec<String> = per.iter().map(|t| format!("{:.0}", 1e3 * t)).collect();
    println!(
        "soak {name}: nearest-node queries {:.2} s in all; per 1000 nodes at {}; every block (ms): {}; log-log slope {:.2}",
        v["nearest_time_s"].as_f64().unwrap(),
        times.join(", "),
        all.join(", "),
        log_log_slope(per)
    );
}

#[test]
fn a_2000_node_pushing_plan_reports_nearest_times_and_memory_and_logs_validly() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("quick");
    let (task, t) = unreachable_task(&dir, "planar_pushing.toml");
    let base = baseline(&task, &dir);
    let r = plan(&task, 2000, &dir.join("quick.mcap"));
    let per = nearest_times(&r.json);
    assert_eq!(per.len(), 2);
    check_memory(&r.json, base, &t.model);
    // Measuring the queries changes nothing: the same seed grows the same tree.
    let again = plan(&task, 2000, &dir.join("again.mcap"));
    for k in ["nodes", "iterations", "regrasps", "final_distance", "path", "failures"] {
        assert_eq!(r.json[k], again.json[k], "{k}");
    }
}

#[test]
#[ignore = "a soak of about half a minute: cargo test --release --test soak -- --ignored --nocapture"]
fn soak_10000_nodes_on_planar_pushing() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("pushing");
    let (task, t) = unreachable_task(&dir, "planar_pushing.toml");
    let base = baseline(&task, &dir);
    let r = plan(&task, 10_000, &dir.join("pushing.mcap"));
    let per = nearest_times(&r.json);
    assert_eq!(per.len(), 10);
    let mem = check_memory(&r.json, base, &t.model);
    report("planar_pushing", &r, mem, &per, &[1, 5, 10]);
    assert!(log_log_slope(&per) < 1.0, "not sub-linear: per 1000 nodes {per:?}");
}

#[test]
#[ignore = "a soak of about half a minute: cargo test --release --test soak -- --ignored --nocapture"]
fn soak_5000_nodes_on_the_allegro_hand() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = scratch("allegro");
    let (task, t) = unreachable_task(&dir, "allegro_hand_ball.toml");
    let base = baseline(&task, &dir);
    let r = plan(&task, 5_000, &dir.join("allegro.mcap"));
    let per = nearest_times(&r.json);
    assert_eq!(per.len(), 5);
    let mem = check_memory(&r.json, base, &t.model);
    report("allegro_hand_ball", &r, mem, &per, &[1, 5]);
    assert!(log_log_slope(&per) < 1.0, "not sub-linear: per 1000 nodes {per:?}");
}
