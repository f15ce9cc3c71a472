//! Model files in planar tasks: a URDF arm that moves in the task plane loads into a planar
//! task with the same kinematics as in 3D; one file serves twice with name prefixes; per-joint
//! stiffness; objects from files get the planar joint; and a model that leaves the plane is an
//! error naming what leaves it. The planar bimanual task is built from such files alone.

mod common;

use contactplan::math::V3;
use contactplan::model::{
    BodySpec, ContactsSpec, Frames, Model, ModelFileSpec, ModelSpec, Plane, Role, Shape, SystemSpec,
    WorldSpec, append_model_bodies,
};
use contactplan::task::Task;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn entry(text: &str) -> ModelFileSpec {
    toml::from_str(text).unwrap_or_else(|e| panic!("{e}"))
}

/// A model of `entries` (files relative to `dir`) and `bodies`, in `plane`.
fn build(
    plane: Plane,
    dir: &Path,
    entries: &[ModelFileSpec],
    mut bodies: Vec<BodySpec>,
) -> Result<Model, String> {
    append_model_bodies(entries, dir, plane, &mut bodies).map_err(|e| e.to_string())?;
    let system = SystemSpec {
        name: "planar_models".into(),
        description: String::new(),
        plane,
        gravity: None,
        unactuated_mass_scale: None,
    };
    let spec = ModelSpec { system, bodies, world: WorldSpec::default(), contacts: ContactsSpec::default() };
    Model::from_spec(&spec).map_err(|e| e.to_string())
}

fn data() -> PathBuf {
    root().join("tests/data/models")
}

fn frames(model: &Model, q: &[f64]) -> Frames<f64> {
    let mut f = Frames::default();
    model.frames_into(q, &mut f);
    f
}

/// World points of every geometry: its origin and the ends of its local first axis (0.1 m).
fn points(m: &Model, q: &[f64]) -> Vec<(String, [[f64; 3]; 3])> {
    let f = frames(m, q);
    (0..m.geometries.len())
        .map(|g| {
            let p = m.geometry_pose(&f, g);
            let at = |x: f64| p.apply(&V3::cst([x, 0.0, 0.0])).re();
            (m.geometries[g].name.clone(), [at(0.0), at(0.1), at(-0.1)])
        })
        .collect()
}

/// Deterministic pseudo-random joint angles within the limits (no RNG crate needed here).
fn angles(m: &Model, k: usize) -> Vec<f64> {
    m.robot_limits()
        .iter()
        .enumerate()
        .map(|(j, [lo, hi])| {
            let t = ((k * 7919 + j * 104_729) % 1000) as f64 / 1000.0;
            lo + t * (hi - lo)
        })
        .collect()
}

#[test]
fn a_planar_urdf_arm_has_the_same_kinematics_in_a_planar_task_as_in_3d() {
    // The weld's yaw and offset are allowed in the x-y plane; the capsules lie in the plane.
    let text = "file = \"planar_arm.urdf\"\nweld = { xyz = [0.1, -0.2, 0.0], rpy = [0.0, 0.0, 0.4] }\nkp = 5.0\ncontinuous_limits = [-2.5, 2.5]";
    let planar = build(Plane::Xy, &data(), &[entry(text)], vec![]).unwrap();
    let space = build(Plane::Space, &data(), &[entry(text)], vec![]).unwrap();
    assert_eq!(planar.coordinate_names(), space.coordinate_names());
    assert_eq!(planar.robot_limits(), space.robot_limits());
    assert_eq!(planar.kp, space.kp);
    assert_eq!(planar.geometries.len(), space.geometries.len());
    for (a, b) in planar.geometries.iter().zip(&space.geometries) {
        assert_eq!(a.name, b.name);
        match (&a.shape, &b.shape) {
            (Shape::Sphere { radius: r }, Shape::Sphere { radius: s }) => assert_eq!(r, s),
            (Shape::Capsule { radius: r, half_length: l }, Shape::Capsule { radius: s, half_length: k }) => {
                assert_eq!((r, l), (s, k))
            }
            other => panic!("{}: shapes differ: {other:?}", a.name),
        }
    }
    for k in 0..20 {
        let q = angles(&planar, k);
        for ((name, p), (_, s)) in points(&planar, &q).iter().zip(points(&space, &q)) {
            // Spheres: only the centre is meaningful; capsules: the segment, either direction.
            for (i, (x, y)) in p.iter().zip(&s).enumerate() {
                let same = (0..3).all(|c| (x[c] - y[c]).abs() < 1e-12);
                let flipped = i > 0 && (0..3).all(|c| (x[c] - s[3 - i][c]).abs() < 1e-12);
                let sphere = name.ends_with("/base") || name.ends_with("/pad");
                assert!(same || flipped || (sphere && i > 0), "{name} at {q:?}: {p:?} vs {s:?}");
            }
        }
    }
}

#[test]
fn one_file_twice_with_prefixes_and_per_joint_stiffness() {
    let dir = root().join("planners/models");
    let arm = |prefix: &str, y: f64| {
        entry(&format!(
            "file = \"planar_arm_3link.urdf\"\nprefix = \"{prefix}\"\nweld = {{ xyz = [0.0, {y}, 0.0] }}\nkp = {{ j1 = 800.0, j2 = 600.0, j3 = 200.0 }}"
        ))
    };
    let m = build(Plane::Xy, &dir, &[arm("left_", 0.3), arm("right_", -0.3)], vec![]).unwrap();
    let names: Vec<&str> = m.robot_joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["left_j1", "left_j2", "left_j3", "right_j1", "right_j2", "right_j3"]);
    assert_eq!(m.kp, [800.0, 600.0, 200.0, 800.0, 600.0, 200.0]);
    assert!(m.bodies.iter().all(|b| b.role == Role::Robot));
    assert!(
        m.geometries.iter().any(|g| g.name == "left_hand/tip")
            && m.geometries.iter().any(|g| g.name == "right_hand/tip")
    );
    // Forward kinematics of the tips against the file's link lengths (0.42, 0.40, 0.16).
    for k in 0..10 {
        let q = angles(&m, k);
        let f = frames(&m, &q);
        for (arm, y, qs) in [("left", 0.3, &q[0..3]), ("right", -0.3, &q[3..6])] {
            let g = m.geometries.iter().position(|g| g.name == format!("{arm}_hand/tip")).unwrap();
            let p = m.geometry_pose(&f, g).pos.re();
            let (a1, a2, a3) = (qs[0], qs[0] + qs[1], qs[0] + qs[1] + qs[2]);
            let x = 0.42 * a1.cos() + 0.40 * a2.cos() + 0.16 * a3.cos();
            let yy = y + 0.42 * a1.sin() + 0.40 * a2.sin() + 0.16 * a3.sin();
            assert!(
                (p[0] - x).abs() < 1e-12 && (p[1] - yy).abs() < 1e-12 && p[2] == 0.0,
                "{arm} {q:?}: {p:?}"
            );
        }
    }
    // The same file twice without prefixes clashes, by name.
    let plain = entry("file = \"planar_arm_3link.urdf\"\nweld = {}\nkp = 1.0");
    let e = build(Plane::Xy, &dir, &[plain.clone(), plain], vec![]).unwrap_err();
    assert!(e.contains("models[1].file") && e.contains("\"base\"") && e.contains("clashes"), "{e}");
}

#[test]
fn bad_prefixes_and_stiffness_tables_are_errors_by_name() {
    let dir = root().join("planners/models");
    let cases = [
        ("prefix = \"left arm\"\nkp = 1.0", &["models[0].prefix", "left arm"][..]),
        ("prefix = \"\"\nkp = 1.0", &["models[0].prefix"][..]),
        ("kp = { j1 = 1.0, j2 = 1.0 }", &["models[0].kp.j3", "every movable joint"][..]),
        (
            "kp = { j1 = 1.0, j2 = 1.0, j3 = 1.0, j4 = 1.0 }",
            &["models[0].kp.j4", "no movable joint", "j3"][..],
        ),
        ("kp = { j1 = 1.0, j2 = -1.0, j3 = 1.0 }", &["models[0].kp.j2", "-1"][..]),
        ("kp = { j1 = 1.0, j2 = nan, j3 = 1.0 }", &["models[0].kp.j2", "NaN"][..]),
    ];
    for (extra, expect) in cases {
        let e = entry(&format!("file = \"planar_arm_3link.urdf\"\nweld = {{}}\n{extra}"));
        let err = build(Plane::Xy, &dir, &[e], vec![]).unwrap_err();
        for x in expect {
            assert!(err.contains(x), "{extra}: `{x}` missing from: {err}");
        }
    }
}

/// A copy of `planar_arm.urdf` with `from` replaced by `to` (once), in a scratch folder.
fn edited(name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(data().join("planar_arm.urdf")).unwrap();
    assert!(text.contains(from), "{from}");
    let dir = std::env::temp_dir().join(format!("contactplan-planar-models-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{name}.urdf")), text.replacen(from, to, 1)).unwrap();
    dir
}

#[test]
fn a_model_that_leaves_the_plane_is_an_error_naming_what_leaves_it() {
    let e = |name: &str, weld: &str| {
        entry(&format!("file = \"{name}.urdf\"\nweld = {weld}\nkp = 5.0\ncontinuous_limits = [-2.5, 2.5]"))
    };
    let axis = "<axis xyz=\"0 0 1\"/>\n    <limit lower=\"-3.0\"";
    let cases: Vec<(PathBuf, &str, &str, Vec<&str>)> = vec![
        // A tilted weld: the plane normal no longer stays the normal.
        (
            data(),
            "planar_arm",
            "{ rpy = [0.3, 0.0, 0.0] }",
            vec!["link \"arm_base\"", "the weld", "rotate only about the normal"],
        ),
        // A revolute axis in the plane, and one along -z (with the fix).
        (
            edited("axis_y", axis, "<axis xyz=\"0 1 0\"/>\n    <limit lower=\"-3.0\""),
            "axis_y",
            "{}",
            vec!["joint \"arm_j1\"", "[0.0, 1.0, 0.0]", "plane normal"],
        ),
        (
            edited("axis_minus_z", axis, "<axis xyz=\"0 0 -1\"/>\n    <limit lower=\"-3.0\""),
            "axis_minus_z",
            "{}",
            vec!["joint \"arm_j1\"", "flip the axis"],
        ),
        // A joint pose tilted about x.
        (
            edited("tilted_joint", "<origin xyz=\"0.3 0 0\"/>", "<origin xyz=\"0.3 0 0\" rpy=\"0.2 0 0\"/>"),
            "tilted_joint",
            "{}",
            vec!["link \"arm_link2\"", "its joint's pose"],
        ),
        // A capsule standing up out of the plane.
        (
            edited("standing_capsule", "rpy=\"0 1.5707963267948966 0\"", "rpy=\"0 0 0\""),
            "standing_capsule",
            "{}",
            vec!["collision \"arm_link1/body\"", "capsule's axis", "leaves the plane"],
        ),
    ];
    for (dir, name, weld, expect) in cases {
        let err = build(Plane::Xy, &dir, &[e(name, weld)], vec![]).unwrap_err();
        for x in expect.iter().chain(&["models[0].file", "task.plane = \"xy\""]) {
            assert!(err.contains(x), "{name}: `{x}` missing from: {err}");
        }
    }
}

#[test]
fn an_object_file_in_a_planar_task_gets_the_planar_joint_and_its_inertia_about_the_normal() {
    // A sphere-only arm (the box pairs with spheres only) and the object by absolute path.
    let arm = entry("file = \"planar_arm_3link.urdf\"\nweld = {}\nkp = 5.0");
    let object = entry(&format!("file = \"{}\"", data().join("box_object.urdf").display()));
    let m = build(Plane::Xy, &root().join("planners/models"), &[arm, object], vec![]).unwrap();
    assert_eq!(&m.coordinate_names()[..3], ["crate_x", "crate_y", "crate_theta"]);
    let b = m.body_index("crate").unwrap();
    assert_eq!(m.bodies[b].mass, 0.5);
    // izz = 3e-3 about the centre of mass (the inertial frame's yaw leaves z alone).
    assert!((m.bodies[b].inertia[2][2] - 3e-3).abs() < 1e-15, "{:?}", m.bodies[b].inertia);
    // The box keeps its x-y sides; the centre of mass is the body origin, so the shape moves
    // by -com; the side along the normal is unbounded in a planar task.
    let g = m.geometries.iter().position(|g| g.name == "crate/shell").unwrap();
    let Shape::Box { half } = m.geometries[g].shape else { panic!("not a box") };
    assert_eq!((half[0], half[1]), (0.05, 0.04));
    assert!(half[2].is_infinite());
    let p = m.geometries[g].local.pos.re();
    assert!((p[0] + 0.01).abs() < 1e-15 && (p[1] + 0.02).abs() < 1e-15, "{p:?}");
}

#[test]
fn the_planar_bimanual_task_loads_from_its_files_and_its_start_is_clear_of_the_box() {
    let task = Task::load(&root().join("planners/planar_bimanual.toml")).unwrap_or_else(|e| panic!("{e}"));
    let m = &task.model;
    assert_eq!(
        m.coordinate_names(),
        ["box_x", "box_y", "box_theta", "left_j1", "left_j2", "left_j3", "right_j1", "right_j2", "right_j3"]
    );
    assert_eq!(m.kp, [800.0, 600.0, 200.0, 800.0, 600.0, 200.0]);
    // 2 x 11 spheres and the box; pairs: the box with all 22 spheres, the arms with each
    // other (10 x 10 movable, each base sphere with the other arm's 10), and within an arm
    // nothing (one chain, exclude_ancestors).
    assert_eq!(m.geometries.len(), 23);
    assert_eq!(m.pairs.len(), 22 + 100 + 2 * 10);
    // At the start every arm geometry is at least 10 cm from the box.
    let q = &task.query.start;
    let phi = min_phi(m, q, true);
    assert!(phi > 0.1 && phi < 0.2, "{phi}");
}

#[test]
fn the_planar_bimanual_task_is_planned_unchanged_and_its_path_replays_exactly() {
    use contactplan::planner::{PlanStatus, plan};
    let task = Task::load(&root().join("planners/planar_bimanual.toml")).unwrap_or_else(|e| panic!("{e}"));
    let g = task.goal_cost(&task.query.goal);
    let r = plan(&task.plan_problem(&g), 1, None, &mut ()).unwrap();
    assert_eq!(r.status, PlanStatus::Reached, "seed 1 reaches the quarter turn (README, plan --seed 1)");
    let regrasps = common::replay_path(&task, &r, None);
    assert!(regrasps >= 1, "the path regrasps (seed 1 does: 42 in the tree)");
    let end = &r.nodes[*r.path.last().unwrap()].q;
    assert!((end[2] - std::f64::consts::FRAC_PI_2).abs() < 0.05, "turned a quarter: {end:?}");
    // Every state on the path is free of deep penetration (the exact step keeps it apart).
    for &i in &r.path {
        let phi = min_phi(&task.model, &r.nodes[i].q, false);
        assert!(phi > -0.01, "node {i} ({:?}): {phi}", r.nodes[i].edge);
    }
}

/// The smallest signed distance over the pairs at `q` (only those with the object, body 0,
/// when `object_only`), every pair whatever `[contacts] max_distance` says.
fn min_phi(m: &Model, q: &[f64], object_only: bool) -> f64 {
    let f = frames(m, q);
    let on_object = |g: usize| m.geometries[g].body == Some(0);
    m.pairs
        .iter()
        .filter(|p| !object_only || on_object(p.a) || on_object(p.b))
        .map(|p| {
            contactplan::geometry::signed_distance(
                &m.geometries[p.a].shape,
                &m.geometry_pose(&f, p.a),
                &m.geometries[p.b].shape,
                &m.geometry_pose(&f, p.b),
                [1.0, 0.0, 0.0],
            )
            .phi
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_body_angle_is_for_planar_tasks_and_excludes_rpy() {
    let body = |extra: &str| -> BodySpec {
        toml::from_str(&format!(
            "name = \"arm\"\nrole = \"robot\"\nfriction = 1.0\n{extra}\njoints = [{{ name = \"j\", type = \"revolute\", limits = [-1.0, 1.0], kp = 1.0 }}]\nshapes = [{{ type = \"sphere\", radius = 0.1, position = [0.5, 0.0] }}]"
        ))
        .unwrap()
    };
    let disk: BodySpec = toml::from_str(
        "name = \"disk\"\nrole = \"object\"\njoint = \"planar\"\nmass = 1.0\ninertia = 0.1\nfriction = 1.0\nshapes = [{ type = \"sphere\", radius = 0.1, position = [3.0, 0.0] }]",
    )
    .unwrap();
    let with_disk = |b: BodySpec| vec![disk.clone(), b];
    // A quarter turn of the joint frame: the sphere at x = 0.5 in the link is at y = 0.5.
    let m = build(Plane::Xy, &data(), &[], with_disk(body("angle = 1.5707963267948966"))).unwrap();
    let g = m.geometries.iter().position(|g| g.name == "arm").unwrap();
    let p = m.geometry_pose(&frames(&m, &[0.0, 0.0, 0.0, 0.0]), g).pos.re();
    assert!(p[0].abs() < 1e-15 && (p[1] - 0.5).abs() < 1e-15, "{p:?}");
    let e =
        build(Plane::Xy, &data(), &[], with_disk(body("angle = 0.1\nrpy = [0.0, 0.0, 0.1]"))).unwrap_err();
    assert!(e.contains("bodies[1].rpy") && e.contains("not both"), "{e}");
    let e = build(Plane::Xy, &data(), &[], with_disk(body("angle = nan"))).unwrap_err();
    assert!(e.contains("bodies[1].angle") && e.contains("NaN"), "{e}");
}
