//! `contactplan plan`, `sample`, `metric`, `landscape` as users and scripts run them, and the
//! MCAP logs they write.

mod common;

use assert_cmd::Command;
use contactplan::log::{inspect, read_messages};
use serde_json::Value;
use std::io::BufRead;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn json_of(args: &[&str]) -> Value {
    let out = Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap();
    assert!(out.status.success(), "{:?}: {}", args, String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn check_log(path: &Path, topics: &[(&str, &str)]) -> contactplan::log::InspectReport {
    let r = inspect(path).unwrap();
    assert!(r.is_valid(), "{:?}", r.problems);
    assert!(r.summary_present, "the writer finished");
    for (topic, schema) in topics {
        let c = r.channels.iter().find(|c| c.topic == *topic).unwrap_or_else(|| panic!("{topic} missing"));
        assert_eq!(c.schema_name, *schema);
        assert_eq!(c.message_encoding, "protobuf");
        assert!(c.message_count > 0, "{topic} is empty");
    }
    // inspect decoded and checked every message; read them back too.
    for m in read_messages(path).unwrap() {
        assert!(m.message.is_ok(), "{}: {:?}", m.topic, m.message.err());
    }
    r
}

const PLAN_TOPICS: [(&str, &str); 5] = [
    ("/tree", "foxglove.SceneUpdate"),
    ("/rollouts", "foxglove.SceneUpdate"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/stats", "plannerstats.PlannerStats"),
    ("/log", "foxglove.Log"),
];

#[test]
fn plan_prints_the_documented_json_and_writes_a_valid_log() {
    let log = tmp("plan.mcap");
    let v = json_of(&["plan", "--json", "--seed", "2", "--log", log.to_str().unwrap()]);
    assert_eq!(v["status"], "reached");
    for k in ["nodes", "iterations", "regrasps"] {
        assert!(v[k].as_u64().is_some(), "{k}");
    }
    assert!(v["time_s"].as_f64().unwrap() > 0.0);
    assert!(v["final_distance"].as_f64().unwrap() <= 0.1);
    assert_eq!(v["log"], log.to_str().unwrap());
    let path = v["path"].as_array().unwrap();
    assert_eq!(path[0]["start"], true);
    for step in &path[1..] {
        assert_eq!(step["q"].as_array().unwrap().len(), 5);
        assert!(step["u"].as_array().is_some_and(|u| u.len() == 2) || step["regrasp"] == true, "{step}");
    }
    let r = check_log(&log, &PLAN_TOPICS);
    let stats = r.channels.iter().find(|c| c.topic == "/stats").unwrap();
    assert_eq!(stats.message_count, v["iterations"].as_u64().unwrap(), "one stats message per iteration");
    assert!(r.metadata.contains(&"task".to_string()) && r.metadata.contains(&"parameters".to_string()));
    // The replay on /scene has one message per node of the printed path after the start, a
    // regrasp's transition motion step by step.
    let scene = r.channels.iter().find(|c| c.topic == "/scene").unwrap();
    let replayed: usize =
        path.iter().map(|s| s["transition_steps"].as_u64().unwrap_or(1).max(1) as usize).sum();
    assert!(replayed > path.len(), "the test wants a transition motion");
    assert_eq!(scene.message_count as usize, 1 + replayed);
    for w in path.windows(2) {
        let same_pose = w[0]["q"].as_array().unwrap()[..3] == w[1]["q"].as_array().unwrap()[..3];
        // (nor, whatever the pose, a regrasp followed by one with a transition motion)
        let moving = w[1]["transition_steps"].as_u64().unwrap_or(0) > 0;
        let both = w[0]["regrasp"] == true && w[1]["regrasp"] == true;
        assert!(!(both && (same_pose || moving)), "{} then {}", w[0], w[1]);
    }
}

#[test]
fn plan_without_arguments_plans_the_default_task_into_logs() {
    let dir = tmp("default-run");
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::cargo_bin("contactplan").unwrap().arg("plan").current_dir(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("reached"), "{text}");
    check_log(&dir.join("logs/planar_pushing-0.mcap"), &PLAN_TOPICS);
}

/// A planar hand plan that runs until it is stopped (a minute at most).
const LONG_HAND_PLAN: [&str; 8] =
    ["plan", "planar_hand", "--max-nodes", "1000000", "--max-iterations", "100000000", "--time-limit", "60"];

/// Starts `contactplan ARGS` with stdout and stderr piped and waits for its readiness line
/// (`planning: started`: the Ctrl-C handler is installed and planning has begun); the child, its
/// stderr and what it said so far.
fn spawn_planning(
    args: &[&str],
) -> (std::process::Child, std::io::BufReader<std::process::ChildStderr>, String) {
    let mut child = common::spawn_contactplan(args, Path::new("."));
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let seen = wait_for_start(&mut stderr);
    (child, stderr, seen)
}

/// Reads stderr up to the line `planning: started`; everything read.
fn wait_for_start(stderr: &mut std::io::BufReader<std::process::ChildStderr>) -> String {
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "exited before planning started: {seen}");
        seen.push_str(&line);
        if line.starts_with("planning: started") {
            return seen;
        }
    }
}

/// Sends SIG`signal` (`INT`, `TERM`) to the child and waits for it; its output and the rest of
/// its stderr.
fn signal_and_wait(
    child: std::process::Child,
    mut stderr: std::io::BufReader<std::process::ChildStderr>,
    signal: &str,
) -> (std::process::Output, String) {
    let killed = std::process::Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let rest = std::thread::spawn(move || {
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
        rest
    });
    let out = child.wait_with_output().unwrap();
    (out, rest.join().unwrap())
}

#[test]
fn a_time_limit_and_ctrl_c_both_leave_a_finished_valid_log() {
    let log = tmp("time_limit.mcap");
    // A plan that ends without reaching the goal exits with code 3, its output complete.
    let out = Command::cargo_bin("contactplan")
        .unwrap()
        .args([
            "plan",
            "planar_hand",
            "--time-limit",
            "0.3",
            "--max-nodes",
            "1000000",
            "--max-iterations",
            "100000000",
            "--json",
            "--log",
            log.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "time_limit");
    check_log(&log, &PLAN_TOPICS);

    // Ctrl-C (SIGINT) and SIGTERM stop the run after the current iteration with a finished log.
    for signal in ["INT", "TERM"] {
        let log = tmp(&format!("interrupted-{signal}.mcap"));
        let args = [&LONG_HAND_PLAN[..], &["--json", "--log", log.to_str().unwrap()]].concat();
        let (child, stderr, seen) = spawn_planning(&args);
        let (out, rest) = signal_and_wait(child, stderr, signal);
        assert_eq!(out.status.code(), Some(3), "SIG{signal}, not reached: {seen}{rest}");
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["status"], "interrupted", "SIG{signal}");
        let r = check_log(&log, &PLAN_TOPICS);
        let stats = r.channels.iter().find(|c| c.topic == "/stats").unwrap();
        assert_eq!(stats.message_count, v["iterations"].as_u64().unwrap(), "SIG{signal}");
    }
}

fn fails(args: &[&str], expect: &[&str]) {
    let out = Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap();
    let code = out.status.code().unwrap();
    assert!(code != 0 && code != 101, "clean non-zero exit, got {code}");
    let err = String::from_utf8_lossy(&out.stderr);
    for e in expect {
        assert!(err.contains(e), "`{e}` missing from: {err}");
    }
}

#[test]
fn plan_rejects_bad_input_with_clear_errors() {
    fails(&["plan", "--goal", "0,-3,0", "--no-log"], &["--goal[1]", "-3", "outside the object bounds"]);
    fails(&["plan", "--goal", "0,-1", "--no-log"], &["--goal", "expected 3 values"]);
    fails(&["plan", "--start", "0,0,0,-0.55,0", "--no-log"], &["--start", "penetrates"]);
    fails(&["plan", "--start", "0,0,0,-0.7", "--no-log"], &["--start", "expected 5 values"]);
    fails(&["plan", "--start", "0,0,0,-9,0", "--no-log"], &["--start", "pusher_x", "joint limits"]);
    fails(&["plan", "--start", "0,0,nan,-0.7,0", "--no-log"], &["--start", "finite"]);
    let bad = tmp("bad_task.toml");
    std::fs::write(&bad, contactplan::task::PLANAR_PUSHING.replace("p_goal = 0.1", "p_gaol = 0.1")).unwrap();
    fails(&["plan", bad.to_str().unwrap(), "--no-log"], &["bad_task.toml", "unknown field `p_gaol`"]);
    std::fs::write(&bad, contactplan::task::PLANAR_PUSHING.replace("p_goal = 0.1", "p_goal = 1.5")).unwrap();
    fails(&["plan", bad.to_str().unwrap(), "--no-log"], &["planner.p_goal", "1.5"]);
    fails(&["plan", "--max-nodes", "0", "--no-log"], &["--max-nodes", "0"]);
}

#[test]
fn sample_json_plot_and_log() {
    let plot = tmp("sample.png");
    let log = tmp("sample.mcap");
    let args = [
        "sample",
        "--task",
        "planners/planar_pushing.toml",
        "--x",
        "0,0,0",
        "--goal",
        "2,0,0",
        "--method",
        "analytic",
        "--samples",
        "12",
        "--iterations",
        "200",
        "--best",
        "3",
        "--seed",
        "1",
        "--json",
    ];
    let mut with_out: Vec<&str> = args.to_vec();
    with_out.extend(["--plot", plot.to_str().unwrap(), "--log", log.to_str().unwrap()]);
    let v = json_of(&with_out);
    let best = v["best"].as_array().unwrap();
    assert_eq!(best.len(), 3);
    for b in best {
        assert_eq!(b["q"].as_array().unwrap().len(), 5);
        assert_eq!(b["u_r"].as_array().unwrap().len(), 2);
        assert!(b["cost"].as_f64().is_some() && b["metric_cost"].as_f64().is_some());
    }
    for m in ["metric", "initial_metric"] {
        assert!(v[m]["smoothed"].as_f64().is_some() && v[m]["exact"].as_f64().is_some(), "{m}");
    }
    assert!(v["metric"]["smoothed"].as_f64() < v["initial_metric"]["smoothed"].as_f64());
    assert!(v["time_s"].as_f64().unwrap() > 0.0);
    let png = std::fs::read(&plot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    check_log(
        &log,
        &[
            ("/sampler/robots", "foxglove.SceneUpdate"),
            ("/sampler/stats", "samplerstats.SamplerStats"),
            ("/log", "foxglove.Log"),
        ],
    );
    // Same seed, same output with one and two threads (timings aside).
    let strip = |mut v: Value| {
        for k in ["time_s", "sampler_time_s", "metric_time_s", "log"] {
            v.as_object_mut().unwrap().remove(k);
        }
        v
    };
    let mut one = args.to_vec();
    one.extend(["--threads", "1"]);
    let mut two = args.to_vec();
    two.extend(["--threads", "2"]);
    assert_eq!(strip(json_of(&one)), strip(json_of(&two)));
}

#[test]
fn metric_evaluates_the_output_of_sample() {
    let out = tmp("sample_for_metric.json");
    let v = json_of(&[
        "sample",
        "--x",
        "0,0,0",
        "--goal",
        "2,0,0",
        "--samples",
        "8",
        "--iterations",
        "100",
        "--best",
        "4",
        "--json",
    ]);
    std::fs::write(&out, serde_json::to_string(&v).unwrap()).unwrap();
    let m = json_of(&[
        "metric",
        "--x",
        "0,0,0",
        "--goal",
        "2,0,0",
        "--configs",
        out.to_str().unwrap(),
        "--best",
        "4",
        "--json",
    ]);
    assert_eq!(m["configs"].as_array().unwrap().len(), 4);
    assert!(
        (m["metric"]["smoothed"].as_f64().unwrap() - v["metric"]["smoothed"].as_f64().unwrap()).abs() < 1e-9
    );
    // Robot-only configurations work too.
    std::fs::write(&out, "[[-0.61, 0.0], [-1.5, 1.5]]").unwrap();
    let m = json_of(&[
        "metric",
        "--x",
        "0,0,0",
        "--goal",
        "2,0,0",
        "--configs",
        out.to_str().unwrap(),
        "--best",
        "1",
        "--json",
    ]);
    let c = m["configs"].as_array().unwrap();
    assert!(c[0]["cost_smoothed"].as_f64() < c[1]["cost_smoothed"].as_f64(), "touching beats far away");
    std::fs::write(&out, "[[0.1]]").unwrap();
    fails(&["metric", "--configs", out.to_str().unwrap()], &["configs[0]", "expected 5 values"]);
}

#[test]
fn landscape_writes_png_csv_and_json() {
    let png = tmp("land.png");
    let csv = tmp("land.csv");
    let v = json_of(&[
        "landscape",
        "--task",
        "planners/planar_pushing.toml",
        "--x",
        "0,0,0",
        "--goal",
        "2,0,0",
        "--method",
        "analytic",
        "--kappa",
        "100",
        "--resolution",
        "40",
        "--out",
        png.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["values"].as_array().unwrap().len(), 40);
    assert!(v["masked"].as_u64().unwrap() > 0);
    let min_at = v["min_at"].as_array().unwrap();
    assert!(min_at[0].as_f64().unwrap() < -0.5, "the valley is at the left face");
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 1 + 40 * 40);
    assert!(text.starts_with("pusher_x,pusher_y,cost"));
    let v = json_of(&[
        "landscape",
        "--task",
        "planar_hand",
        "--goal",
        "0,0.35,3.14159",
        "--axes",
        "right_j1,right_j2",
        "--resolution",
        "12",
        "--out",
        png.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["axes"][0], "right_j1");
    fails(&["landscape", "--axes", "pusher_x,nope", "--out", png.to_str().unwrap()], &["--axes", "nope"]);
}

#[test]
fn the_seeds_summary_explains_its_medians() {
    let out = Command::cargo_bin("contactplan")
        .unwrap()
        .args(["plan", "--goal", "-1.5,-1.5,1", "--seeds", "2", "--no-log", "--quiet"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap();
    assert!(last.starts_with("reached "), "{text}");
    assert!(!last.contains("(reached runs:") && !last.contains("interrupted"), "{last}");
    if out.status.code() == Some(0) {
        assert!(
            last.contains("reached 2/2; median nodes ") && last.contains("median time to goal"),
            "{last}"
        );
    } else {
        assert!(last.contains("no run reached") || last.contains("that reached"), "{last}");
    }
}

#[test]
fn an_interrupted_seeds_run_says_it_was_interrupted() {
    for json in [false, true] {
        let mut args = [&LONG_HAND_PLAN[..], &["--seeds", "20", "--no-log"]].concat();
        if json {
            args.push("--json");
        }
        let (child, stderr, seen) = spawn_planning(&args);
        let (out, rest) = signal_and_wait(child, stderr, "INT");
        assert_eq!(out.status.code(), Some(3), "{seen}{rest}");
        let stdout = String::from_utf8_lossy(&out.stdout);
        if json {
            let v: Value = serde_json::from_str(&stdout).unwrap();
            let s = &v["summary"];
            assert_eq!(
                (s["interrupted"].as_bool(), s["seeds_asked"].as_u64()),
                (Some(true), Some(20)),
                "{v}"
            );
            assert_eq!(s["seeds"].as_u64(), Some(1), "{v}");
        } else {
            let last = stdout.lines().last().unwrap();
            assert!(last.starts_with("interrupted after 1 of 20 runs; reached 0/1; "), "{stdout}");
        }
    }
}
