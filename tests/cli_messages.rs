//! What a user reads: every command with good and bad input prints no Rust debug formatting,
//! exits with the documented code, names the flag of a bad value (negative numbers after a space
//! included), checks every output before any work, and says each OS error once.
//!
//! Flags are enumerated from each subcommand's `--help`, so a new flag is covered automatically.

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Instant;

const SUBCOMMANDS: [&str; 9] =
    ["plan", "sample", "metric", "landscape", "step", "bench", "inspect", "experiment", "figures"];

/// A fresh, empty scratch folder.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_messages").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::cargo_bin("contactplan").unwrap().current_dir(dir).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// No Rust debug formatting and no panic anywhere in the output.
fn assert_readable(args: &[&str], o: &Output) {
    let t = text(o);
    for bad in ["Some(", "None", "Os {", "Error(", "panicked", "RUST_BACKTRACE"] {
        assert!(!t.contains(bad), "`{bad}` in the output of {args:?}:\n{t}");
    }
}

fn expect(dir: &Path, args: &[&str], code: i32) -> Output {
    let o = run_in(dir, args);
    assert_readable(args, &o);
    assert_eq!(o.status.code(), Some(code), "{args:?}:\n{}", text(&o));
    o
}

/// One option of a `--help` page: its long name, whether it takes a value, and its description.
struct Flag {
    name: String,
    takes_value: bool,
    help: String,
}

/// The options of `contactplan <sub> --help` (the arguments section is not included).
fn flags(sub: &str) -> Vec<Flag> {
    let o = Command::cargo_bin("contactplan").unwrap().args([sub, "--help"]).output().unwrap();
    assert!(o.status.success());
    let page = String::from_utf8(o.stdout).unwrap();
    let options = page.split("Options:").nth(1).expect("an options section");
    let mut out: Vec<Flag> = Vec::new();
    for line in options.lines() {
        let t = line.trim_start();
        // `-q, --quiet`: skip the short form.
        let short = t.len() > 4 && t.starts_with('-') && !t.starts_with("--") && &t[2..4] == ", ";
        let start = if short { &t[4..] } else { t };
        if let Some(rest) = start.strip_prefix("--")
            && line.starts_with("  ")
        {
            let name: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '-').collect();
            let after = &rest[name.len()..];
            let takes_value = after.starts_with(" <") || after.starts_with(" [<");
            let help = after.trim_start_matches(|c| c != ' ').trim().to_string();
            out.push(Flag { name, takes_value, help });
        } else if let Some(f) = out.last_mut() {
            f.help.push(' ');
            f.help.push_str(line.trim());
        }
    }
    out
}

/// The arguments a subcommand needs besides the flag under test, with a task file that does not
/// exist, so that the command stops right after parsing and checking (nothing is computed).
fn stopper(sub: &str, flag: &str) -> Vec<&'static str> {
    let mut v: Vec<&str> = match sub {
        "plan" => vec!["/nonexistent/task.toml"],
        "inspect" => vec!["/nonexistent/log.mcap"],
        "experiment" if flag != "summarize" => vec!["/nonexistent/spec.toml"],
        "figures" if flag != "out" => vec!["--out", "/nonexistent/figures"],
        // `--out` is created when missing: an unknown figure stops the command before that.
        "figures" => vec!["--only", "fig99"],
        _ => vec![],
    };
    if !["plan", "inspect", "experiment", "figures"].contains(&sub) && flag != "task" {
        v.extend(["--task", "/nonexistent/task.toml"]);
    }
    match sub {
        "step" => {
            if flag != "q" {
                v.extend(["--q", "0"]);
            }
            if flag != "u" {
                v.extend(["--u", "0"]);
            }
        }
        "metric" if flag != "configs" => v.extend(["--configs", "configs.json"]),
        "landscape" if flag != "out" => v.extend(["--out", "land.png"]),
        _ => {}
    }
    v
}

#[test]
fn help_lists_the_exit_codes_and_the_readme_too() {
    let o = Command::cargo_bin("contactplan").unwrap().arg("--help").output().unwrap();
    let help = String::from_utf8(o.stdout).unwrap();
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let section = readme.split("## Exit codes").nth(1).expect("README has an `Exit codes` section");
    assert!(help.contains("Exit codes:"), "{help}");
    for code in ["0", "1", "2", "3"] {
        assert!(
            help.lines().any(|l| l.trim_start().starts_with(&format!("{code}  "))),
            "code {code}: {help}"
        );
        assert!(section.contains(&format!("| {code} |")), "README lacks exit code {code}");
    }
}

#[test]
fn help_shows_the_default_of_every_flag() {
    for sub in SUBCOMMANDS {
        let fl = flags(sub);
        assert!(fl.len() >= 2, "{sub}: {} flags found", fl.len());
        for f in fl.iter().filter(|f| f.takes_value) {
            assert!(
                f.help.contains("default") || f.help.contains("(required)"),
                "{sub} --{}: no default in its help: {}",
                f.name,
                f.help
            );
        }
    }
    let land = flags("landscape");
    let method = land.iter().find(|f| f.name == "method").unwrap();
    assert!(
        method.help.contains("Cost of each cell") && !method.help.contains("estimator"),
        "{}",
        method.help
    );
}

#[test]
fn negative_numbers_after_a_space_parse_for_every_flag() {
    let dir = scratch("negative");
    let mut tried = 0;
    for sub in SUBCOMMANDS {
        for f in flags(sub).iter().filter(|f| f.takes_value) {
            let flag = format!("--{}", f.name);
            let mut args = vec![sub, flag.as_str(), "-1"];
            args.extend(stopper(sub, &f.name));
            let o = run_in(&dir, &args);
            assert_readable(&args, &o);
            let err = String::from_utf8_lossy(&o.stderr);
            for parser_error in ["unexpected argument '-1'", "a value is required", "tip: to pass '-1'"] {
                assert!(!err.contains(parser_error), "{args:?}: {err}");
            }
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            tried += 1;
        }
    }
    assert!(tried >= 40, "only {tried} flags");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "nothing is created");
    // And they reach the range checks, with the flag named.
    for (args, needle) in [
        (&["plan", "--time-limit", "-1", "--no-log"][..], "--time-limit"),
        (&["plan", "--max-nodes", "-1", "--no-log"][..], "--max-nodes"),
        (&["sample", "--kappa", "-1"][..], "--kappa"),
        (&["sample", "--samples", "-5"][..], "--samples"),
        (&["metric", "--configs", "x.json", "--u-max", "-1"][..], "x.json"),
        (&["landscape", "--out", "l.png", "--kappa", "-1"][..], "--kappa"),
        (&["landscape", "--out", "l.png", "--resolution", "-3"][..], "--resolution"),
        (&["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0", "--kappa", "-1"][..], "--kappa"),
        (&["bench", "--rounds", "-1"][..], "--rounds"),
    ] {
        let o = expect(&dir, args, 2);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "nothing is created");
}

#[test]
fn every_output_flag_into_a_missing_folder_fails_at_once_and_creates_nothing() {
    let dir = scratch("missing-folder");
    let missing = dir.join("no").join("such");
    // Each command with settings that would compute for seconds: a late check would show.
    let long: [(&str, Vec<&str>); 3] = [
        ("plan", vec!["plan", "planar_hand", "--max-nodes", "100000", "--max-iterations", "10000000"]),
        ("sample", vec!["sample", "--method", "randomized", "--samples", "400", "--iterations", "400"]),
        (
            "landscape",
            vec!["landscape", "--method", "randomized", "--resolution", "300", "--out", "land.png"],
        ),
    ];
    let mut checked = Vec::new();
    for (sub, base) in &long {
        // Output flags are the ones whose help says the folder must exist.
        for f in flags(sub).iter().filter(|f| f.help.contains("its folder must exist")) {
            let flag = format!("--{}", f.name);
            let target = missing.join(format!("x.{}", f.name));
            let target_s = target.to_str().unwrap().to_string();
            let mut args: Vec<&str> =
                base.iter().copied().filter(|a| *a != "land.png" || f.name != "out").collect();
            if f.name == "out" {
                args.retain(|a| *a != "--out");
            }
            args.extend([flag.as_str(), target_s.as_str()]);
            let t = Instant::now();
            let o = expect(&dir, &args, 2);
            let secs = t.elapsed().as_secs_f64();
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(secs < 0.5, "{args:?}: failed after {secs} s, not before the work");
            assert!(
                err.contains(&flag) && err.contains(&target_s),
                "{args:?}: names the flag and path: {err}"
            );
            assert!(!missing.exists() && !dir.join("no").exists(), "{args:?} created a folder");
            assert!(!dir.join("logs").exists() && !dir.join("land.png").exists(), "{args:?} wrote something");
            checked.push(format!("{sub} {flag}"));
        }
    }
    for want in [
        "plan --log",
        "plan --trajectory",
        "sample --log",
        "sample --plot",
        "landscape --out",
        "landscape --csv",
    ] {
        assert!(checked.contains(&want.to_string()), "{want} not checked: {checked:?}");
    }
}

#[test]
fn a_misspelled_built_in_task_gets_a_suggestion() {
    let dir = scratch("did-you-mean");
    for args in [&["plan", "planar_pushin"][..], &["sample", "--task", "planar_hnad"][..]] {
        let o = expect(&dir, args, 2);
        let err = String::from_utf8_lossy(&o.stderr);
        let want = if args[1] == "plan" || args.len() == 2 { "planar_pushing" } else { "planar_hand" };
        assert!(err.contains(&format!("did you mean {want}?")), "{err}");
        assert!(err.contains("built-in tasks: planar_pushing, planar_hand"), "{err}");
    }
}

#[test]
fn os_errors_are_said_once() {
    let dir = scratch("os-error");
    let o = expect(&dir, &["plan", "missing.toml"], 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("missing.toml"), "{err}");
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
    let o = expect(&dir, &["metric", "--configs", "missing.json"], 2);
    assert_eq!(String::from_utf8_lossy(&o.stderr).matches("os error 2").count(), 1);
}

#[test]
fn start_errors_name_the_file_the_pair_and_a_fix() {
    let dir = scratch("start");
    let task = dir.join("pen.toml");
    let text = contactplan::task::PLANAR_PUSHING
        .replace("start = [0.0, 0.0, 0.0, -0.7, 0.0]", "start = [0.0, 0.0, 0.0, -0.55, 0.0]");
    std::fs::write(&task, text).unwrap();
    let o = expect(&dir, &["plan", task.to_str().unwrap(), "--no-log"], 2);
    let err = String::from_utf8_lossy(&o.stderr);
    for want in ["pen.toml", "query.start", "box - pusher", "fix:"] {
        assert!(err.contains(want), "`{want}` missing: {err}");
    }
}

/// A matrix of good and bad commands: readable output and the documented exit code.
#[test]
fn commands_good_and_bad_print_no_debug_formatting_and_exit_as_documented() {
    let dir = scratch("matrix");
    let d = |p: &str| dir.join(p).to_str().unwrap().to_string();
    let (log, configs) = (d("plan.mcap"), d("configs.json"));
    // Good runs.
    expect(&dir, &["plan", "--log", &log], 0);
    expect(&dir, &["plan", "--no-log", "--json"], 0);
    expect(&dir, &["plan", "--no-log", "--seeds", "2"], 0);
    let o = expect(&dir, &["plan", "--no-log", "--max-nodes", "3"], 3);
    assert!(String::from_utf8_lossy(&o.stderr).contains("not reached"));
    let sample = ["sample", "--samples", "8", "--iterations", "20", "--best", "3"];
    expect(&dir, &sample, 0);
    let o = expect(&dir, &[&sample[..], &["--json"]].concat(), 0);
    std::fs::write(&configs, &o.stdout).unwrap();
    expect(&dir, &["metric", "--configs", &configs, "--best", "3"], 0);
    expect(&dir, &["metric", "--configs", &configs, "--best", "3", "--json"], 0);
    expect(
        &dir,
        &["landscape", "--resolution", "8", "--out", &d("l.png"), "--csv", &d("l.csv"), "--json"],
        0,
    );
    expect(&dir, &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0.05", "--gradients"], 0);
    expect(&dir, &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0.05", "--mode", "exact", "--json"], 0);
    expect(&dir, &["bench", "--rounds", "3", "--task", "planar_pushing"], 0);
    let o = expect(&dir, &["inspect", &log], 0);
    assert!(String::from_utf8_lossy(&o.stdout).contains("verdict   valid"));
    let o = expect(&dir, &["inspect", &log, "--json"], 0);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["units"]["start_time"], "ns (MCAP log time)");
    // Bad input: exit 2.
    let bad: &[&[&str]] = &[
        &["plan", "--seed", "abc"],
        &["plan", "--goal", "0,-3,0", "--no-log"],
        &["plan", "--goal", "0,-1", "--no-log"],
        &["plan", "--start", "0,0,0,-9,0", "--no-log"],
        &["plan", "--regrasp", "sideways"],
        &["plan", "--live", "nonsense", "--no-log"],
        &["plan", "--frobnicate"],
        &["sample", "--x", "1,2", "--task", "planar_pushing"],
        &["sample", "--best", "0"],
        &["sample", "--threads", "0", "--samples", "2", "--iterations", "2"],
        &["metric", "--configs", "missing.json"],
        &["metric", "--configs", &log],
        &["landscape", "--out", "l.png", "--resolution", "1"],
        &["landscape", "--out", "l.png", "--axes", "pusher_x,nowhere"],
        &["step", "--q", "0,0,0", "--u", "0,0"],
        &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,nan"],
        &["bench", "--rounds", "2"],
        &["inspect", "missing.mcap"],
        &["nonsense"],
    ];
    for args in bad {
        let o = expect(&dir, args, 2);
        assert!(String::from_utf8_lossy(&o.stderr).contains("error"), "{args:?}");
    }
    // A log that is not MCAP: the check fails (exit 1).
    expect(&dir, &["inspect", &configs], 1);
    // Help and version are not errors.
    for args in [&["--help"][..], &["plan", "--help"], &["--version"]] {
        expect(&dir, args, 0);
    }
}

#[test]
fn quiet_runs_print_results_only() {
    let dir = scratch("quiet");
    let o = expect(&dir, &["plan", "--quiet"], 0);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("planning: started") && !err.contains("layout"), "{err}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("reached"));
    // Without --quiet the log hint names the layout by an absolute path.
    let o = expect(&dir, &["plan"], 0);
    let err = String::from_utf8_lossy(&o.stderr);
    let layout = Path::new(env!("CARGO_MANIFEST_DIR")).join("planners").join("foxglove_layout.json");
    assert!(layout.is_file() && err.contains(layout.to_str().unwrap()), "{err}");
    assert!(err.contains("wrote logs/planar_pushing-0.mcap"), "every written file is said: {err}");
}

#[test]
fn bench_explains_its_columns() {
    let o = Command::cargo_bin("contactplan")
        .unwrap()
        .args(["bench", "--rounds", "3", "--task", "planar_pushing"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("in microseconds") && out.contains("median (us)") && out.contains("iterations:"),
        "{out}"
    );
}

#[test]
fn a_default_log_folder_that_cannot_be_made_is_named_as_the_default_not_as_a_flag() {
    let dir = scratch("default-log-folder");
    std::fs::write(dir.join("logs"), "a file where the log folder would be").unwrap();
    let o = expect(&dir, &["plan"], 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("the default log folder logs") && err.contains("is not a folder"), "{err}");
    assert!(err.contains("give --log PATH, or --no-log") && !err.contains("--log logs"), "{err}");
    // The way out it names works.
    expect(&dir, &["plan", "--no-log", "--quiet"], 0);
}

#[test]
fn sample_takes_no_log_as_plan_does() {
    let dir = scratch("sample-no-log");
    let args = ["sample", "--no-log", "--samples", "2", "--iterations", "2", "--best", "1", "--json"];
    let o = expect(&dir, &args, 0);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["log"].is_null(), "{v}");
    let o = expect(&dir, &["sample", "--no-log", "--log", "x.mcap"], 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--no-log") && err.contains("--log"), "{err}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "nothing is written");
    // plan's conflicts the same way.
    expect(&dir, &["plan", "--no-log", "--log", "x.mcap"], 2);
}

#[test]
fn goal_orientations_are_checked_against_the_object_bounds() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let task = "planners/allegro_hand_ball.toml";
    let bad = "1.0,0,3,-0.081,0.001,0.071";
    let hand: String = {
        let t = contactplan::task::Task::load(&root.join(task)).unwrap();
        // The hand opened to its lower joint limits: admissible, away from the ball.
        let robot: Vec<String> = t.model.robot_limits().iter().map(|l| l[0].to_string()).collect();
        format!("[[{}]]", robot.join(","))
    };
    let dir = scratch("goal-rpy");
    std::fs::write(dir.join("configs.json"), hand).unwrap();
    let configs = dir.join("configs.json");
    let configs = configs.to_str().unwrap();
    let commands: [Vec<&str>; 4] = [
        vec!["plan", task, "--no-log", "--goal-rpy", bad],
        vec!["sample", "--task", task, "--goal-rpy", bad],
        vec!["metric", "--task", task, "--configs", configs, "--goal-rpy", bad],
        vec!["landscape", "--task", task, "--out", "x.png", "--goal-rpy", bad],
    ];
    for args in &commands {
        let o = expect(root, args, 2);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--goal-rpy") && err.contains("roll = 1"), "{args:?}: {err}");
        assert!(err.contains("outside the object bounds [-0.1, 0.1]"), "{args:?}: {err}");
    }
    let o = expect(root, &["plan", task, "--no-log", "--goal-rpy", "0,-0.2,3,-0.081,0.001,0.071"], 2);
    assert!(String::from_utf8_lossy(&o.stderr).contains("pitch = -0.2"));
    // The shipped goal (yaw pi) given as roll, pitch, yaw is accepted.
    let ok = ["sample", "--task", task, "--goal-rpy", "0,0,3.14159,-0.081,0.001,0.071"];
    let o = expect(
        root,
        &[&ok[..], &["--samples", "1", "--iterations", "1", "--best", "1", "--json"]].concat(),
        0,
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["goal"][3].as_f64().unwrap() - 1.0).abs() < 1e-5, "{v}");
}

#[test]
fn a_shipped_task_named_as_a_built_in_one_points_to_its_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (given, want) in [("allegro_hand_ball", "allegro_hand_ball"), ("planar_bimanul", "planar_bimanual")] {
        let o = expect(root, &["plan", given, "--no-log"], 2);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("did you mean planners/{want}.toml?")), "{err}");
    }
    // Elsewhere (no planners/ folder) the built-in list is all there is.
    let dir = scratch("no-planners");
    let o = expect(&dir, &["plan", "allegro_hand_ball", "--no-log"], 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("built-in tasks: planar_pushing, planar_hand") && !err.contains("planners/"),
        "{err}"
    );
}

#[test]
fn counts_in_the_text_outputs_take_the_right_plural() {
    let dir = scratch("plurals");
    let singular_plural = |t: &str| {
        let words = ["node", "iteration", "regrasp", "step", "command", "rollout", "run", "sample"];
        words.iter().any(|w| t.contains(&format!(" 1 {w}s")) || t.contains(&format!("(1 {w}s")))
    };
    // One iteration reaches nothing: counts of 0 and 1 in every line.
    let o = expect(&dir, &["plan", "--no-log", "--max-iterations", "1"], 3);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("1 iteration,") && !singular_plural(&out), "{out}");
    let o = expect(&dir, &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0.05"], 0);
    assert!(!singular_plural(&String::from_utf8_lossy(&o.stdout)));
    let o = expect(&dir, &["sample", "--samples", "1", "--iterations", "1", "--best", "1"], 0);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("1 sample x 1 iteration") && !singular_plural(&out), "{out}");
}
