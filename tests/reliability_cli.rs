//! Reliability: every command that reads a task, a model, a spec or a vector flag gets
//! systematically malformed input (truncated files, wrong types, huge, negative, NaN and infinite
//! numbers, empty arrays, unknown shapes, duplicate names, dangling parents, broken SDF) and
//! answers with a clear error and a non-zero exit: never a panic (exit 101) and never a hang.
//!
//! Each malformed task file is first loaded in-process ([`Task::load`], under `catch_unwind`):
//! when it is rejected, the command line must exit 2 and name the file and the field the library
//! named; when it loads (a truncation that only lost optional sections, a value that is still
//! valid), every command runs it with small budgets and must end with a documented exit code.
//! Not every rejected file is run through every command: every other one is dealt round-robin
//! over the commands (each command sees every kind of damage), which keeps the sweep to a few
//! hundred runs of the release binary.

mod common;

use contactplan::task::{Task, TaskError};
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// A run that takes longer than this hangs (every run here fails fast or has a small budget).
const TIMEOUT: Duration = Duration::from_secs(120);

const BASES: [&str; 3] = ["planar_pushing", "planar_hand", "allegro_hand_ball"];
const TASK_COMMANDS: [&str; 7] = ["plan", "sample", "metric", "landscape", "step", "bench", "experiment"];

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn base_text(name: &str) -> String {
    std::fs::read_to_string(manifest().join("planners").join(format!("{name}.toml"))).unwrap()
}

/// A fresh scratch folder with a copy of the model files (`models/`), so that the Allegro
/// task's relative `[[models]]` paths resolve next to the malformed task.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("reliability_cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("models")).unwrap();
    for f in ["allegro_hand_description_right_spheres.sdf", "sphere_r0.06m.sdf"] {
        std::fs::copy(manifest().join("planners/models").join(f), d.join("models").join(f)).unwrap();
    }
    d
}

struct Run {
    args: Vec<String>,
    code: i32,
    stdout: String,
    stderr: String,
}

/// Runs the binary; a run that does not finish within [`TIMEOUT`] is killed and fails the test.
fn run(dir: &Path, args: &[String]) -> Run {
    let child = common::spawn_contactplan(args, dir);
    let pid = child.id();
    let (tx, rx) = mpsc::channel::<Output>();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output().unwrap());
    });
    match rx.recv_timeout(TIMEOUT) {
        Ok(o) => Run {
            args: args.to_vec(),
            code: o.status.code().unwrap_or(-1),
            stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        },
        Err(_) => {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            panic!("{args:?}: no answer within {TIMEOUT:?} (a hang)");
        }
    }
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// No panic, no Rust debug formatting, an exit code from the documented list.
fn assert_sane(r: &Run) {
    let all = format!("{}{}", r.stdout, r.stderr);
    assert_ne!(r.code, 101, "{:?} panicked:\n{}", r.args, r.stderr);
    for bad in ["panicked", "RUST_BACKTRACE", "Some(", "Os {", "XmlEvent", "OwnedName", "{ .. }"] {
        assert!(!all.contains(bad), "`{bad}` in the output of {:?}:\n{all}", r.args);
    }
    assert!([0, 1, 2, 3].contains(&r.code), "{:?}: exit code {}:\n{}", r.args, r.code, r.stderr);
}

/// Bad input: exit 2, and stderr says `error` and contains every one of `needles`.
fn assert_rejected(r: &Run, needles: &[&str]) {
    assert_sane(r);
    assert_eq!(r.code, 2, "{:?}: bad input exits 2:\n{}{}", r.args, r.stdout, r.stderr);
    assert!(r.stderr.contains("error"), "{:?}: {}", r.args, r.stderr);
    for n in needles {
        assert!(r.stderr.contains(n), "{:?}: `{n}` missing from:\n{}", r.args, r.stderr);
    }
}

// ---------------------------------------------------------------------------------------------
// Malformed task files.

/// One malformed task text.
struct Case {
    name: String,
    text: String,
}

/// A value in a task text: its byte range and its key.
type Span = (usize, usize, String);

/// Byte ranges of the values to damage, outside comments: numbers after `key = `, arrays after
/// `key = ` (to the matching bracket), and the string values of `keys`.
fn value_spans(text: &str) -> (Vec<Span>, Vec<Span>, Vec<Span>) {
    let (mut nums, mut arrays, mut strs) = (Vec::new(), Vec::new(), Vec::new());
    let keys = ["type", "joint", "role", "plane", "friction_cone", "method", "regrasp", "rollout", "command"];
    let mut line_start = 0;
    let b = text.as_bytes();
    for line in text.split_inclusive('\n') {
        let code_end = line_start + line.find('#').unwrap_or(line.len());
        let mut i = line_start;
        while let Some(off) = text[i..code_end].find(" = ") {
            let eq = i + off;
            let key_start = text[line_start..eq]
                .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .map_or(line_start, |k| line_start + k + 1);
            let key = text[key_start..eq].to_string();
            let v = eq + 3;
            i = v;
            if v >= code_end {
                continue;
            }
            let c = b[v];
            if c == b'-' || c.is_ascii_digit() {
                let end = v + text[v..]
                    .find(|ch: char| !(ch.is_ascii_alphanumeric() || "+-._".contains(ch)))
                    .unwrap();
                nums.push((v, end, key));
            } else if c == b'[' {
                let mut depth = 0;
                let mut j = v;
                loop {
                    match b[j] {
                        b'[' => depth += 1,
                        b']' => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        _ => {}
                    }
                    j += 1;
                }
                arrays.push((v, j + 1, key));
            } else if c == b'"' && keys.contains(&key.as_str()) {
                let end = v + 1 + text[v + 1..].find('"').unwrap() + 1;
                strs.push((v, end, key));
            }
        }
        line_start += line.len();
    }
    (nums, arrays, strs)
}

fn replaced(text: &str, (s, e): (usize, usize), with: &str) -> String {
    format!("{}{with}{}", &text[..s], &text[e..])
}

/// Every malformed variant of a base task.
fn cases(base: &str) -> Vec<Case> {
    let t = base_text(base);
    let mut out = Vec::new();
    let mut add = |name: String, text: String| out.push(Case { name: format!("{base}-{name}"), text });
    // Truncated at evenly spaced cut points (the files are ASCII).
    const CUTS: usize = 16;
    for k in 0..CUTS {
        let cut = t.len() * k / CUTS;
        add(format!("truncated-at-{cut}"), t[..cut].to_string());
    }
    let (nums, arrays, strs) = value_spans(&t);
    assert!(nums.len() >= 15 && arrays.len() >= 4, "{base}: {} numbers, {} arrays", nums.len(), arrays.len());
    for (k, (s, e, key)) in nums.iter().enumerate() {
        // Each number gets a few of the damages (rotating), so that every kind hits every file.
        const NUMBER_DAMAGE: [&str; 10] =
            ["\"x\"", "{}", "1e308", "1e400", "-1e308", "nan", "inf", "-inf", "-1.0", "[]"];
        for d in 0..3 {
            let v = NUMBER_DAMAGE[(3 * k + d) % NUMBER_DAMAGE.len()];
            add(format!("number{k}-{key}={v}"), replaced(&t, (*s, *e), v));
        }
    }
    for (k, (s, e, key)) in arrays.iter().enumerate() {
        const ARRAY_DAMAGE: [&str; 5] = ["[]", "{}", "\"x\"", "[nan]", "[1e308, -1e308]"];
        for d in 0..2 {
            let v = ARRAY_DAMAGE[(2 * k + d) % ARRAY_DAMAGE.len()];
            add(format!("array{k}-{key}={v}"), replaced(&t, (*s, *e), v));
        }
    }
    for (k, (s, e, key)) in strs.iter().enumerate() {
        let v = ["\"hexagon\"", "1", "\"\""][k % 3];
        add(format!("string{k}-{key}={v}"), replaced(&t, (*s, *e), v));
    }
    // Structural damage.
    let structural: Vec<(&str, String)> = match base {
        "planar_pushing" => vec![
            ("duplicate-body", t.replace("name = \"pusher\"", "name = \"box\"")),
            ("duplicate-joint", t.replace("name = \"pusher_y\"", "name = \"pusher_x\"")),
            ("missing-parent", t.replace("role = \"robot\"", "role = \"robot\"\nparent = \"no_such_body\"")),
            ("unknown-shape", t.replace("type = \"sphere\"", "type = \"hexagon\"")),
            ("shape-missing-size", t.replace("type = \"box\", size = [1.0, 1.0]", "type = \"box\"")),
            ("no-bodies", t.replace("[[bodies]]", "[[unused]]")),
            ("no-query", t.replace("[query]", "[unused_query]")),
            ("self-parent", t.replace("role = \"robot\"", "role = \"robot\"\nparent = \"pusher\"")),
        ],
        "planar_hand" => vec![
            ("duplicate-body", t.replace("name = \"right_link2\"", "name = \"left_link2\"")),
            ("duplicate-joint", t.replace("name = \"right_j2\"", "name = \"left_j2\"")),
            ("missing-parent", t.replace("parent = \"left_link1\"", "parent = \"no_such_link\"")),
            ("parent-cycle", t.replace("parent = \"left_base\"", "parent = \"left_link2\"")),
            ("unknown-shape", t.replacen("type = \"sphere\"", "type = \"torus\"", 3)),
            ("empty-shapes-everywhere", {
                let mut s = t.clone();
                for (st, e, key) in arrays.iter().rev() {
                    if key == "shapes" {
                        s = replaced(&s, (*st, *e), "[]");
                    }
                }
                s
            }),
        ],
        _ => vec![
            ("missing-model-file", t.replace("models/sphere_r0.06m.sdf", "models/no_such_ball.sdf")),
            ("model-file-number", t.replace("file = \"models/sphere_r0.06m.sdf\"", "file = 3")),
            ("model-unknown-extension", t.replace("models/sphere_r0.06m.sdf", "models/sphere_r0.06m.obj")),
            ("weld-wrong-length", t.replace("rpy_deg = [0.0, -90.0, 0.0]", "rpy_deg = [0.0, -90.0]")),
            ("weld-nan", t.replace("rpy_deg = [0.0, -90.0, 0.0]", "rpy_deg = [0.0, nan, 0.0]")),
            ("kp-negative", t.replace("kp = 100.0 ", "kp = -100.0 ")),
            ("two-weld-forms", t.replace("weld = { rpy_deg", "weld = { rpy = [0.0, 0.0, 0.0], rpy_deg")),
            (
                "same-model-twice",
                t.replace("models/sphere_r0.06m.sdf", "models/allegro_hand_description_right_spheres.sdf"),
            ),
            ("quaternion-zero", t.replace("start = [1.0, 0.0, 0.0, 0.0,", "start = [0.0, 0.0, 0.0, 0.0,")),
        ],
    };
    for (name, text) in structural {
        assert_ne!(text, t, "{base}: the `{name}` damage must change the text");
        add(name.to_string(), text);
    }
    out
}

/// What the library says about a task file: `Err(message, field)` or `Ok(task)`.
fn load_in_process(path: &Path) -> Result<Task, (String, Option<String>)> {
    match std::panic::catch_unwind(AssertUnwindSafe(|| Task::load(path))) {
        Err(_) => panic!("{}: Task::load panicked", path.display()),
        Ok(Ok(t)) => Ok(t),
        Ok(Err(e)) => {
            let field = match &e {
                TaskError::Field { error, .. } => Some(error.field.clone()),
                _ => None,
            };
            Err((e.to_string(), field))
        }
    }
}

fn csv(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",")
}

/// The arguments of `command` on task file `task` (small budgets), in `dir`.
fn task_command(command: &str, task: &Path, dir: &Path, start: &[f64], n_obj: usize) -> Vec<String> {
    let t = task.to_str().unwrap().to_string();
    let d = |f: &str| dir.join(f).to_str().unwrap().to_string();
    match command {
        "plan" => strings(&["plan", &t, "--no-log", "--max-nodes", "5", "--quiet"]),
        "sample" => strings(&[
            "sample",
            "--task",
            &t,
            "--samples",
            "2",
            "--iterations",
            "2",
            "--threads",
            "1",
            "--quiet",
        ]),
        "metric" => {
            std::fs::write(dir.join("configs.json"), format!("[[{}]]", csv(start))).unwrap();
            strings(&["metric", "--task", &t, "--configs", &d("configs.json"), "--threads", "1", "--quiet"])
        }
        "landscape" => strings(&[
            "landscape",
            "--task",
            &t,
            "--out",
            &d("land.png"),
            "--resolution",
            "3",
            "--threads",
            "1",
            "--quiet",
        ]),
        "step" => strings(&["step", "--task", &t, "--q", &csv(start), "--u", &csv(&start[n_obj..])]),
        "bench" => strings(&["bench", "--task", &t, "--rounds", "3"]),
        // A rejected task is checked with `--dry-run` and no override (an override could replace
        // the damaged value); a valid one runs with a 5-node budget.
        "experiment" | "experiment-dry-run" => {
            let dry = command == "experiment-dry-run";
            let budget = if dry { "" } else { "planner.max_nodes = 5\n" };
            let spec = format!(
                "kind = \"planner\"\nseeds = 1\n[[tasks]]\ntask = {t:?}\n{budget}[[variants]]\nname = \"a\"\n"
            );
            std::fs::write(dir.join("spec.toml"), spec).unwrap();
            let mut a =
                strings(&["experiment", &d("spec.toml"), "--out", &d("exp"), "--threads", "1", "--quiet"]);
            if dry {
                a.push("--dry-run".into());
            }
            a
        }
        _ => unreachable!(),
    }
}

#[test]
fn malformed_task_files_get_a_clear_error_from_every_command() {
    let mut per_command = std::collections::BTreeMap::<&str, (usize, usize)>::new();
    let mut rejected_total = 0;
    for base in BASES {
        let base_task = Task::load(&manifest().join("planners").join(format!("{base}.toml"))).unwrap();
        let (start, n_obj) = (base_task.query.start.clone(), base_task.model.n_u_obj);
        let dir = scratch(base);
        let mut dealt = 0usize;
        for case in cases(base) {
            let file =
                format!("{}.toml", case.name.replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "_"));
            let path = dir.join(&file);
            std::fs::write(&path, &case.text).unwrap();
            match load_in_process(&path) {
                Err((message, field)) => {
                    assert!(message.contains(&file), "{}: the library names the file: {message}", case.name);
                    rejected_total += 1;
                    // Every rejected file is checked in-process; every other one on the command
                    // line too.
                    if rejected_total % 2 == 0 {
                        continue;
                    }
                    let command = TASK_COMMANDS[dealt % TASK_COMMANDS.len()];
                    dealt += 1;
                    eprintln!("case {} ({command}): {message}", case.name);
                    let as_run = if command == "experiment" { "experiment-dry-run" } else { command };
                    let r = run(&dir, &task_command(as_run, &path, &dir, &start, n_obj));
                    let mut needles = vec![file.as_str()];
                    if let Some(f) = field.as_deref() {
                        needles.push(f);
                    }
                    assert_rejected(&r, &needles);
                    per_command.entry(command).or_default().0 += 1;
                }
                Ok(task) => {
                    // Still a valid task: every command runs it to a documented end.
                    let start = if task.query.start.len() == start.len() {
                        task.query.start.clone()
                    } else {
                        start.clone()
                    };
                    for command in TASK_COMMANDS {
                        let r = run(&dir, &task_command(command, &path, &dir, &start, n_obj));
                        assert_sane(&r);
                        if r.code == 2 {
                            assert!(r.stderr.contains("error"), "{:?}: {}", r.args, r.stderr);
                        }
                        per_command.entry(command).or_default().1 += 1;
                    }
                }
            }
        }
    }
    eprintln!(
        "malformed task files: {rejected_total} rejected; per command (rejected, loaded-and-run): {per_command:?}"
    );
    for c in TASK_COMMANDS {
        assert!(per_command.get(c).is_some_and(|n| n.0 >= 20), "{c}: {per_command:?}");
    }
}

#[test]
fn huge_and_tiny_numbers_in_a_task_are_rejected_by_name() {
    // Regression: a time step whose h^2 kp underflows (or overflows) made Q singular and the
    // first step panicked in the Cholesky factorization; 1e308 masses gave NaN costs.
    let dir = scratch("huge");
    let pushing = base_text("planar_pushing");
    let allegro = base_text("allegro_hand_ball");
    for (name, text, field) in [
        ("tiny_h", pushing.replace("h = 0.1 ", "h = 1e-200 "), "dynamics.h"),
        ("huge_h", pushing.replace("h = 0.1 ", "h = 1e13 "), "dynamics.h"),
        ("huge_mass", pushing.replace("mass = 5.0", "mass = 1e308"), "bodies[0].mass"),
        ("huge_kp", pushing.replace("kp = 100.0 }", "kp = 1e300 }"), "bodies[1].joints[0].kp"),
        (
            "huge_bound",
            pushing.replace("[-2.0, 2.0], [-2.0, 2.0], [-3.1", "[-2e13, 2.0], [-2.0, 2.0], [-3.1"),
            "query.object_bounds[0][0]",
        ),
        ("allegro_huge_h", allegro.replace("h = 0.1", "h = 1e308"), "dynamics.h"),
        ("allegro_tiny_h", allegro.replace("h = 0.1", "h = 1e-170"), "dynamics.h"),
        ("allegro_huge_kp", allegro.replace("kp = 100.0 ", "kp = 1e13 "), "models[0].kp"),
    ] {
        assert!(text != pushing && text != allegro, "{name}: the damage changes the text");
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, &text).unwrap();
        for command in ["step", "plan", "sample"] {
            let r = run(&dir, &task_command(command, &path, &dir, &[0.0; 23], 7));
            assert_rejected(&r, &[&format!("{name}.toml"), field]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Malformed SDF files through the command line.

#[test]
fn malformed_sdf_files_through_the_cli_name_the_file_and_element() {
    let hand_name = "allegro_hand_description_right_spheres.sdf";
    let ball_name = "sphere_r0.06m.sdf";
    let hand = std::fs::read_to_string(manifest().join("planners/models").join(hand_name)).unwrap();
    let ball = std::fs::read_to_string(manifest().join("planners/models").join(ball_name)).unwrap();
    let task = base_text("allegro_hand_ball");
    let first_sphere = "<sphere>\n            <radius>";
    assert!(hand.contains(first_sphere) || hand.contains("<sphere>"), "the hand has sphere collisions");
    let sphere_radius = |t: &str, v: &str| {
        let s = t.find("<collision").unwrap();
        let r = s + t[s..].find("<radius>").unwrap() + "<radius>".len();
        let e = r + t[r..].find("</radius>").unwrap();
        format!("{}{v}{}", &t[..r], &t[e..])
    };
    let element = |t: &str, tag: &str, v: &str| {
        let open = format!("<{tag}>");
        let r = t.find(&open).unwrap_or_else(|| panic!("<{tag}>")) + open.len();
        let e = r + t[r..].find(&format!("</{tag}>")).unwrap();
        format!("{}{v}{}", &t[..r], &t[e..])
    };
    // (case, hand text, ball text, what the message must contain)
    let mut cases: Vec<(String, String, String, Vec<String>)> = Vec::new();
    let mut hand_case = |n: &str, t: String, want: &[&str]| {
        cases.push((n.to_string(), t, ball.clone(), want.iter().map(|s| s.to_string()).collect()));
    };
    hand_case(
        "joint-missing-parent",
        hand.replacen("<parent>link_0</parent>", "<parent>no_such_link</parent>", 1),
        &["no_such_link", "no link with this name"],
    );
    hand_case(
        "joint-missing-child",
        hand.replacen("<child>link_1</child>", "<child>no_such_link</child>", 1),
        &["no_such_link"],
    );
    hand_case(
        "duplicate-link",
        hand.replacen("</model>", "<link name=\"link_0\"/></model>", 1),
        &["link_0", "duplicate link name"],
    );
    hand_case(
        "duplicate-joint",
        hand.replacen("<joint name=\"joint_1\"", "<joint name=\"joint_0\"", 1),
        &["joint_0", "duplicate"],
    );
    hand_case(
        "joint-cycle",
        hand.replacen("<parent>link_0</parent>", "<parent>link_3</parent>", 1),
        &["cycle"],
    );
    hand_case(
        "unknown-geometry",
        hand.replacen("<sphere>", "<hexagon>", 1).replacen("</sphere>", "</hexagon>", 1),
        &["hexagon", "not supported"],
    );
    hand_case(
        "cylinder",
        hand.replacen("<sphere>", "<cylinder><length>0.1</length>", 1).replacen(
            "</sphere>",
            "</cylinder>",
            1,
        ),
        &["cylinder", "not supported"],
    );
    hand_case("joint-type", hand.replacen("type=\"revolute\"", "type=\"screw\"", 1), &["screw"]);
    for v in ["nan", "-0.01", "0", "abc", "", "1e400", "0.1 0.2"] {
        hand_case(&format!("radius-{v}"), sphere_radius(&hand, v), &["radius"]);
        hand_case(&format!("box-size-{v}"), element(&hand, "size", &format!("{v} {v} {v}")), &["size"]);
        // -0.01 and 0 are valid limits and pose entries.
        if !["-0.01", "0"].contains(&v) {
            hand_case(&format!("limit-{v}"), element(&hand, "lower", v), &["joint_0"]);
            hand_case(&format!("pose-{v}"), element(&hand, "pose", &format!("{v} 0 0 0 0 0")), &["pose"]);
        }
    }
    for (k, cut) in [0, 1, 5, 9, 13, 17, 21].iter().enumerate() {
        let at = hand.len() * cut / 22;
        hand_case(&format!("truncated-{k}"), hand[..at].to_string(), &["malformed XML"]);
    }
    for v in ["nan", "-1", "0", "x", "1e400"] {
        let t = element(&ball, "mass", v);
        cases.push((format!("ball-mass-{v}"), hand.clone(), t, vec!["mass".into()]));
        let t = element(&ball, "mu", v);
        cases.push((format!("ball-mu-{v}"), hand.clone(), t, vec![]));
    }
    cases.push((
        "ball-two-links".into(),
        hand.clone(),
        ball.replacen("</model>", "<link name=\"extra\"/></model>", 1),
        vec!["extra".into()],
    ));
    cases.push((
        "ball-no-inertial".into(),
        hand.clone(),
        {
            let s = ball.find("<inertial>").unwrap();
            let e = ball.find("</inertial>").unwrap() + "</inertial>".len();
            format!("{}{}", &ball[..s], &ball[e..])
        },
        vec!["inertial".into()],
    ));
    let n = cases.len();
    for (k, (name, h, b, want)) in cases.into_iter().enumerate() {
        let dir = scratch(&format!("sdf-{k}"));
        std::fs::write(dir.join("models").join(hand_name), &h).unwrap();
        std::fs::write(dir.join("models").join(ball_name), &b).unwrap();
        let path = dir.join("task.toml");
        std::fs::write(&path, &task).unwrap();
        let model_file = if h != hand { hand_name } else { ball_name };
        let command = ["plan", "step", "sample", "landscape"][k % 4];
        let r = run(&dir, &task_command(command, &path, &dir, &[0.0; 23], 7));
        let mut needles: Vec<&str> = vec!["task.toml"];
        // A mu of 0 is valid in the file; the task then rejects it for its cone (another field).
        if !name.starts_with("ball-mu-0") {
            needles.push(model_file);
            needles.extend(want.iter().map(String::as_str));
        }
        assert_rejected(&r, &needles);
        let _ = name;
    }
    eprintln!("{n} malformed SDF cases");
    assert!(n >= 40, "{n} SDF cases");
}

// ---------------------------------------------------------------------------------------------
// Malformed vector flags.

const VECTOR_DAMAGE: [&str; 9] = ["nan", "inf", "-inf", "1e400", "1e13", "x", "", "1,2", ",,"];

#[test]
fn malformed_vector_flags_name_the_flag_for_every_command() {
    let dir = scratch("vectors");
    std::fs::write(dir.join("configs.json"), "[[0, 0, 0, -0.7, 0]]").unwrap();
    let allegro = manifest().join("planners/allegro_hand_ball.toml").to_str().unwrap().to_string();
    let land = dir.join("land.png").to_str().unwrap().to_string();
    let commands: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["plan", "--no-log", "--max-nodes", "3", "--quiet"], vec!["--start", "--goal", "--goal-rpy"]),
        (
            vec!["plan", &allegro, "--no-log", "--max-nodes", "3", "--quiet"],
            vec!["--start", "--goal", "--goal-rpy"],
        ),
        (
            vec!["sample", "--samples", "2", "--iterations", "2", "--threads", "1", "--quiet"],
            vec!["--x", "--goal", "--goal-rpy"],
        ),
        (
            vec![
                "sample",
                "--task",
                &allegro,
                "--samples",
                "2",
                "--iterations",
                "2",
                "--threads",
                "1",
                "--quiet",
            ],
            vec!["--x", "--goal-rpy"],
        ),
        (
            vec!["metric", "--configs", "configs.json", "--threads", "1", "--quiet"],
            vec!["--x", "--goal", "--goal-rpy"],
        ),
        (
            vec!["landscape", "--out", &land, "--resolution", "3", "--threads", "1", "--quiet"],
            vec!["--x", "--goal", "--goal-rpy", "--fixed", "--range-x", "--range-y"],
        ),
        (vec!["step", "--u", "-0.45,0"], vec!["--q"]),
        (vec!["step", "--q", "0,0,0,-0.65,0"], vec!["--u"]),
        (vec!["step", "--task", &allegro, "--u", "0"], vec!["--q"]),
    ];
    let mut count = 0;
    for (base, flags) in &commands {
        for flag in flags {
            for v in VECTOR_DAMAGE {
                // `--fixed` and the ranges take 2 values in planar pushing: `1,2` is valid there.
                if v == "1,2" && ["--fixed", "--range-x", "--range-y", "--u"].contains(flag) {
                    continue;
                }
                let mut args = strings(base);
                args.extend(strings(&[flag, v]));
                let r = run(&dir, &args);
                assert_rejected(&r, &[flag]);
                count += 1;
            }
        }
    }
    // Reversed and huge ranges, a bad axis name.
    for (flag, v) in [
        ("--range-x", "1,0"),
        ("--range-y", "0,1e13"),
        ("--range-x", "nan,1"),
        ("--axes", "pusher_x,pusher_x"),
        ("--axes", "7,0"),
    ] {
        let mut args = strings(&commands[5].0);
        args.extend(strings(&[flag, v]));
        assert_rejected(&run(&dir, &args), &[flag]);
        count += 1;
    }
    // Scalar flags with non-finite or huge values.
    for args in [
        &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0", "--kappa", "nan"][..],
        &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0", "--kappa", "inf"],
        &["sample", "--samples", "2", "--iterations", "2", "--kappa", "nan"],
        &["sample", "--samples", "2", "--iterations", "2", "--sigma-u", "-1"],
        &["metric", "--configs", "configs.json", "--u-max", "nan"],
        &["metric", "--configs", "configs.json", "--kappa", "-inf"],
        &["landscape", "--out", &land, "--kappa", "-NaN"],
        &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0", "--kappa", "-infinity"],
        &["landscape", "--out", &land, "--kappa", "nan"],
        &["bench", "--rounds", "3", "--kappa", "nan"],
        &["bench", "--rounds", "3", "--kappa", "inf"],
        &["plan", "--no-log", "--time-limit", "nan"],
    ] {
        let r = run(&dir, &strings(args));
        assert_rejected(&r, &[args[args.len() - 2]]);
        count += 1;
    }
    eprintln!("{count} malformed flag runs");
    assert!(count >= 150, "{count} runs");
}

// ---------------------------------------------------------------------------------------------
// Malformed configuration files (metric) and experiment specs.

#[test]
fn malformed_configuration_files_name_the_file() {
    let dir = scratch("configs");
    let good = "[[0, 0, 0, -0.7, 0]]";
    let mut cases: Vec<(&str, String)> =
        (0..good.len()).map(|k| ("truncated", good[..k].to_string())).collect();
    cases.extend([
        ("empty array", "[]".to_string()),
        ("empty config", "[[]]".into()),
        ("wrong length", "[[0, 0, 0]]".into()),
        ("string entry", "[[0, 0, 0, \"x\", 0]]".into()),
        ("table entry", "[[0, 0, 0, {}, 0]]".into()),
        ("huge entry", "[[0, 0, 0, 1e308, 0]]".into()),
        ("overflowing entry", "[[0, 0, 0, 1e400, 0]]".into()),
        ("null entry", "[[0, 0, 0, null, 0]]".into()),
        ("not an array", "{\"x\": 1}".into()),
        ("configs not an array", "{\"configs\": 5}".into()),
        ("number", "5".into()),
        ("binary", "\u{0}\u{1}".into()),
        ("outside limits", "[[0, 0, 0, -9, 0]]".into()),
        ("penetrating", "[[0, 0, 0, -0.5, 0]]".into()),
        ("object field wrong", "[{\"q\": \"x\"}]".into()),
    ]);
    let mut runs = 0;
    for (k, (what, text)) in cases.iter().enumerate() {
        let name = format!("configs-{k}.json");
        std::fs::write(dir.join(&name), text).unwrap();
        let r = run(&dir, &strings(&["metric", "--configs", &name, "--threads", "1", "--quiet"]));
        assert_sane(&r);
        assert_eq!(r.code, 2, "{what}: {text:?}:\n{}{}", r.stdout, r.stderr);
        assert!(r.stderr.contains(&name), "{what}: names the file: {}", r.stderr);
        runs += 1;
    }
    eprintln!("{runs} malformed configuration files");
    assert!(runs >= 30);
}

#[test]
fn malformed_experiment_specs_name_the_spec_and_the_field() {
    let dir = scratch("specs");
    let good = "name = \"t\"\nkind = \"planner\"\nseeds = 1\nset = { \"planner.max_nodes\" = 5 }\n\n[[tasks]]\ntask = \"planar_pushing\"\n\n[[variants]]\nname = \"a\"\nplanner.regrasp = \"none\"\n";
    // (case, text, what the message names; None: a truncation that may still be a valid spec)
    let mut cases: Vec<(String, String, Option<Vec<&str>>)> = Vec::new();
    for k in 0..12 {
        let cut = good.len() * k / 12;
        cases.push((format!("truncated-{cut}"), good[..cut].to_string(), None));
    }
    let sub = |a: &str, b: &str| {
        assert!(good.contains(a), "{a}");
        good.replace(a, b)
    };
    for (name, text, want) in [
        ("seeds-string", sub("seeds = 1", "seeds = \"x\""), vec!["seeds"]),
        ("seeds-zero", sub("seeds = 1", "seeds = 0"), vec!["seeds"]),
        ("seeds-negative", sub("seeds = 1", "seeds = [-1]"), vec!["seeds[0]"]),
        ("seeds-empty", sub("seeds = 1", "seeds = []"), vec!["seeds"]),
        ("seeds-duplicate", sub("seeds = 1", "seeds = [3, 3]"), vec!["seeds", "twice"]),
        ("seeds-float", sub("seeds = 1", "seeds = 1.5"), vec!["seeds"]),
        ("kind-number", sub("kind = \"planner\"", "kind = 1"), vec!["kind"]),
        ("kind-unknown", sub("kind = \"planner\"", "kind = \"optimizer\""), vec!["kind"]),
        ("tasks-empty", sub("[[tasks]]\ntask = \"planar_pushing\"\n", "tasks = []\n"), vec!["tasks"]),
        ("tasks-number", sub("[[tasks]]\ntask = \"planar_pushing\"\n", "tasks = 5\n"), vec!["tasks"]),
        (
            "task-missing-file",
            sub("task = \"planar_pushing\"", "task = \"no/such/task.toml\""),
            vec!["tasks[0].task", "no/such/task.toml"],
        ),
        ("task-number", sub("task = \"planar_pushing\"", "task = 3"), vec!["tasks[0].task"]),
        (
            "variants-missing",
            sub("[[variants]]\nname = \"a\"\nplanner.regrasp = \"none\"\n", ""),
            vec!["variants"],
        ),
        ("variant-duplicate", format!("{good}\n[[variants]]\nname = \"a\"\n"), vec!["variants[1].name", "a"]),
        ("variant-unknown-key", sub("name = \"a\"", "name = \"a\"\ncolour = 1"), vec!["colour"]),
        (
            "override-nan",
            sub("planner.regrasp = \"none\"", "planner.tolerance = nan"),
            vec!["planner.tolerance"],
        ),
        ("override-huge", sub("planner.regrasp = \"none\"", "dynamics.h = 1e308"), vec!["dynamics.h"]),
        ("override-tiny-h", sub("planner.regrasp = \"none\"", "dynamics.h = 1e-200"), vec!["dynamics.h"]),
        (
            "override-wrong-type",
            sub("planner.regrasp = \"none\"", "planner.max_nodes = \"many\""),
            vec!["max_nodes"],
        ),
        (
            "override-unknown-field",
            sub("planner.regrasp = \"none\"", "planner.frobnicate = 1"),
            vec!["frobnicate"],
        ),
        ("override-empty-array", sub("planner.regrasp = \"none\"", "query.goal = []"), vec!["query.goal"]),
        ("override-shape", sub("planner.regrasp = \"none\"", "bodies = [{ name = \"x\" }]"), vec!["bodies"]),
        ("set-bad-key", sub("\"planner.max_nodes\" = 5", "\"max_nodes\" = 5"), vec!["max_nodes"]),
        ("set-not-table", sub("set = { \"planner.max_nodes\" = 5 }", "set = 5"), vec!["set"]),
        ("unknown-top-key", format!("colour = 1\n{good}"), vec!["colour"]),
        ("name-with-slash", sub("name = \"t\"", "name = \"a/b\""), vec!["name"]),
    ] {
        cases.push((name.to_string(), text, Some(want)));
    }
    let mut rejected = 0;
    for (k, (name, text, want)) in cases.iter().enumerate() {
        let spec = format!("spec-{k}.toml");
        std::fs::write(dir.join(&spec), text).unwrap();
        let out = dir.join(format!("out-{k}"));
        for dry in [true, false] {
            let mut args =
                strings(&["experiment", &spec, "--out", out.to_str().unwrap(), "--threads", "1", "--quiet"]);
            if dry {
                args.push("--dry-run".into());
            }
            let r = run(&dir, &args);
            assert_sane(&r);
            if want.is_none() && r.code != 2 {
                continue;
            }
            let mut needles = vec![spec.as_str()];
            needles.extend(want.iter().flatten().copied());
            assert_rejected(&r, &needles);
            assert!(!out.exists(), "{name}: a rejected spec writes nothing");
            rejected += 1;
        }
    }
    eprintln!("{} malformed specs, {rejected} rejected runs", cases.len());
    assert!(rejected >= 2 * 30, "{rejected} rejected runs");
}

// ---------------------------------------------------------------------------------------------
// Malformed URDF files through the command line.

const URDF_TASK: &str = r#"
[task]
name = "urdf_arm_ball"
plane = "3d"
gravity = [0.0, 0.0, 0.0]

[dynamics]
friction_cone = "icecream"

[[bodies]]
name = "ball"
role = "object"
joint = "free"
mass = 1.0
inertia = [0.001, 0.001, 0.001]
friction = 0.8
shapes = [{ type = "sphere", radius = 0.06 }]

[[models]]
file = "models/two_link.urdf"
weld = { xyz = [0.3, 0.0, 0.0] }
kp = 10.0

[query]
start = [1.0, 0.0, 0.0, 0.0, -0.3, 0.0, 0.1, 0.0, 0.5]
goal = [1.0, 0.0, 0.0, 0.0, -0.25, 0.0, 0.1]
object_bounds = [[-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], [-0.5, 0.5], [-0.5, 0.5], [0.0, 0.5]]
"#;

#[test]
fn malformed_urdf_files_through_the_cli_name_the_file_and_element() {
    let urdf = std::fs::read_to_string(manifest().join("tests/data/models/two_link.urdf")).unwrap();
    {
        // The undamaged task loads (so that every error below comes from the damage).
        let dir = scratch("urdf-good");
        std::fs::write(dir.join("models/two_link.urdf"), &urdf).unwrap();
        std::fs::write(dir.join("task.toml"), URDF_TASK).unwrap();
        Task::load(&dir.join("task.toml")).unwrap();
    }
    let sub = |a: &str, b: &str| {
        assert!(urdf.contains(a), "{a}");
        urdf.replacen(a, b, 1)
    };
    let mut cases: Vec<(String, String, Vec<&str>)> = vec![
        (
            "missing-parent".into(),
            sub("<parent link=\"upper\"/>", "<parent link=\"no_such_link\"/>"),
            vec!["no_such_link"],
        ),
        (
            "missing-child".into(),
            sub("<child link=\"lower\"/>", "<child link=\"no_such_link\"/>"),
            vec!["no_such_link"],
        ),
        ("duplicate-link".into(), sub("</robot>", "<link name=\"upper\"/>\n</robot>"), vec!["upper"]),
        (
            "duplicate-joint".into(),
            sub("<joint name=\"elbow\"", "<joint name=\"shoulder\""),
            vec!["shoulder"],
        ),
        ("cycle".into(), sub("<parent link=\"base\"/>", "<parent link=\"lower\"/>"), vec![]),
        (
            "unknown-geometry".into(),
            sub("<sphere radius=\"0.025\"/>", "<torus radius=\"0.025\"/>"),
            vec!["line 25", "<torus>"],
        ),
        ("mesh".into(), sub("<sphere radius=\"0.025\"/>", "<mesh filename=\"tip.obj\"/>"), vec!["mesh"]),
        ("empty-geometry".into(), sub("<sphere radius=\"0.025\"/>", ""), vec!["tip"]),
        ("joint-type".into(), sub("type=\"revolute\"", "type=\"planar\""), vec!["planar"]),
        (
            "limits-reversed".into(),
            sub("lower=\"-1.5\" upper=\"1.5\"", "lower=\"1.5\" upper=\"-1.5\""),
            vec!["shoulder"],
        ),
        (
            "no-limit".into(),
            sub("<limit lower=\"-1.5\" upper=\"1.5\" effort=\"1\" velocity=\"1\"/>", ""),
            vec!["shoulder"],
        ),
        ("zero-axis".into(), sub("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 0 0\"/>"), vec!["axis"]),
        ("not-xml".into(), "robot".into(), vec!["malformed XML"]),
        ("no-robot".into(), "<?xml version=\"1.0\"?>\n<sdf/>\n".into(), vec![]),
    ];
    for v in ["nan", "-0.1", "0", "abc", "", "1e400", "0.1 0.2"] {
        cases.push((
            format!("radius-{v}"),
            sub("<sphere radius=\"0.025\"/>", &format!("<sphere radius=\"{v}\"/>")),
            vec!["line", "radius"],
        ));
        cases.push((
            format!("box-{v}"),
            sub("<box size=\"0.2 0.15 0.1\"/>", &format!("<box size=\"{v} 0.15 0.1\"/>")),
            vec!["line", "size"],
        ));
        cases.push((
            format!("capsule-length-{v}"),
            sub("length=\"0.3\"", &format!("length=\"{v}\"")),
            vec!["line", "length"],
        ));
        if !["-0.1", "0"].contains(&v) {
            // A non-finite origin is reported as the joint's pose (position and rotation).
            let field = if ["nan", "1e400"].contains(&v) { "pose" } else { "xyz" };
            cases.push((
                format!("origin-{v}"),
                sub("<origin xyz=\"0 0 0.1\"", &format!("<origin xyz=\"{v} 0 0.1\"")),
                vec!["line", field],
            ));
            let field = if ["nan", "1e400"].contains(&v) { "shoulder\" limit" } else { "lower" };
            cases.push((
                format!("lower-{v}"),
                sub("lower=\"-1.5\"", &format!("lower=\"{v}\"")),
                vec!["line", field],
            ));
        }
    }
    for k in 0..8 {
        let cut = urdf.len() * k / 8;
        cases.push((format!("truncated-{cut}"), urdf[..cut].to_string(), vec![]));
    }
    let n = cases.len();
    for (k, (name, text, want)) in cases.into_iter().enumerate() {
        let dir = scratch(&format!("urdf-{k}"));
        std::fs::write(dir.join("models/two_link.urdf"), &text).unwrap();
        let path = dir.join("task.toml");
        std::fs::write(&path, URDF_TASK).unwrap();
        let command = ["plan", "step", "sample", "landscape", "metric", "experiment-dry-run"][k % 6];
        let r = run(&dir, &task_command(command, &path, &dir, &[0.0; 9], 7));
        let mut needles: Vec<&str> = vec!["task.toml", "two_link.urdf", "models[0].file"];
        needles.extend(want.iter().copied());
        eprintln!("case {name} ({command}): {}", r.stderr.trim());
        if std::env::var("RELIABILITY_SHOW").is_ok() {
            continue;
        }
        assert_rejected(&r, &needles);
    }
    eprintln!("{n} malformed URDF cases");
    assert!(n >= 40, "{n} URDF cases");
}

#[test]
fn a_reader_that_closes_stdout_early_ends_the_command_quietly_not_with_a_panic() {
    // `contactplan ... | head`: the JSON (about 40,000 numbers, more than a pipe holds) meets a
    // closed pipe.
    let dir = std::env::temp_dir().join(format!("contactplan-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_contactplan"))
        .args(["landscape", "--json", "--resolution", "200", "--quiet", "--out"])
        .arg(dir.join("land.png"))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before the command writes
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // The output is dropped, the landscape is still written, and the exit code is the usual one.
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(dir.join("land.png").is_file(), "{err}");
}
