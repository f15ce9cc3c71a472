//! Bad input gets a clear error naming the file, field and value: never a panic.

mod common;

use assert_cmd::Command;
use contactplan::task::{PLANAR_PUSHING, Task, TaskError};

fn parse_err(text: &str) -> String {
    match Task::parse(text, "bad.toml") {
        Ok(_) => panic!("must be rejected"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("bad.toml: "), "names the file: {msg}");
            msg
        }
    }
}

fn contains_all(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "`{p}` missing from: {msg}");
    }
}

#[test]
fn malformed_toml_is_a_parse_error_with_location() {
    let msg = parse_err("[task\nname = 1");
    assert!(matches!(Task::parse("[task\nname = 1", "x"), Err(TaskError::Parse { .. })));
    contains_all(&msg, &["line 1"]);
}

#[test]
fn unknown_keys_are_rejected_by_name() {
    let msg = parse_err(&PLANAR_PUSHING.replace("h = 0.1 ", "hh = 0.1 "));
    contains_all(&msg, &["unknown field `hh`"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("mass = 5.0", "mass = 5.0\ncolour = \"red\""));
    contains_all(&msg, &["unknown field `colour`"]);
    let msg = parse_err(
        &PLANAR_PUSHING.replace("type = \"box\", size", "type = \"box\", sides = [1.0, 1.0], size"),
    );
    contains_all(&msg, &["unknown field `sides`"]);
}

#[test]
fn non_finite_values_name_the_field_and_value() {
    let msg = parse_err(&PLANAR_PUSHING.replace("mass = 5.0", "mass = nan"));
    contains_all(&msg, &["bodies[0].mass", "NaN"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("kp = 100.0 }", "kp = inf }"));
    contains_all(&msg, &["bodies[1].joints[0].kp", "inf"]);
    let msg = parse_err(
        &PLANAR_PUSHING.replace("start = [0.0, 0.0, 0.0, -0.7, 0.0]", "start = [0.0, 0.0, nan, -0.7, 0.0]"),
    );
    contains_all(&msg, &["query.start", "NaN"]);
}

#[test]
fn wrong_lengths_and_ranges_are_rejected() {
    let msg = parse_err(
        &PLANAR_PUSHING.replace("start = [0.0, 0.0, 0.0, -0.7, 0.0]", "start = [0.0, 0.0, 0.0, -0.7]"),
    );
    contains_all(&msg, &["query.start", "expected 5 values, got 4"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("size = [1.0, 1.0]", "size = [1.0]"));
    contains_all(&msg, &["bodies[0].shapes[0].size", "expected 2 values"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("friction = 0.5", "friction = -0.5"));
    contains_all(&msg, &["bodies[0].friction", "-0.5"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("h = 0.1 ", "h = 0.0 "));
    contains_all(&msg, &["dynamics.h", "0.0"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("n_d = 2", "n_d = 4"));
    contains_all(&msg, &["dynamics.n_d", "4"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("goal = [0.0, -1.0, 0.0]", "goal = [0.0, -3.0, 0.0]"));
    contains_all(&msg, &["query.goal[1]", "-3.0", "outside"]);
    let msg = parse_err(&PLANAR_PUSHING.replace(
        "limits = [-3.0, 3.0], kp = 100.0 },\n  { name = \"pusher_y\"",
        "limits = [3.0, -3.0], kp = 100.0 },\n  { name = \"pusher_y\"",
    ));
    contains_all(&msg, &["bodies[1].joints[0].limits", "lower limit"]);
    let msg = parse_err(&PLANAR_PUSHING.replace("name = \"pusher_y\"", "name = \"pusher_x\""));
    contains_all(&msg, &["duplicate coordinate name", "pusher_x"]);
    let msg =
        parse_err(&PLANAR_PUSHING.replace("role = \"robot\"", "role = \"robot\"\nparent = \"nowhere\""));
    contains_all(&msg, &["bodies[1].parent", "nowhere"]);
}

#[test]
fn dependent_object_joints_are_rejected() {
    let text = PLANAR_PUSHING.replace(
        "joint = \"planar\"              # coordinates box_x, box_y, box_theta",
        "joints = [{ name = \"a\", type = \"prismatic\", axis = [1.0, 0.0] }, { name = \"b\", type = \"prismatic\", axis = [1.0, 0.0] }]",
    );
    let text = text.replace("start = [0.0, 0.0, 0.0, -0.7, 0.0]", "start = [0.0, 0.0, -0.7, 0.0]");
    let msg = parse_err(&text);
    contains_all(&msg, &["mass matrix", "singular"]);
}

#[test]
fn unsupported_shape_pairs_are_named() {
    let text = PLANAR_PUSHING.replace(
        "shapes = [{ type = \"sphere\", radius = 0.1 }]",
        "shapes = [{ type = \"box\", size = [0.2, 0.2] }]",
    );
    let msg = parse_err(&text);
    contains_all(&msg, &["contacts", "box (box) - pusher (box)", "no signed-distance routine"]);
}

fn cli() -> Command {
    Command::cargo_bin("contactplan").unwrap()
}

fn fails_cleanly(args: &[&str], expect: &[&str]) {
    let out = cli().args(args).output().unwrap();
    let code = out.status.code().unwrap();
    assert_eq!(code, 2, "bad input exits with code 2 (no panic)");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    for e in expect {
        assert!(err.contains(e), "`{e}` missing from: {err}");
    }
}

#[test]
fn cli_rejects_bad_vectors_and_values() {
    fails_cleanly(
        &["step", "--q", "0,0,0,-0.65", "--u", "-0.45,0.05"],
        &["--q", "expected 5 values", "got 4"],
    );
    fails_cleanly(&["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,nan"], &["--u", "finite"]);
    fails_cleanly(&["step", "--q", "0,0,0,-0.65,x", "--u", "-0.45,0"], &["--q", "`x` is not a number"]);
    fails_cleanly(&["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0", "--kappa", "-1"], &["--kappa", "-1"]);
    fails_cleanly(
        &["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0", "--mode", "exact", "--gradients"],
        &["--gradients", "smoothed"],
    );
    fails_cleanly(
        &["step", "--task", "no/such/file.toml", "--q", "0", "--u", "0"],
        &["no/such/file.toml", "cannot read"],
    );
    fails_cleanly(&["step", "--q", "0,0,0,-0.65,0", "--u", "-0.45,0", "--mode", "sideways"], &["--mode"]);
}

fn temp_file(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn cli_names_the_task_file_field_and_value() {
    let p =
        temp_file("unknown_key.toml", &PLANAR_PUSHING.replace("kappa = 100.0", "kappa = 100.0\nkapa = 10.0"));
    fails_cleanly(
        &["step", "--task", p.to_str().unwrap(), "--q", "0,0,0,-0.65,0", "--u", "-0.45,0"],
        &["unknown_key.toml", "unknown field `kapa`"],
    );
    let p = temp_file("nan_mass.toml", &PLANAR_PUSHING.replace("mass = 5.0", "mass = nan"));
    fails_cleanly(
        &["step", "--task", p.to_str().unwrap(), "--q", "0,0,0,-0.65,0", "--u", "-0.45,0"],
        &["nan_mass.toml", "bodies[0].mass", "NaN"],
    );
}

#[test]
fn cli_reports_a_penetrating_start_no_step_can_resolve() {
    let text = common::SQUEEZE_TASK;
    let p = temp_file("squeeze.toml", text);
    for mode in ["smoothed", "exact"] {
        fails_cleanly(
            &["step", "--task", p.to_str().unwrap(), "--q", "0,0,0,0", "--u", "0", "--mode", mode],
            &["--q", "0,0,0,0", "penetrates", "ball - left_wall", "phi = -0.05"],
        );
    }
}

#[test]
fn model_from_spec_itself_rejects_unsupported_shape_pairs() {
    use contactplan::model::{Model, ModelSpec};
    use contactplan::task::TaskFile;
    let spec = |text: &str| {
        let f: TaskFile = toml::from_str(text).unwrap();
        ModelSpec { system: f.task, bodies: f.bodies, world: f.world, contacts: f.contacts }
    };
    assert!(Model::from_spec(&spec(PLANAR_PUSHING)).is_ok());
    let boxes = PLANAR_PUSHING.replace(
        "shapes = [{ type = \"sphere\", radius = 0.1 }]",
        "shapes = [{ type = \"box\", size = [0.2, 0.2] }]",
    );
    let e = Model::from_spec(&spec(&boxes)).unwrap_err();
    assert_eq!(e.field, "contacts");
    contains_all(&e.to_string(), &["box (box) - pusher (box)", "no signed-distance routine", "exclude"]);
    // Excluding the pair leaves no pair at all, which is its own error, not an infinite phi.
    let excluded = boxes.replace("[contacts]\n", "[contacts]\nexclude = [[\"box\", \"pusher\"]]\n");
    let e = Model::from_spec(&spec(&excluded)).unwrap_err();
    contains_all(&e.to_string(), &["contacts", "no contact pairs"]);
}

#[test]
fn pair_supported_is_exactly_where_signed_distance_is_implemented() {
    use contactplan::geometry::{pair_supported, signed_distance};
    use contactplan::math::{Pose, V3};
    use contactplan::model::Shape;
    let shapes = [
        Shape::Sphere { radius: 0.1 },
        Shape::Box { half: [0.2, 0.3, f64::INFINITY] },
        Shape::Capsule { radius: 0.1, half_length: 0.2 },
    ];
    let mut pb = Pose::<f64>::identity();
    pb.pos = V3::new(1.0, 0.5, 0.0);
    for a in &shapes {
        for b in &shapes {
            let d = signed_distance(a, &Pose::identity(), b, &pb, [1.0, 0.0, 0.0]);
            assert_eq!(
                pair_supported(a, b),
                d.phi.is_finite(),
                "{} - {}: phi {}",
                a.type_name(),
                b.type_name(),
                d.phi
            );
        }
    }
}
