//! `contactplan sample` and `contactplan metric` agree: one definition of the n-best metric (the
//! N lowest smoothed costs after the capped one-step command define it; the exact metric is on
//! the same N), the configurations `sample` writes are the ones that define the metric it
//! reports, and `metric` checks its inputs.

use assert_cmd::Command;
use serde_json::Value;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan-metric-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn output(args: &[&str]) -> std::process::Output {
    Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap()
}

fn stdout_of(args: &[&str]) -> String {
    let out = output(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn json_of(args: &[&str]) -> Value {
    serde_json::from_str(&stdout_of(args)).expect("one JSON object")
}

/// Runs `args` expecting failure; returns stderr.
fn fails(args: &[&str]) -> String {
    let out = output(args);
    assert!(!out.status.success(), "{args:?} succeeded: {}", String::from_utf8_lossy(&out.stdout));
    String::from_utf8(out.stderr).unwrap()
}

/// The issue's example.
const SAMPLE: &str =
    "sample --x 0,0,0 --goal 2,0,0 --method analytic --samples 50 --iterations 700 --best 5 --seed 1";
/// A short randomized run.
const RANDOMIZED: &str = "sample --x 0,0,0 --goal 2,0,0 --method randomized --samples 12 --iterations 20 \
                          --pairs 10 --best 4 --seed 3";

/// The words of `command`.
fn words(command: &str) -> Vec<&str> {
    command.split_whitespace().collect()
}

fn metric_args<'a>(file: &'a str, best: &'a str) -> Vec<&'a str> {
    vec!["metric", "--x", "0,0,0", "--goal", "2,0,0", "--configs", file, "--best", best]
}

/// Runs `sample` (`args`, ending in `--json`), writes its output to `name`, runs `metric` with
/// `--best best --json` on it; returns both outputs and the file.
fn sample_then_metric(args: &[&str], name: &str, best: &str) -> (Value, Value, PathBuf) {
    let text = stdout_of(args);
    let s: Value = serde_json::from_str(&text).unwrap();
    let file = tmp(name);
    std::fs::write(&file, &text).unwrap();
    let mut margs = metric_args(file.to_str().unwrap(), best);
    margs.push("--json");
    (s, json_of(&margs), file)
}

/// The issue's example: sample, then metric on its output.
#[test]
fn metric_on_the_output_of_sample_reproduces_its_numbers_exactly() {
    let mut args = words(SAMPLE);
    args.push("--json");
    let (s, m, file) = sample_then_metric(&args, "sample.json", "5");
    assert_eq!(s["metric"]["n"], 5);
    assert_eq!(m["metric"]["n"], 5);
    for k in ["smoothed", "exact"] {
        assert!(s["metric"][k].as_f64().is_some(), "{k}");
        assert_eq!(m["metric"][k], s["metric"][k], "{k}: metric and sample agree exactly");
    }
    // The written configurations define the reported metric: its mean is theirs, per config the
    // same costs as `metric` finds, and they are the lowest metric costs of the run.
    let best = s["best"].as_array().unwrap();
    let rows = m["configs"].as_array().unwrap();
    assert_eq!(best.len(), 5);
    assert_eq!(rows.len(), 5);
    for (b, r) in best.iter().zip(rows) {
        assert_eq!(b["q"], r["q"]);
        assert_eq!(b["metric_cost"], r["cost_smoothed"]);
        assert_eq!(b["metric_cost_exact"], r["cost_exact"]);
        assert_eq!(b["in_contact"], r["in_contact"]);
        assert_eq!(r["in_best"], true);
        assert!(b["cost"].as_f64().is_some(), "each written configuration carries its sampler cost");
    }
    let mean = |k: &str| best.iter().map(|b| b[k].as_f64().unwrap()).sum::<f64>() / 5.0;
    assert!((mean("metric_cost") - s["metric"]["smoothed"].as_f64().unwrap()).abs() < 1e-12);
    assert!((mean("metric_cost_exact") - s["metric"]["exact"].as_f64().unwrap()).abs() < 1e-12);
    // metric's own JSON is an input too, with the same result.
    let again = tmp("metric.json");
    std::fs::write(&again, m.to_string()).unwrap();
    let mut margs = metric_args(again.to_str().unwrap(), "5");
    margs.push("--json");
    assert_eq!(json_of(&margs)["metric"], m["metric"]);
    let costs: Vec<f64> = best.iter().map(|b| b["metric_cost"].as_f64().unwrap()).collect();
    assert!(costs.windows(2).all(|w| w[0] <= w[1]), "lowest first: {costs:?}");
    // The issue's numbers: the reported metric is no longer below every listed cost.
    assert!(costs[0] <= s["metric"]["smoothed"].as_f64().unwrap());
    // The text outputs print the same numbers.
    let sample_text = stdout_of(&words(SAMPLE));
    let metric_text = stdout_of(&metric_args(file.to_str().unwrap(), "5"));
    let fixed6 = format!("{:.6}", s["metric"]["smoothed"].as_f64().unwrap());
    let exact6 = format!("{:.6}", s["metric"]["exact"].as_f64().unwrap());
    let line = sample_text.lines().find(|l| l.starts_with("n-best metric (N = 5)")).expect(&sample_text);
    assert!(line.contains(&format!("final {fixed6}")) && line.ends_with(&exact6), "{line}");
    let line = metric_text.lines().find(|l| l.starts_with("n-best metric (N = 5)")).expect(&metric_text);
    assert!(line.contains(&format!("smoothed {fixed6}")) && line.contains(&exact6), "{line}");
    for c in &costs {
        assert!(sample_text.contains(&format!("metric {c:.6}")), "{c} listed in\n{sample_text}");
    }
}

#[test]
fn a_randomized_run_reproduces_too_and_shows_samples_out_of_contact() {
    let mut args = words(RANDOMIZED);
    args.push("--json");
    let (s, m, _) = sample_then_metric(&args, "randomized.json", "4");
    assert_eq!(m["metric"], s["metric"]);
    // Contact: each written sample is marked by its signed distance, and the summary counts all.
    let c = &s["contact"];
    let d = c["distance"].as_f64().unwrap();
    assert_eq!(d, 0.01, "the default contact distance");
    let (k, n) = (c["in_contact"].as_u64().unwrap(), c["samples"].as_u64().unwrap());
    assert_eq!(n, 12);
    assert_eq!(c["fraction"].as_f64().unwrap(), k as f64 / n as f64);
    let best = s["best"].as_array().unwrap();
    for b in best {
        let phi = b["signed_distance"].as_f64().unwrap();
        assert_eq!(b["in_contact"], phi <= d, "{b}");
    }
    assert!(k < n, "a short randomized run leaves samples out of contact");
    let best_in = best.iter().filter(|b| b["in_contact"] == true).count() as u64;
    assert_eq!(c["best_in_contact"].as_u64().unwrap(), best_in);
    // The text says so.
    let text = stdout_of(&args[..args.len() - 1]);
    assert!(text.contains("no contact ("), "{text}");
    assert!(
        text.contains(&format!("in contact (robot within 0.01 m of the object): {k} of 12 samples")),
        "{text}"
    );
}

#[test]
fn metric_refuses_more_best_than_configurations() {
    let file = tmp("four.json");
    std::fs::write(&file, "[[-1, 0], [-0.7, 0], [-1, 0.3], [-1.5, 1]]").unwrap();
    let f = file.to_str().unwrap();
    let err = fails(&metric_args(f, "10"));
    assert!(
        err.contains("N = 10") && err.contains("holds 4 configurations") && err.contains("--best 4"),
        "{err}"
    );
    // N = 4 is fine and the header says which N defines the metric.
    let text = stdout_of(&metric_args(f, "4"));
    assert!(text.contains("N = 4 lowest smoothed costs"), "{text}");
    assert_eq!(text.lines().filter(|l| l.starts_with('*')).count(), 4, "{text}");
    let text = stdout_of(&metric_args(f, "2"));
    assert_eq!(text.lines().filter(|l| l.starts_with('*')).count(), 2, "{text}");
    // Without --best, the task's N (5) is capped at the 4 configurations, and that is said.
    let out = output(&["metric", "--x", "0,0,0", "--goal", "2,0,0", "--configs", f, "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(m["metric"]["n"], 4, "{m}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("N = 4"));
}

/// Without --best, `metric` takes the N that `sample --json` recorded.
#[test]
fn metric_takes_the_n_recorded_by_sample() {
    let text = stdout_of(&words(&format!("{} --json", RANDOMIZED.replace("--best 4", "--best 3"))));
    let s: Value = serde_json::from_str(&text).unwrap();
    let file = tmp("recorded.json");
    std::fs::write(&file, &text).unwrap();
    let m = json_of(&[
        "metric",
        "--x",
        "0,0,0",
        "--goal",
        "2,0,0",
        "--configs",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(m["metric"]["n"], 3, "{m}");
    assert_eq!(m["metric"]["smoothed"], s["metric"]["smoothed"]);
}

#[test]
fn metric_rejects_configurations_outside_the_limits_or_in_penetration() {
    let file = tmp("bad.json");
    let f = file.to_str().unwrap();
    std::fs::write(&file, "[[-1, 0], [-5, 0]]").unwrap();
    let limits = fails(&metric_args(f, "1"));
    let err = &limits;
    assert!(
        err.contains("configs[1]") && err.contains("pusher_x = -5") && err.contains("joint limits [-3, 3]"),
        "{err}"
    );
    std::fs::write(&file, "[[-1, 0], [-0.55, 0]]").unwrap();
    let penetration = fails(&metric_args(f, "1"));
    let err = &penetration;
    assert!(err.contains("configs[1]") && err.contains("penetrate") && err.contains("-0.05 m"), "{err}");
    assert!(err.contains("box") && err.contains("pusher"), "{err}");
    // Full states are checked the same way.
    std::fs::write(&file, r#"{"configs": [{"q": [0, 0, 0, -0.55, 0]}]}"#).unwrap();
    let err = fails(&metric_args(f, "1"));
    assert!(err.contains("configs[0]") && err.contains("penetrate"), "{err}");
    for e in [&limits, &penetration, &err] {
        assert!(!e.contains("Some(") && !e.contains("[0.0,") && !e.contains("0.0500000"), "{e}");
    }
}

#[test]
fn a_configuration_touching_exactly_is_admissible() {
    let file = tmp("touch.json");
    std::fs::write(&file, "[[-0.6, 0], [-1, 0]]").unwrap();
    let mut args = metric_args(file.to_str().unwrap(), "1");
    args.push("--json");
    let m = json_of(&args);
    let rows = m["configs"].as_array().unwrap();
    assert_eq!(rows[0]["in_contact"], true);
    assert_eq!(rows[1]["in_contact"], false);
    assert_eq!(m["best_indices"], serde_json::json!([0]), "touching beats 0.4 m away");
}
