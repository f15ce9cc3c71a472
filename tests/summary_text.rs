//! The experiment summary's Markdown: counts in the singular for one ("1 run", "1 error"), and
//! the `-` of a statistic without runs explained in the notes.

use contactplan::experiment::summary::{Group, Stats, Summary, markdown};

fn stats(v: &[f64]) -> Option<Stats> {
    Some(Stats::of(v))
}

/// A planner summary of one run on one machine that did not reach the goal and ended in an
/// error.
fn one_failed_run() -> Summary {
    let group = Group {
        task: "t".into(),
        variant: "v".into(),
        runs: 1,
        succeeded: 0,
        errors: 1,
        success_rate: 0.0,
        time_s: Stats::of(&[]),
        nodes: stats(&[]),
        iterations: stats(&[]),
        regrasps: stats(&[]),
        final_distance: stats(&[]),
        packing_ratio: stats(&[]),
        curve: None,
        metric_smoothed: None,
        metric_exact: None,
        contact_fraction: None,
    };
    Summary {
        spec: "s".into(),
        kind: "planner".into(),
        runs: 1,
        git: vec!["abc".into()],
        machines: vec!["host (2 cores)".into()],
        groups: vec![group],
        failures: vec!["t/v/0: boom".into()],
    }
}

#[test]
fn counts_of_one_are_singular_and_a_dash_is_explained() {
    let md = markdown(&one_failed_run(), None, &[]);
    assert!(md.contains("1 run; git abc; machine host (2 cores)."), "{md}");
    assert!(md.contains("0/1 (0%) (1 error) | - |"), "{md}");
    assert!(!md.contains("1 runs") && !md.contains("1 errors"), "{md}");
    assert!(md.contains("`-`: no run to take it over"), "{md}");
    let mut two = one_failed_run();
    two.runs = 2;
    two.groups[0].errors = 2;
    two.machines.push("other (4 cores)".into());
    let md = markdown(&two, None, &[]);
    assert!(md.contains("2 runs; git abc; machines host (2 cores), other (4 cores)."), "{md}");
    assert!(md.contains("(2 errors)"), "{md}");
}
