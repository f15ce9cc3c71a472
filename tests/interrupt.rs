//! Ctrl-C (SIGINT) and SIGTERM in the middle of `sample --log`, `plan --live --log`,
//! `refine --log`, `execute --log` and `experiment`: every MCAP log is finished (summary and
//! footer written) and valid, an interrupted refinement writes a trajectory that replays, an
//! interrupted execution reports and writes the steps it did, and an interrupted
//! experiment keeps only complete result lines and resumes with the missing runs.
//! (`plan` itself and `plan --live --no-log` are covered in tests/plan_cli.rs and tests/live.rs.)
//! Every test waits for the command's readiness line on stderr (the handler is installed before
//! it is printed), never a fixed time.

mod common;

use contactplan::log::{inspect, read_messages};
use serde_json::Value;
use std::collections::BTreeSet;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, Command, ExitStatus};

const SIGNALS: [&str; 2] = ["INT", "TERM"];

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("contactplan-interrupt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Starts `contactplan ARGS` with stdout and stderr piped.
fn spawn(args: &[&str], dir: &Path) -> (Child, BufReader<ChildStderr>) {
    let mut child = common::spawn_contactplan(args, dir);
    let stderr = BufReader::new(child.stderr.take().unwrap());
    (child, stderr)
}

/// Reads stderr lines until one starts with `prefix`; returns everything read so far.
fn wait_for_line(stderr: &mut BufReader<ChildStderr>, prefix: &str) -> String {
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        assert!(stderr.read_line(&mut line).unwrap() > 0, "the program ended before `{prefix}`:\n{seen}");
        seen.push_str(&line);
        if line.starts_with(prefix) {
            return seen;
        }
    }
}

fn signal(child: &Child, sig: &str) {
    let killed = Command::new("kill").args([&format!("-{sig}"), &child.id().to_string()]).status().unwrap();
    assert!(killed.success(), "kill -{sig}");
}

/// Waits for the child; returns its status, its stdout and the rest of its stderr.
fn finish(child: Child, mut stderr: BufReader<ChildStderr>) -> (ExitStatus, String, String) {
    let rest = std::thread::spawn(move || {
        let mut rest = String::new();
        stderr.read_to_string(&mut rest).unwrap();
        rest
    });
    let out = child.wait_with_output().unwrap();
    (out.status, String::from_utf8_lossy(&out.stdout).into_owned(), rest.join().unwrap())
}

/// The log is valid, finished (summary and footer present), has every topic with messages, and
/// every message decodes.
/// Runs `contactplan args` in `dir`, sends `SIG<sig>` once its stderr shows the readiness line
/// `ready`, and waits for it to end: its exit status, its stdout as JSON and its whole stderr.
fn interrupted(args: &[&str], dir: &Path, ready: &str, sig: &str) -> (ExitStatus, Value, String) {
    let (child, mut stderr) = spawn(args, dir);
    let seen = wait_for_line(&mut stderr, ready);
    signal(&child, sig);
    let (status, stdout, rest) = finish(child, stderr);
    let err = format!("{seen}{rest}");
    let v = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("SIG{sig}: {e}: {stdout}\n{err}"));
    (status, v, err)
}

fn check_finished_log(path: &Path, topics: &[&str]) -> contactplan::log::InspectReport {
    let r = inspect(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(r.is_valid(), "{}: {:?}", path.display(), r.problems);
    assert!(r.summary_present, "{}: the writer did not finish (no summary)", path.display());
    // The footer's magic closes a finished file.
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.ends_with(b"\x89MCAP0\r\n"), "{}: no closing magic", path.display());
    for topic in topics {
        let c = r.channels.iter().find(|c| c.topic == *topic).unwrap_or_else(|| panic!("{topic} missing"));
        assert!(c.message_count > 0, "{topic} is empty");
    }
    for m in read_messages(path).unwrap() {
        assert!(m.message.is_ok(), "{}: {:?}", m.topic, m.message.err());
    }
    r
}

const SAMPLER_TOPICS: [&str; 5] =
    ["/sampler/scene", "/sampler/robots", "/sampler/paths", "/sampler/stats", "/log"];
const PLAN_TOPICS: [&str; 5] = ["/tree", "/rollouts", "/scene", "/stats", "/log"];

#[test]
fn sample_with_a_log_finishes_its_run_and_its_log_on_sigint_and_sigterm() {
    let dir = scratch("sample");
    for sig in SIGNALS {
        let log = dir.join(format!("sample-{sig}.mcap"));
        // The planar pushing sampler at its task settings (50 samples x 700 iterations): long
        // enough that the signal arrives while it descends.
        let args = [
            "sample",
            "--seed",
            common::HAND_SEED,
            "--threads",
            "1",
            "--json",
            "--log",
            log.to_str().unwrap(),
        ];
        let (status, v, err) = interrupted(&args, &dir, "sampling: started", sig);
        // The sampler finishes its samples, then prints its results and writes the log.
        assert_eq!(status.code(), Some(0), "SIG{sig}: {err}");
        let samples = v["contact"]["samples"].as_u64().unwrap();
        assert_eq!(samples, 50, "SIG{sig}: every sample descended");
        assert_eq!(v["best"].as_array().unwrap().len(), 5);
        let r = check_finished_log(&log, &SAMPLER_TOPICS);
        assert!(r.metadata.contains(&"parameters".to_string()), "SIG{sig}: {:?}", r.metadata);
        assert!(err.contains(&format!("wrote {}", log.display())), "SIG{sig}: {err}");
    }
}

#[test]
fn plan_live_with_a_log_stops_with_a_finished_log_on_sigint_and_sigterm() {
    let dir = scratch("live");
    for sig in SIGNALS {
        let log = dir.join(format!("live-{sig}.mcap"));
        // Limits far beyond what is reached before the signal.
        let (status, v, err) = interrupted(
            &[
                "plan",
                "planar_hand",
                "--live",
                "127.0.0.1:0",
                "--max-nodes",
                "1000000",
                "--max-iterations",
                "100000000",
                "--time-limit",
                "600",
                "--json",
                "--log",
                log.to_str().unwrap(),
            ],
            &dir,
            "planning: started",
            sig,
        );
        assert!(err.contains("live view: ws://127.0.0.1:"), "the server runs: {err}");
        // Interrupted: not reached (exit 3); the server does not linger after the signal.
        assert_eq!(status.code(), Some(3), "SIG{sig}: {err}");
        assert_eq!(v["status"], "interrupted", "SIG{sig}");
        assert_eq!(v["log"], log.to_str().unwrap());
        let r = check_finished_log(&log, &PLAN_TOPICS);
        let stats = r.channels.iter().find(|c| c.topic == "/stats").unwrap();
        assert_eq!(stats.message_count, v["iterations"].as_u64().unwrap(), "SIG{sig}: one per iteration");
    }
}

#[test]
fn refine_stops_on_sigint_and_sigterm_and_writes_a_trajectory_that_replays_and_a_finished_log() {
    let dir = scratch("refine");
    let planned = dir.join("planned.json");
    // A planar hand path: its refinement takes seconds (eight passes), the signal arrives in the
    // first milliseconds after the readiness line.
    let (child, stderr) = spawn(&common::raw_hand_plan(planned.to_str().unwrap()), &dir);
    let (status, _, rest) = finish(child, stderr);
    assert!(status.success(), "{rest}");
    let task = contactplan::task::Task::builtin("planar_hand").unwrap();
    let original = contactplan::trajectory::Trajectory::read(&planned).unwrap();
    for sig in SIGNALS {
        let (log, out) = (dir.join(format!("refine-{sig}.mcap")), dir.join(format!("refined-{sig}.json")));
        let (planned, log, out) = (planned.to_str().unwrap(), log.to_str().unwrap(), out.to_str().unwrap());
        let args = ["refine", planned, "--json", "--log", log, "--trajectory", out];
        let (status, v, err) = interrupted(&args, &dir, "refining: started", sig);
        // Stopped at the next safe point, like an interrupted plan: exit code 3, status
        // `interrupted`, and the best result so far written whole.
        assert_eq!(status.code(), Some(3), "SIG{sig}: {err}");
        assert_eq!(v["status"], "interrupted", "SIG{sig}: {v}");
        assert!(err.contains("refine: interrupted"), "SIG{sig}: {err}");
        let refined = contactplan::trajectory::Trajectory::read(Path::new(out)).unwrap();
        refined.validate(&task.model).unwrap();
        let count =
            |t: &contactplan::trajectory::Trajectory| t.steps.iter().filter(|s| s.u.is_some()).count();
        // Its commands: the refined ones and the transition motions that replace its regrasps.
        let transition_steps = v["transitions"]["steps"].as_u64().unwrap() as usize;
        assert_eq!(
            v["steps_after"].as_u64().unwrap() as usize + transition_steps,
            count(&refined),
            "SIG{sig}"
        );
        // The trajectory written is one that completed (a pass, or the original): it replays
        // bit for bit under the exact step and ends no farther from the goal.
        let mut sim = contactplan::dynamics::Simulator::new(&task.model, task.dynamics.clone());
        assert_eq!(refined.replay_error(&mut sim), 0.0, "SIG{sig}: bit for bit");
        assert!(
            v["final_distance_after"].as_f64().unwrap() <= v["final_distance_before"].as_f64().unwrap(),
            "SIG{sig}: {v}"
        );
        if v["passes"] == 0 {
            // (written with transition motions in place of its regrasps)
            assert_eq!(
                count(&refined),
                count(&original) + transition_steps,
                "SIG{sig}: no pass completed: the original"
            );
        }
        let r = check_finished_log(Path::new(log), &["/scene", "/tree", "/log"]);
        assert!(r.metadata.contains(&"parameters".to_string()), "SIG{sig}: {:?}", r.metadata);
    }
}

#[test]
fn execute_stops_on_sigint_and_sigterm_with_its_report_states_and_a_finished_log() {
    let dir = scratch("execute");
    let planned = dir.join("planned.json");
    let (child, stderr) = spawn(
        &[
            "plan",
            "planar_hand",
            "--seed",
            common::HAND_SEED,
            "--no-log",
            "-q",
            "--trajectory",
            planned.to_str().unwrap(),
        ],
        &dir,
    );
    let (status, _, rest) = finish(child, stderr);
    assert!(status.success(), "{rest}");
    let task = contactplan::task::Task::builtin("planar_hand").unwrap();
    let total = contactplan::trajectory::Trajectory::read(&planned).unwrap().steps.len();
    for sig in SIGNALS {
        let (log, states) =
            (dir.join(format!("execute-{sig}.mcap")), dir.join(format!("executed-{sig}.csv")));
        let (planned, log, states) =
            (planned.to_str().unwrap(), log.to_str().unwrap(), states.to_str().unwrap());
        // 10^4 second-order steps per trajectory step: seconds for the whole trajectory, the
        // signal arrives in the first milliseconds after the readiness line.
        let args = ["execute", planned, "--json", "--dt", "0.00001", "--log", log, "--states", states];
        let (status, v, err) = interrupted(&args, &dir, "executing: started", sig);
        assert_eq!(status.code(), Some(3), "SIG{sig}: {err}");
        assert_eq!(v["status"], "interrupted", "SIG{sig}: {v}");
        assert!(err.contains("execute: interrupted"), "SIG{sig}: {err}");
        // The executed states written: the first ones of the trajectory, a valid trajectory.
        let executed = contactplan::trajectory::Trajectory::read(Path::new(states)).unwrap();
        executed.validate(&task.model).unwrap();
        assert!(executed.steps.len() < total, "SIG{sig}: {} of {total} steps", executed.steps.len());
        let r = check_finished_log(Path::new(log), &["/scene", "/tree", "/log"]);
        assert!(r.metadata.contains(&"parameters".to_string()), "SIG{sig}: {:?}", r.metadata);
    }
}

#[test]
fn plan_refine_stops_its_refinement_on_sigint_and_writes_a_trajectory_that_replays() {
    let dir = scratch("plan-refine");
    let task = contactplan::task::Task::builtin("planar_hand").unwrap();
    let out = dir.join("refined.json");
    let args = [
        "plan",
        "planar_hand",
        "--seed",
        common::HAND_SEED,
        "--refine",
        "--no-log",
        "--json",
        "--trajectory",
        out.to_str().unwrap(),
    ];
    // The plan reaches in a second or so; the signal arrives right after the refinement starts.
    let (status, v, err) = interrupted(&args, &dir, "refining: started", "INT");
    assert_eq!(status.code(), Some(3), "{err}");
    assert_eq!(v["status"], "reached", "{v}");
    assert_eq!(v["refine"]["status"], "interrupted", "{v}");
    assert!(err.contains("refine: interrupted"), "{err}");
    let refined = contactplan::trajectory::Trajectory::read(&out).unwrap();
    refined.validate(&task.model).unwrap();
    let mut sim = contactplan::dynamics::Simulator::new(&task.model, task.dynamics.clone());
    assert_eq!(refined.replay_error(&mut sim), 0.0, "bit for bit");
}

/// Two fast pushing runs, then two planar hand runs that each plan for one second (a time
/// limit, so that the signal finds one of them running however fast the machine is).
const SPEC: &str = r#"
name = "interrupt"
kind = "planner"
seeds = [0, 1]

[[tasks]]
task = "planar_pushing"
name = "fast"
planner.max_nodes = 100

[[tasks]]
task = "planar_hand"
name = "slow"
planner.max_nodes = 1000000
planner.max_iterations = 100000000
planner.time_limit = 1.0

[[variants]]
name = "none"
planner.regrasp = "none"
"#;

/// The rows of a results file: every line complete (the file ends with a newline) and a row.
fn complete_rows(path: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.is_empty() || text.ends_with('\n'), "a cut-off last line: {text}");
    text.lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap_or_else(|e| panic!("not a complete row ({e}): {l}")))
        .collect()
}

fn ids(rows: &[Value]) -> Vec<String> {
    rows.iter().map(|r| r["id"].as_str().unwrap().to_string()).collect()
}

#[test]
fn an_experiment_interrupted_by_sigint_or_sigterm_keeps_complete_rows_and_resumes() {
    let dir = scratch("experiment");
    std::fs::write(dir.join("spec.toml"), SPEC).unwrap();
    let spec = contactplan::experiment::Spec::load(&dir.join("spec.toml")).unwrap();
    let grid: BTreeSet<String> =
        contactplan::experiment::enumerate(&spec).into_iter().map(|k| k.id).collect();
    assert_eq!(grid.len(), 4, "{grid:?}");
    for sig in SIGNALS {
        let out = format!("out-{sig}");
        let args = ["experiment", "spec.toml", "--out", &out, "--threads", "1"];
        let (child, mut stderr) = spawn(&args, &dir);
        let mut seen = wait_for_line(&mut stderr, "experiment: started");
        // One thread runs the grid in order: after the last fast run, a slow one is running.
        seen.push_str(&wait_for_line(&mut stderr, "run fast/none/1:"));
        signal(&child, sig);
        let (status, _, rest) = finish(child, stderr);
        // Documented (README, Resume): the runs in progress stop unrecorded, exit code 1.
        assert_eq!(status.code(), Some(1), "SIG{sig}: {seen}{rest}");
        assert!(rest.contains("interrupted:") && rest.contains("run the same command again"), "{rest}");
        let results = dir.join(&out).join("results.jsonl");
        let first = complete_rows(&results);
        let first_ids = ids(&first);
        assert!(first.len() >= 2 && first.len() < grid.len(), "SIG{sig}: {first_ids:?}");
        assert!(first_ids.iter().all(|id| grid.contains(id)));
        assert!(first.iter().all(|r| r["status"] != "interrupted" && r["status"] != "error"), "{first:?}");

        // The same command again runs only the missing runs and ends with the whole grid.
        let (child, stderr) = spawn(&args, &dir);
        let (status, _, rest) = finish(child, stderr);
        assert!(status.success(), "SIG{sig}, resumed: {rest}");
        let missing = grid.len() - first.len();
        let want =
            format!("{} runs, {} already recorded, {missing} run now (0 failed)", grid.len(), first.len());
        assert!(rest.contains(&want), "SIG{sig}: `{want}` missing: {rest}");
        let all = complete_rows(&results);
        let all_ids = ids(&all);
        assert_eq!(all.len(), grid.len(), "SIG{sig}: each run once: {all_ids:?}");
        assert_eq!(all_ids.iter().cloned().collect::<BTreeSet<_>>(), grid, "SIG{sig}");
        // The rows of the first invocation are kept as they were, in front.
        assert_eq!(all[..first.len()], first[..], "SIG{sig}");
        let summary: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(&out).join("summary.json")).unwrap())
                .unwrap();
        assert!(summary.to_string().contains("\"fast\"") && summary.to_string().contains("\"slow\""));
    }
}
