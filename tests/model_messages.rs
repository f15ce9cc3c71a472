//! What a task file's author reads: every unsupported shape pair in one error (with its bodies,
//! where they come from, the supported pairs and the fix), the geometry a model file's
//! `skip_unsupported_geometry` left out (library and stderr), list items named in parse errors,
//! and a shape's `origin` (with its other name `position`).

use assert_cmd::Command;
use contactplan::task::{PLANAR_PUSHING, Task};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan_model_messages_{}_{name}", std::process::id()));
    std::fs::create_dir_all(dir.join("models")).unwrap();
    dir
}

fn has(e: &str, parts: &[&str]) {
    for p in parts {
        assert!(e.contains(p), "expected {p:?} in: {e}");
    }
}

/// An SDF robot: a base and link `l1` on a revolute joint `j1`, with these collisions on `l1`.
fn arm_sdf(collisions: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<sdf version="1.7">
<model name="arm">
<link name="base"/>
<link name="l1"><pose>0 0 0.1 0 0 0</pose>
{collisions}
</link>
<joint name="j1" type="revolute"><parent>base</parent><child>l1</child>
<axis><xyz expressed_in="__model__">0 1 0</xyz><limit><lower>-1</lower><upper>1</upper></limit></axis></joint>
</model>
</sdf>
"#
    )
}

/// A 3D task: a free object `ball` with these shapes (TOML), and the arm of `models/arm.sdf`
/// (entry fields `fields`). `q = [ball quaternion, ball position, j1]`.
fn task_text(ball_shapes: &str, fields: &str) -> String {
    format!(
        r#"[task]
name = "t"
plane = "3d"

[dynamics]
h = 0.1
n_d = 4

[[bodies]]
name = "ball"
role = "object"
joint = "free"
mass = 1.0
inertia = [0.01, 0.01, 0.01]
friction = 1.0
shapes = [{ball_shapes}]

[[models]]
file = "models/arm.sdf"
weld = {{ xyz = [0.0, 0.0, 0.0] }}
kp = 10.0
{fields}

[query]
start = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5, 0.0]
goal = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5]
object_bounds = [[-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], [-2.0, 2.0], [-2.0, 2.0], [-2.0, 2.0]]
"#
    )
}

/// Writes the task and its arm into a fresh folder; returns the task's path and the arm's.
fn write_task(case: &str, sdf: &str, task: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(case);
    let arm = dir.join("models/arm.sdf");
    std::fs::write(&arm, sdf).unwrap();
    let path = dir.join("task.toml");
    std::fs::write(&path, task).unwrap();
    (path, arm)
}

#[test]
fn every_unsupported_shape_pair_is_reported_at_once() {
    let sdf = arm_sdf(
        r#"<collision name="a"><geometry><box><size>0.1 0.1 0.1</size></box></geometry></collision>
<collision name="b"><geometry><box><size>0.1 0.1 0.1</size></box></geometry></collision>"#,
    );
    let shapes = r#"{ type = "box", name = "crate", size = [0.2, 0.2, 0.2] }, { type = "capsule", name = "rod", radius = 0.05, length = 0.2, origin = [0.0, 0.0, 0.3] }"#;
    let (path, arm) = write_task("pairs", &sdf, &task_text(shapes, ""));
    let e = Task::load(&path).unwrap_err().to_string();
    let arm = arm.display().to_string();
    // Four pairs: crate-a, crate-b (box-box), rod-a, rod-b (capsule-box); each with both bodies
    // and where they come from.
    for pair in [
        "crate (box) - l1/a (box)",
        "crate (box) - l1/b (box)",
        "rod (capsule) - l1/a (box)",
        "rod (capsule) - l1/b (box)",
    ] {
        let line = e.lines().find(|l| l.contains(pair)).unwrap_or_else(|| panic!("{pair} missing from: {e}"));
        has(line, &["body \"ball\" (bodies[0])", &format!("link \"l1\" (models[0]: {arm})")]);
    }
    has(
        &e,
        &[
            &path.display().to_string(),
            "field `contacts` = \"4 unsupported shape pairs\"",
            "supported pairs: sphere-sphere, sphere-box, sphere-capsule, capsule-capsule",
            r#"exclude = [["crate", "l1/a"], ["crate", "l1/b"], ["rod", "l1/a"], ["rod", "l1/b"]]"#,
            "spheres",
        ],
    );
    // The suggested exclude list, pasted in, leaves the supported pairs only: the task loads.
    let fixed = task_text(shapes, "").replace(
        "[query]",
        "[contacts]\nexclude = [[\"crate\", \"l1/a\"], [\"crate\", \"l1/b\"], [\"rod\", \"l1/a\"], [\"rod\", \"l1/b\"]]\n\n[query]",
    );
    let sdf = sdf.replace("</link>", "<collision name=\"tip\"><geometry><sphere><radius>0.05</radius></sphere></geometry></collision>\n</link>");
    let (path, _) = write_task("pairs_fixed", &sdf, &fixed);
    let task = Task::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(task.model.pairs.len(), 2, "crate-tip and rod-tip");
}

const SKIPPING: &str = r#"<collision name="tip"><geometry><sphere><radius>0.05</radius></sphere></geometry></collision>
<collision name="c1"><geometry><cylinder><radius>0.02</radius><length>0.1</length></cylinder></geometry></collision>
<collision name="m"><geometry><mesh><uri>l1.obj</uri></mesh></geometry></collision>"#;

#[test]
fn skipped_geometry_is_listed_on_the_task() {
    let ball = r#"{ type = "sphere", radius = 0.1 }"#;
    let (path, arm) =
        write_task("skip", &arm_sdf(SKIPPING), &task_text(ball, "skip_unsupported_geometry = true"));
    let task = Task::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let arm = arm.display();
    assert_eq!(
        task.skipped_geometry(),
        [format!("{arm}: link l1, collision 'c1': cylinder"), format!("{arm}: link l1, collision 'm': mesh")]
    );
    assert_eq!(task.model.geometries.len(), 2, "the ball and the tip");
    // With a prefix, the link as the task names it.
    let (path, arm) = write_task(
        "skip_prefix",
        &arm_sdf(SKIPPING),
        &task_text(ball, "skip_unsupported_geometry = true\nprefix = \"left_\""),
    );
    let task = Task::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        task.skipped_geometry()[0],
        format!("{}: link left_l1, collision 'c1': cylinder", arm.display())
    );
    // Nothing skipped: an empty list.
    assert!(Task::builtin("planar_pushing").unwrap().skipped_geometry().is_empty());
}

#[test]
fn skipped_geometry_is_a_warning_on_stderr_even_when_quiet_and_listed_in_the_json() {
    let ball = r#"{ type = "sphere", radius = 0.1 }"#;
    let (path, arm) =
        write_task("skip_cli", &arm_sdf(SKIPPING), &task_text(ball, "skip_unsupported_geometry = true"));
    let dir = path.parent().unwrap();
    let task = path.to_str().unwrap();
    let step = ["step", "--task", task, "--q", "1,0,0,0,1,0,0.5,0", "--u", "0", "--json"];
    let pose = "1,0,0,0,1,0,0.5";
    let sample = [
        "sample",
        "--task",
        task,
        "--x",
        pose,
        "--goal",
        pose,
        "--samples",
        "2",
        "--iterations",
        "2",
        "--best",
        "1",
        "--json",
        "--quiet",
    ];
    for args in [&step[..], &sample[..]] {
        let out = Command::cargo_bin("contactplan").unwrap().current_dir(dir).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{err}");
        if args[0] == "step" {
            assert!(out.status.success(), "{err}");
        }
        for (c, kind) in [("c1", "cylinder"), ("m", "mesh")] {
            let line = format!(
                "warning: skipped unsupported geometry: {}: link l1, collision '{c}': {kind}",
                arm.display()
            );
            assert_eq!(err.lines().filter(|l| *l == line).count(), 1, "{}: {line} in: {err}", args[0]);
        }
        // The same lines in the command's --json.
        if out.status.success() {
            let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let skipped: Vec<&str> =
                json["skipped_geometry"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
            let expected: Vec<String> = [("c1", "cylinder"), ("m", "mesh")]
                .iter()
                .map(|(c, kind)| format!("{}: link l1, collision '{c}': {kind}", arm.display()))
                .collect();
            assert_eq!(skipped, expected, "{}", args[0]);
        }
    }
    // A task without skipped geometry says so with an empty list.
    let out = Command::cargo_bin("contactplan")
        .unwrap()
        .args(["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0.05", "--json"])
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["skipped_geometry"], serde_json::json!([]));
}

fn parse_error(text: &str) -> String {
    Task::parse(text, "bad.toml").map(|_| ()).unwrap_err().to_string()
}

#[test]
fn a_missing_or_bad_item_field_names_the_item() {
    // [[bodies]] without friction: the body's index and name.
    let e = parse_error(&PLANAR_PUSHING.replacen("friction = 1.0 ", "", 1));
    has(&e, &["bad.toml", "line ", "bodies[1] 'pusher': missing field `friction`"]);
    // A joint without its type: the body and the joint.
    let e = parse_error(&PLANAR_PUSHING.replacen("type = \"prismatic\", ", "", 1));
    has(&e, &["bodies[1] 'pusher', joints[0] 'pusher_x': missing field `type`"]);
    // A shape of a body, and of the world.
    let e = parse_error(&PLANAR_PUSHING.replacen("radius = 0.1", "radius = \"big\"", 1));
    has(&e, &["bodies[1] 'pusher', shapes[0]: ", "invalid type"]);
    // A [[models]] entry: its index and file.
    let text = task_text("{ type = \"sphere\", radius = 0.1 }", "kp_typo = 1.0");
    let e = parse_error(&text);
    has(&e, &["models[0] 'models/arm.sdf': unknown field `kp_typo`"]);
    // A value out of range names the body and joint too.
    let e = parse_error(&PLANAR_PUSHING.replacen("kp = 100.0", "kp = -100.0", 1));
    has(&e, &["bodies[1].joints[0].kp", "(in body \"pusher\" (bodies[1]), joint \"pusher_x\")"]);
    let e = parse_error(&PLANAR_PUSHING.replace("friction = 0.5", "friction = -0.5"));
    has(&e, &["bodies[0].friction", "(in body \"box\" (bodies[0]))"]);
}

#[test]
fn a_shape_offset_is_origin_and_position_is_its_other_name() {
    // The shipped hand says `origin`; the same file with `position` is the same model.
    let with_origin_text = contactplan::task::PLANAR_HAND;
    assert!(with_origin_text.contains("origin = [-0.1, 0.0]"));
    let hand = &with_origin_text.replace("radius = 0.05, origin = [", "radius = 0.05, position = [");
    let with_position = Task::parse(hand, "hand.toml").unwrap_or_else(|e| panic!("{e}"));
    let with_origin = Task::parse(with_origin_text, "hand.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(with_origin.model.geometries, with_position.model.geometries);
    assert!(
        with_origin.model.geometries.iter().any(|g| g.local.pos.re() != [0.0; 3]),
        "the offsets are used"
    );
    // Both at once: an error naming the shape and the two words.
    let both = hand.replacen("position = [-0.1, 0.0]", "position = [-0.1, 0.0], origin = [-0.1, 0.0]", 1);
    let e = parse_error(&both);
    has(&e, &["', shapes[0]: duplicate field `origin`", "`position` is another name for a shape's `origin`"]);
    // A bad offset is named by the word `origin`.
    let e = parse_error(&hand.replacen("position = [-0.1, 0.0]", "origin = [-0.1]", 1));
    has(&e, &[".shapes[0].origin", "expected 2 values"]);
}
