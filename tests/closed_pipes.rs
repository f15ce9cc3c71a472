//! A closed stdout or stderr (`contactplan plan ... 2>&1 | head -4`, a reader that stops) is no
//! error: the command does not panic, finishes its work (its MCAP log is finished and valid) and
//! exits with its usual code (0, or 3 for a plan that did not reach).
//!
//! Each test spawns the binary with the stream piped and drops the reading end at once, before the
//! child writes anything, so that every write to it fails with a broken pipe.

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};

/// Which of the child's output streams are closed.
#[derive(Clone, Copy, Debug)]
enum Closed {
    Stdout,
    Stderr,
    Both,
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("closed_pipes").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `contactplan ARGS` in `dir` with the `closed` streams' readers dropped at once; the exit
/// code and what the open stream (if any) said.
fn run_closed(args: &[&str], dir: &Path, closed: Closed) -> (Option<i32>, String) {
    let mut child = common::spawn_contactplan(args, dir);
    let (stdout, stderr) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let mut open: Option<Box<dyn Read>> = match closed {
        Closed::Stdout => {
            drop(stdout);
            Some(Box::new(stderr))
        }
        Closed::Stderr => {
            drop(stderr);
            Some(Box::new(stdout))
        }
        Closed::Both => {
            drop((stdout, stderr));
            None
        }
    };
    let mut said = String::new();
    if let Some(r) = open.as_mut() {
        r.read_to_string(&mut said).unwrap();
    }
    let status = child.wait().unwrap();
    (status.code(), said)
}

/// The log is a finished MCAP file that mcap's own reader reads whole: a summary with the
/// statistics, every message readable.
fn assert_finished_mcap(path: &Path, what: &str) {
    let buf = std::fs::read(path).unwrap_or_else(|e| panic!("{what}: no log {}: {e}", path.display()));
    let summary = mcap::Summary::read(&buf).unwrap().unwrap_or_else(|| panic!("{what}: no summary section"));
    let stats = summary.stats.as_ref().expect("statistics");
    let messages: Vec<_> = mcap::MessageStream::new(&buf).unwrap().collect::<Result<_, _>>().unwrap();
    let messages = messages.len();
    assert!(messages > 0 && messages as u64 == stats.message_count, "{what}: {messages} messages, {stats:?}");
    let r = contactplan::log::inspect(path).unwrap();
    assert!(r.is_valid() && r.summary_present, "{what}: {:?}", r.problems);
}

#[test]
fn plan_with_a_closed_stdout_or_stderr_finishes_its_log_and_exits_normally() {
    let dir = scratch("plan");
    for closed in [Closed::Stdout, Closed::Stderr, Closed::Both] {
        for json in [false, true] {
            let what = format!("{closed:?} closed, json {json}");
            let log = dir.join(format!("plan-{closed:?}-{json}.mcap"));
            let _ = std::fs::remove_file(&log);
            let mut args = vec!["plan", "--seed", "1", "--log", log.to_str().unwrap()];
            if json {
                args.push("--json");
            }
            let (code, said) = run_closed(&args, &dir, closed);
            // The default pushing plan reaches its goal: the usual exit code 0, not 101 (a
            // panic) nor 1.
            assert_eq!(code, Some(0), "{what}: {said}");
            assert!(!said.contains("panicked") && !said.contains("Broken pipe"), "{what}: {said}");
            match closed {
                Closed::Stdout => assert!(said.contains("wrote "), "{what}: stderr {said}"),
                Closed::Stderr if !json => assert!(said.contains("log: "), "{what}: stdout {said}"),
                _ => {}
            }
            assert_finished_mcap(&log, &what);
        }
    }
}

#[test]
fn a_plan_that_does_not_reach_keeps_exit_code_3_with_closed_streams() {
    let dir = scratch("not-reached");
    let log = dir.join("limit.mcap");
    let args = ["plan", "planar_hand", "--max-nodes", "30", "--log", log.to_str().unwrap()];
    for closed in [Closed::Stdout, Closed::Stderr, Closed::Both] {
        let _ = std::fs::remove_file(&log);
        let (code, said) = run_closed(&args, &dir, closed);
        assert_eq!(code, Some(3), "{closed:?}: {said}");
        assert!(!said.contains("panicked"), "{closed:?}: {said}");
        assert_finished_mcap(&log, &format!("{closed:?}"));
    }
}

#[test]
fn step_and_inspect_with_closed_streams_exit_normally() {
    let dir = scratch("quick");
    let log = dir.join("p.mcap");
    let (code, _) = run_closed(&["plan", "--no-log", "--quiet"], &dir, Closed::Both);
    assert_eq!(code, Some(0));
    let (code, said) = run_closed(&["plan", "--log", log.to_str().unwrap(), "--json"], &dir, Closed::Stdout);
    assert_eq!(code, Some(0), "{said}");
    let step = ["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0.05", "--gradients", "--json"];
    let inspect = ["inspect", log.to_str().unwrap()];
    for args in [&step[..], &inspect[..]] {
        for closed in [Closed::Stdout, Closed::Stderr, Closed::Both] {
            let (code, said) = run_closed(args, &dir, closed);
            assert_eq!(code, Some(0), "{args:?} {closed:?}: {said}");
            assert!(!said.contains("panicked"), "{args:?} {closed:?}: {said}");
        }
    }
    // A bad input keeps its code 2 when its error cannot be printed.
    let (code, _) = run_closed(&["step", "--q", "0,0", "--u", "0,0"], &dir, Closed::Stderr);
    assert_eq!(code, Some(2));
}
