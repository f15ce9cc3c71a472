//! `[[models]]`: robots and objects from SDF and URDF files. The Allegro hand and ball load
//! with the file's names, limits and geometry; forward kinematics agrees with the file's own
//! model-frame poses (composed here independently, product of exponentials); the contact pairs
//! within 0.025 m at the reference states agree with Drake's; bad files give clear errors.

use contactplan::geometry::signed_distance;
use contactplan::model::{Frames, Model};
use contactplan::task::Task;
use nalgebra::{Rotation3, Unit, Vector3};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(rel)
}

fn allegro() -> Task {
    Task::load(&data("allegro_min.toml")).unwrap_or_else(|e| panic!("{e}"))
}

const HAND: &str = "planners/models/allegro_hand_description_right_spheres.sdf";

// ---------------------------------------------------------------------------------------------
// An independent reading of the SDF: link poses in the model frame (q = 0), joint axes in the
// model frame, parents, collision spheres.

struct SdfLink {
    pose: (Rotation3<f64>, Vector3<f64>),
    parent_joint: Option<(String, Vector3<f64>, String)>, // (joint, model-frame axis, parent)
    spheres: Vec<(String, Vector3<f64>, f64)>,
}

fn nums(s: &str) -> Vec<f64> {
    s.split_whitespace().map(|x| x.parse().unwrap()).collect()
}

fn pose6(v: &[f64]) -> (Rotation3<f64>, Vector3<f64>) {
    (Rotation3::from_euler_angles(v[3], v[4], v[5]), Vector3::new(v[0], v[1], v[2]))
}

fn el<'a, 'i>(n: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.is_element() && c.tag_name().name() == name)
}

fn read_sdf() -> std::collections::HashMap<String, SdfLink> {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(HAND)).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let mut links = std::collections::HashMap::new();
    for n in doc.descendants().filter(|n| n.tag_name().name() == "link") {
        let pose = el(n, "pose").map_or(pose6(&[0.0; 6]), |p| pose6(&nums(p.text().unwrap())));
        let mut spheres = Vec::new();
        for c in n.children().filter(|c| c.tag_name().name() == "collision") {
            let p = el(c, "pose").map_or(vec![0.0; 6], |p| nums(p.text().unwrap()));
            if let Some(s) = el(el(c, "geometry").unwrap(), "sphere") {
                let r = nums(el(s, "radius").unwrap().text().unwrap())[0];
                spheres.push((c.attribute("name").unwrap().to_string(), Vector3::new(p[0], p[1], p[2]), r));
            }
        }
        links.insert(n.attribute("name").unwrap().to_string(), SdfLink { pose, parent_joint: None, spheres });
    }
    for j in doc.descendants().filter(|n| n.tag_name().name() == "joint") {
        let child = el(j, "child").unwrap().text().unwrap().trim().to_string();
        let parent = el(j, "parent").unwrap().text().unwrap().trim().to_string();
        let xyz = el(el(j, "axis").unwrap(), "xyz").unwrap();
        assert_eq!(xyz.attribute("expressed_in"), Some("__model__"));
        let a = nums(xyz.text().unwrap());
        links.get_mut(&child).unwrap().parent_joint =
            Some((j.attribute("name").unwrap().to_string(), Vector3::new(a[0], a[1], a[2]), parent));
    }
    links
}

/// World position of a point given in link `link`'s frame, at joint values `q(joint name)`:
/// `p_W = R_weld T_1(q_1) .. T_k(q_k) p_M`, each `T_j` the rotation about joint j's model-frame
/// axis through the child link's origin at q = 0 (product of exponentials).
fn world_point(
    links: &std::collections::HashMap<String, SdfLink>,
    link: &str,
    p_link: Vector3<f64>,
    q: &dyn Fn(&str) -> f64,
) -> Vector3<f64> {
    let l = &links[link];
    let mut p = l.pose.0 * p_link + l.pose.1; // model frame at q = 0
    let mut cur = link.to_string();
    while let Some((joint, axis, parent)) = &links[&cur].parent_joint {
        let origin = links[&cur].pose.1;
        let rot = Rotation3::from_axis_angle(&Unit::new_normalize(*axis), q(joint));
        p = rot * (p - origin) + origin;
        cur = parent.clone();
    }
    Rotation3::from_euler_angles(0.0, -std::f64::consts::FRAC_PI_2, 0.0) * p
}

fn frames(model: &Model, q: &[f64]) -> Frames<f64> {
    let mut f = Frames::default();
    model.frames_into(q, &mut f);
    f
}

#[test]
fn allegro_hand_and_ball_load_with_the_files_names_limits_and_geometry() {
    let task = allegro();
    let m = &task.model;
    assert_eq!((m.n_q, m.n_v, m.n_u_obj, m.n_v_obj, m.n_a), (23, 22, 7, 6, 16));
    let robot: Vec<&str> = m.robot_joints().iter().map(|j| j.name.as_str()).collect();
    let expected: Vec<String> = (0..16).map(|i| format!("joint_{i}")).collect();
    assert_eq!(robot, expected);
    assert!(m.kp.iter().all(|&k| k == 100.0));
    // Limits as in the file.
    let links = read_sdf();
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(HAND)).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    for j in doc.descendants().filter(|n| n.tag_name().name() == "joint") {
        let name = j.attribute("name").unwrap();
        let lim = j.descendants().find(|n| n.tag_name().name() == "limit").unwrap();
        let get =
            |k: &str| nums(lim.children().find(|c| c.tag_name().name() == k).unwrap().text().unwrap())[0];
        let ours = m.robot_joints().iter().find(|jj| jj.name == name).unwrap().limits;
        assert_eq!(ours, [get("lower"), get("upper")], "{name}");
    }
    // 19 geometries on the hand (palm box + 18 spheres) and the ball.
    let hand: Vec<&str> = m
        .geometries
        .iter()
        .filter(|g| m.geometry_body_name_of(g) != "sphere")
        .map(|g| g.name.as_str())
        .collect();
    assert_eq!(hand.len(), 19, "{hand:?}");
    let n_spheres = links.values().map(|l| l.spheres.len()).sum::<usize>();
    assert_eq!(n_spheres, 18);
    assert!(hand.contains(&"hand_root/hand_root_fixed_joint_lump__palm_link_collision"));
    assert!(hand.contains(&"link_5/link_1_collision_2"));
    let ball = m.body_index("sphere").unwrap();
    assert_eq!(m.bodies[ball].mass, 1.0);
    assert_eq!(m.bodies[ball].inertia, [[0.001, 0.0, 0.0], [0.0, 0.001, 0.0], [0.0, 0.0, 0.001]]);
    assert_eq!(
        m.coordinate_names()[..7],
        ["sphere_qw", "sphere_qx", "sphere_qy", "sphere_qz", "sphere_x", "sphere_y", "sphere_z"]
    );
    assert!(m.bodies.iter().all(|b| b.friction == 1.0));
}

trait BodyNameOf {
    fn geometry_body_name_of(&self, g: &contactplan::model::Geometry) -> &str;
}

impl BodyNameOf for Model {
    fn geometry_body_name_of(&self, g: &contactplan::model::Geometry) -> &str {
        g.body.map_or("world", |b| self.bodies[b].name.as_str())
    }
}

#[test]
fn allegro_forward_kinematics_matches_the_files_model_frame_poses() {
    let task = allegro();
    let m = &task.model;
    let links = read_sdf();
    let names = m.coordinate_names();
    let starts = [task.query.start.clone(), {
        let mut q = task.query.start.clone();
        q[7..].iter_mut().for_each(|x| *x = 0.0);
        q
    }];
    let mut checked = 0;
    for q in &starts {
        let f = frames(m, q);
        let qj = |j: &str| q[names.iter().position(|n| n == j).unwrap()];
        for (g, geom) in m.geometries.iter().enumerate() {
            let body = m.geometry_body_name_of(geom);
            let Some(l) = links.get(body) else { continue };
            let Some(s) = l.spheres.iter().find(|s| geom.name == format!("{body}/{}", s.0)) else { continue };
            let theirs = world_point(&links, body, s.1, &qj);
            let ours = m.geometry_pose(&f, g).pos.re();
            let d = (Vector3::from(ours) - theirs).norm();
            assert!(d < 1e-12, "{} at q {:?}: ours {ours:?}, file {theirs:?}", geom.name, &q[7..]);
            checked += 1;
        }
    }
    assert_eq!(checked, 36);
}

#[test]
fn allegro_pairs_within_tolerance_match_the_reference() {
    let task = allegro();
    let m = &task.model;
    assert_eq!(m.max_distance, 0.025);
    let path = data("allegro_hand_ball_steps.json");
    let reference: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let steps = reference["steps"].as_array().unwrap();
    assert!(!steps.is_empty());
    for (s, step) in steps.iter().enumerate() {
        let q: Vec<f64> = step["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let f = frames(m, &q);
        let mut ours: Vec<(String, String, f64)> = Vec::new();
        for p in &m.pairs {
            let (ga, gb) = (&m.geometries[p.a], &m.geometries[p.b]);
            let sd = signed_distance(
                &ga.shape,
                &m.geometry_pose(&f, p.a),
                &gb.shape,
                &m.geometry_pose(&f, p.b),
                [0.0, 0.0, 1.0],
            );
            if sd.phi <= m.max_distance {
                let (mut a, mut b) =
                    (m.geometry_body_name_of(ga).to_string(), m.geometry_body_name_of(gb).to_string());
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                ours.push((a, b, sd.phi));
            }
        }
        let mut theirs: Vec<(String, String, f64)> = step["pairs_within_tolerance"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let (mut a, mut b) = (p[0].as_str().unwrap().to_string(), p[1].as_str().unwrap().to_string());
                if a > b {
                    std::mem::swap(&mut a, &mut b);
                }
                (a, b, p[2].as_f64().unwrap())
            })
            .collect();
        let key = |x: &(String, String, f64), y: &(String, String, f64)| {
            (&x.0, &x.1).cmp(&(&y.0, &y.1)).then(x.2.total_cmp(&y.2))
        };
        ours.sort_by(key);
        theirs.sort_by(key);
        let names =
            |v: &[(String, String, f64)]| v.iter().map(|x| (x.0.clone(), x.1.clone())).collect::<Vec<_>>();
        assert_eq!(names(&ours), names(&theirs), "step {s}: pairs within 0.025 m");
        for (o, t) in ours.iter().zip(&theirs) {
            assert!(
                (o.2 - t.2).abs() < 1e-9,
                "step {s}: {} - {}: phi {} vs reference {}",
                o.0,
                o.1,
                o.2,
                t.2
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// URDF and small SDF models through the API.

use contactplan::math::V3;
use contactplan::model::{
    ContactsSpec, ModelFileSpec, ModelSpec, Plane, Role, Shape, SystemSpec, WorldSpec, append_model_bodies,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

fn entry(text: &str) -> ModelFileSpec {
    toml::from_str(text).unwrap_or_else(|e| panic!("{e}"))
}

fn build(entries: &[ModelFileSpec]) -> Result<Model, String> {
    build_with(entries, ContactsSpec::default())
}

fn build_with(entries: &[ModelFileSpec], contacts: ContactsSpec) -> Result<Model, String> {
    let mut bodies = Vec::new();
    append_model_bodies(entries, &data("models"), Plane::Space, &mut bodies).map_err(|e| e.to_string())?;
    let system = SystemSpec {
        name: "model_files".into(),
        description: String::new(),
        plane: Plane::Space,
        gravity: None,
        unactuated_mass_scale: None,
    };
    let spec = ModelSpec { system, bodies, world: WorldSpec::default(), contacts };
    Model::from_spec(&spec).map_err(|e| e.to_string())
}

fn iso(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn turn(axis: [f64; 3], q: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::from(axis)), q),
    )
}

fn geometry(m: &Model, name: &str) -> usize {
    m.geometries.iter().position(|g| g.name == name).unwrap_or_else(|| panic!("no geometry {name}"))
}

fn close(a: [f64; 3], b: Vector3<f64>, tol: f64) -> bool {
    (Vector3::from(a) - b).norm() < tol
}

#[test]
fn urdf_two_link_arm_follows_the_files_joint_origins_and_axes() {
    let e =
        entry("file = \"two_link.urdf\"\nweld = { xyz = [0.1, 0.0, 0.2], rpy = [0.0, 0.0, 0.5] }\nkp = 10.0");
    let m = build(&[e]).unwrap();
    let names: Vec<&str> = m.robot_joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["shoulder", "elbow"]);
    assert_eq!(m.robot_limits(), vec![[-1.5, 1.5], [0.0, 2.0]]);
    assert!(m.bodies.iter().all(|b| b.role == Role::Robot && b.mass == 0.0), "robots are massless");
    let weld = iso([0.1, 0.0, 0.2], [0.0, 0.0, 0.5]);
    for q in [[0.0, 0.0], [0.7, 1.3], [-1.2, 0.4]] {
        let f = frames(&m, &q);
        let upper = weld * iso([0.0, 0.0, 0.1], [0.0, 0.3, 0.2]) * turn([0.0, 1.0, 0.0], q[0]);
        let lower = upper * iso([0.0, 0.0, 0.3], [0.1, 0.0, -0.4]) * turn([1.0, 1.0, 0.0], q[1]);
        // The sphere.
        let tip = m.geometry_pose(&f, geometry(&m, "lower/tip")).pos.re();
        assert!(close(tip, (lower * Point3::new(0.02, 0.0, 0.2)).coords, 1e-12), "{q:?}: {tip:?}");
        // The capsule's end points (along its local z in the file, along our first axis).
        let g = geometry(&m, "upper/upper_capsule");
        let Shape::Capsule { radius, half_length } = m.geometries[g].shape else { panic!("not a capsule") };
        assert_eq!((radius, half_length), (0.03, 0.15));
        let pose = m.geometry_pose(&f, g);
        let col = upper * iso([0.0, 0.0, 0.15], [0.2, 0.0, 0.0]);
        let ends =
            [pose.apply(&V3::cst([0.15, 0.0, 0.0])).re(), pose.apply(&V3::cst([-0.15, 0.0, 0.0])).re()];
        let theirs =
            [(col * Point3::new(0.0, 0.0, 0.15)).coords, (col * Point3::new(0.0, 0.0, -0.15)).coords];
        let same = |a: usize, b: usize| close(ends[a], theirs[b], 1e-12);
        assert!((same(0, 0) && same(1, 1)) || (same(0, 1) && same(1, 0)), "{q:?}: {ends:?} vs {theirs:?}");
        // The box: same axes as the file's.
        let gb = geometry(&m, "base/base_box");
        let pb = m.geometry_pose(&f, gb);
        let theirs_box = weld * iso([0.0, 0.0, 0.05], [0.0, 0.0, 0.1]);
        let r = theirs_box.rotation.to_rotation_matrix();
        for i in 0..3 {
            for j in 0..3 {
                assert!((pb.rot.r[i].get(j) - r[(i, j)]).abs() < 1e-12);
            }
        }
        assert!(close(pb.pos.re(), theirs_box.translation.vector, 1e-12));
        let Shape::Box { half } = m.geometries[gb].shape else { panic!("not a box") };
        assert_eq!(half, [0.1, 0.075, 0.05]);
    }
}

#[test]
fn urdf_planar_arm_with_a_continuous_and_a_fixed_joint() {
    let e = entry(
        "file = \"planar_arm.urdf\"\nweld = {}\nkp = 5.0\nfriction = 0.7\ncontinuous_limits = [-2.5, 2.5]",
    );
    let m = build(&[e]).unwrap();
    let names: Vec<&str> = m.robot_joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["arm_j1", "arm_j2"]);
    assert_eq!(m.robot_limits(), vec![[-3.0, 3.0], [-2.5, 2.5]]);
    let tip = m.body_index("arm_tip").unwrap();
    assert!(m.bodies[tip].joints.is_empty(), "a fixed joint gives a body without joints");
    assert_eq!(m.bodies[m.bodies[tip].parent.unwrap()].name, "arm_link2");
    assert!(m.bodies.iter().all(|b| b.friction == 0.7));
    for q in [[0.0, 0.0], [0.4, -1.1], [2.9, 2.4]] {
        let f = frames(&m, &q);
        let p = m.geometry_pose(&f, geometry(&m, "arm_tip/pad")).pos.re();
        let expected = Vector3::new(
            0.3 * q[0].cos() + 0.2 * (q[0] + q[1]).cos(),
            0.3 * q[0].sin() + 0.2 * (q[0] + q[1]).sin(),
            0.0,
        );
        assert!(close(p, expected, 1e-12), "{q:?}: {p:?} vs {expected:?}");
        // The link capsules lie in the plane, along the links.
        let g = geometry(&m, "arm_link1/body");
        let pose = m.geometry_pose(&f, g);
        let end = pose.apply(&V3::cst([0.15, 0.0, 0.0])).re();
        let start = pose.apply(&V3::cst([-0.15, 0.0, 0.0])).re();
        let link = Vector3::new(0.3 * q[0].cos(), 0.3 * q[0].sin(), 0.0);
        assert!(
            (close(end, link, 1e-12) && close(start, Vector3::zeros(), 1e-12))
                || (close(start, link, 1e-12) && close(end, Vector3::zeros(), 1e-12)),
            "{q:?}: {start:?} {end:?}"
        );
    }
}

#[test]
fn objects_have_their_body_frame_at_the_centre_of_mass() {
    let arm = entry("file = \"planar_arm.urdf\"\nweld = {}\nkp = 5.0\ncontinuous_limits = [-2.5, 2.5]");
    let crate_ = entry("file = \"box_object.urdf\"\nfriction = 0.3");
    let rod = entry("file = \"rod_object.sdf\"\nfriction = 0.9");
    // The shape pairs without a signed-distance routine stay out.
    let exclude = [
        ["crate", "rod"],
        ["crate", "arm_link1"],
        ["crate", "arm_link2"],
        ["rod", "arm_link1"],
        ["rod", "arm_link2"],
    ];
    let contacts =
        ContactsSpec { exclude: exclude.map(|p| p.map(String::from)).to_vec(), ..ContactsSpec::default() };
    let m = build_with(&[arm, crate_, rod], contacts).unwrap();
    assert_eq!(m.n_u_obj, 14);
    let names = m.coordinate_names();
    assert_eq!(names[..7], ["crate_qw", "crate_qx", "crate_qy", "crate_qz", "crate_x", "crate_y", "crate_z"]);
    // URDF: inertial origin offset (0.01, 0.02, 0) and turned by 90 degrees about z.
    let b = &m.bodies[m.body_index("crate").unwrap()];
    assert_eq!((b.mass, b.friction), (0.5, 0.3));
    let expected = [[2e-3, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 3e-3]];
    let flat = |m: &[[f64; 3]; 3]| m.iter().flatten().copied().collect::<Vec<f64>>();
    for (x, y) in flat(&b.inertia).iter().zip(flat(&expected)) {
        assert!((x - y).abs() < 1e-15, "{:?}", b.inertia);
    }
    let g = &m.geometries[geometry(&m, "crate/shell")];
    assert!(close(g.local.pos.re(), Vector3::new(-0.01, -0.02, 0.0), 1e-15));
    // SDF: the file's friction wins over the entry's; the capsule stands along z.
    let r = &m.bodies[m.body_index("rod").unwrap()];
    assert_eq!((r.mass, r.friction), (0.2, 0.5));
    let q = m.neutral_q();
    let f = frames(&m, &q);
    let gr = geometry(&m, "rod/core");
    let pose = m.geometry_pose(&f, gr);
    let top = pose.apply(&V3::cst([0.05, 0.0, 0.0])).re();
    let bottom = pose.apply(&V3::cst([-0.05, 0.0, 0.0])).re();
    let (hi, lo) = (Vector3::new(0.0, 0.0, 0.04), Vector3::new(0.0, 0.0, -0.06));
    assert!(
        (close(top, hi, 1e-15) && close(bottom, lo, 1e-15))
            || (close(top, lo, 1e-15) && close(bottom, hi, 1e-15))
    );
}

#[test]
fn unsupported_geometry_can_be_skipped_and_is_listed() {
    let dir = scratch("skip");
    let sdf = sdf_model(
        r#"<link name="base"><collision name="m"><geometry><mesh><uri>x.obj</uri></mesh></geometry></collision>
           <collision name="s"><geometry><sphere><radius>0.1</radius></sphere></geometry></collision></link>
           <link name="l1"><pose>0 0 0.2 0 0 0</pose><collision name="c"><geometry><cylinder><radius>0.1</radius><length>0.2</length></cylinder></geometry></collision></link>"#,
        &[revolute("j1", "base", "l1")],
    );
    std::fs::write(dir.join("skip.sdf"), sdf).unwrap();
    let e = entry("file = \"skip.sdf\"\nweld = {}\nkp = 1.0\nskip_unsupported_geometry = true");
    let loaded = e.load(0, &dir).unwrap();
    assert_eq!(loaded.skipped, ["base/m", "l1/c"]);
    assert_eq!(loaded.bodies.iter().map(|b| b.shapes.len()).sum::<usize>(), 1);
    let e = entry("file = \"skip.sdf\"\nweld = {}\nkp = 1.0");
    let err = e.load(0, &dir).unwrap_err().to_string();
    assert!(err.contains("link \"base\" collision \"m\" geometry: `mesh` is not supported"), "{err}");
    assert!(err.contains("models[0].skip_unsupported_geometry"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// Bad files: every message names the entry, the file as resolved, the element and the reason.

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan_model_files_{}_{name}", std::process::id()));
    std::fs::create_dir_all(dir.join("models")).unwrap();
    dir
}

fn revolute(name: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent>{parent}</parent><child>{child}</child>
           <axis><xyz expressed_in="__model__">0 1 0</xyz><limit><lower>-1</lower><upper>1</upper></limit></axis></joint>"#
    )
}

fn sdf_model(links: &str, joints: &[String]) -> String {
    format!(
        "<?xml version=\"1.0\"?>\n<sdf version=\"1.7\">\n<model name=\"m\">\n{links}\n{}\n</model>\n</sdf>\n",
        joints.join("\n")
    )
}

/// A two-link SDF robot with this collision geometry on the second link.
fn sdf_geometry(geometry: &str) -> String {
    sdf_model(
        &format!(
            r#"<link name="base"/>
<link name="l1"><pose>0 0 0.1 0 0 0</pose>
<collision name="tip"><geometry>{geometry}</geometry></collision></link>"#
        ),
        &[revolute("j1", "base", "l1")],
    )
}

/// Loads a task with one `[[models]]` entry for `file_name` (written with `text`) and the
/// entry's other fields `fields`; returns the error message.
fn task_error(case: &str, file_name: &str, text: &str, fields: &str) -> (String, PathBuf) {
    let dir = scratch(case);
    let model = dir.join("models").join(file_name);
    std::fs::write(&model, text).unwrap();
    let task = format!(
        "[task]\nname = \"t\"\nplane = \"3d\"\n\n[[models]]\nfile = \"models/{file_name}\"\n{fields}\n\n[query]\nstart = []\ngoal = []\nobject_bounds = []\n"
    );
    let path = dir.join("task.toml");
    std::fs::write(&path, task).unwrap();
    let result = Task::load(&path);
    let _ = std::fs::remove_dir_all(&dir);
    match result {
        Ok(_) => panic!("{case}: loaded"),
        Err(e) => (e.to_string(), model),
    }
}

fn robot_error(case: &str, text: &str) -> String {
    let (e, model) = task_error(case, &format!("{case}.sdf"), text, "weld = {}\nkp = 10.0");
    assert!(e.contains("models[0].file"), "{case}: {e}");
    assert!(e.contains(&model.display().to_string()), "{case}: {e}");
    e
}

fn has(e: &str, parts: &[&str]) {
    for p in parts {
        assert!(e.contains(p), "expected {p:?} in: {e}");
    }
}

#[test]
fn unsupported_geometry_is_an_error_naming_link_collision_and_type() {
    for (kind, geometry) in [
        ("mesh", "<mesh><uri>tip.obj</uri></mesh>"),
        ("cylinder", "<cylinder><radius>0.1</radius><length>0.2</length></cylinder>"),
        ("plane", "<plane><normal>0 0 1</normal></plane>"),
    ] {
        let e = robot_error(&format!("geometry_{kind}"), &sdf_geometry(geometry));
        has(&e, &["line 6: link \"l1\" collision \"tip\" geometry", &format!("`{kind}` is not supported")]);
    }
}

#[test]
fn bad_numbers_are_errors_naming_the_element_and_value() {
    let e = robot_error("radius_negative", &sdf_geometry("<sphere><radius>-0.1</radius></sphere>"));
    has(&e, &["link \"l1\" collision \"tip\" geometry radius = [-0.1]", "must be > 0"]);
    let e = robot_error("box_zero", &sdf_geometry("<box><size>0.1 0 0.1</size></box>"));
    has(&e, &["collision \"tip\" geometry size = [0.1, 0.0, 0.1]", "must be > 0"]);
    let e = robot_error("radius_nan", &sdf_geometry("<sphere><radius>nan</radius></sphere>"));
    has(&e, &["collision \"tip\" geometry sphere radius = \"nan\"", "finite"]);
    let e = robot_error("radius_word", &sdf_geometry("<sphere><radius>big</radius></sphere>"));
    has(&e, &["radius = \"big\"", "not a list of numbers"]);
    let bad_pose = sdf_model(
        r#"<link name="base"/><link name="l1"><pose>0 0 inf 0 0 0</pose></link>"#,
        &[revolute("j1", "base", "l1")],
    );
    let e = robot_error("pose_inf", &bad_pose);
    has(&e, &["link \"l1\" pose = \"0 0 inf 0 0 0\"", "finite"]);
    let short_pose = sdf_model(
        r#"<link name="base"/><link name="l1"><pose>0 0 1</pose></link>"#,
        &[revolute("j1", "base", "l1")],
    );
    let e = robot_error("pose_short", &short_pose);
    has(&e, &["link \"l1\" pose", "expected 6 numbers, got 3"]);
}

#[test]
fn unsupported_joint_types_are_errors() {
    for t in ["ball", "universal", "screw", "continuous"] {
        let text = sdf_model(
            r#"<link name="base"/><link name="l1"/>"#,
            &[format!(r#"<joint name="j1" type="{t}"><parent>base</parent><child>l1</child></joint>"#)],
        );
        let e = robot_error(&format!("joint_{t}"), &text);
        has(&e, &["joint \"j1\"", &format!("type = \"{t}\"")]);
        if t == "continuous" {
            has(&e, &["robot joints need limits", "models[0].continuous_limits"]);
        } else {
            has(&e, &["not supported"]);
        }
    }
}

#[test]
fn broken_trees_are_errors() {
    let links = r#"<link name="base"/><link name="a"/><link name="b"/>"#;
    let e = robot_error(
        "no_parent",
        &sdf_model(links, &[revolute("j1", "nowhere", "a"), revolute("j2", "a", "b")]),
    );
    has(&e, &["joint \"j1\"", "parent link \"nowhere\": no link with this name"]);
    let e = robot_error(
        "no_child",
        &sdf_model(links, &[revolute("j1", "base", "a"), revolute("j2", "a", "ghost")]),
    );
    has(&e, &["joint \"j2\"", "child link \"ghost\": no link with this name"]);
    let e = robot_error(
        "two_parents",
        &sdf_model(
            links,
            &[revolute("j1", "base", "a"), revolute("j2", "b", "a"), revolute("j3", "base", "b")],
        ),
    );
    has(&e, &["joint \"j2\"", "link \"a\" has two parents"]);
    let e = robot_error("cycle", &sdf_model(links, &[revolute("j1", "a", "b"), revolute("j2", "b", "a")]));
    has(&e, &["cycle"]);
    let two = r#"<link name="a"/><link name="b"/>"#;
    let e =
        robot_error("cycle_no_root", &sdf_model(two, &[revolute("j1", "a", "b"), revolute("j2", "b", "a")]));
    has(&e, &["cycle", "no root link"]);
    let e = robot_error("two_roots", &sdf_model(links, &[revolute("j1", "base", "a")]));
    has(&e, &["several root links", "\"b\""]);
}

#[test]
fn limits_are_required_and_ordered() {
    let no_limit = sdf_model(
        r#"<link name="base"/><link name="l1"/>"#,
        &[r#"<joint name="j1" type="revolute"><parent>base</parent><child>l1</child><axis><xyz>0 0 1</xyz></axis></joint>"#.into()],
    );
    let e = robot_error("no_limit", &no_limit);
    has(&e, &["joint \"j1\" limit: missing"]);
    let reversed = sdf_model(
        r#"<link name="base"/><link name="l1"/>"#,
        &[r#"<joint name="j1" type="revolute"><parent>base</parent><child>l1</child><axis><xyz>0 0 1</xyz><limit><lower>1</lower><upper>-1</upper></limit></axis></joint>"#.into()],
    );
    let e = robot_error("reversed_limit", &reversed);
    has(&e, &["joint \"j1\" limit = [1.0, -1.0]", "lower limit must be below upper limit"]);
}

#[test]
fn malformed_xml_and_missing_files_are_errors() {
    let e = robot_error(
        "malformed",
        "<?xml version=\"1.0\"?>\n<sdf version=\"1.7\">\n<model name=\"m\">\n<link name=\"a\">\n</model>\n</sdf>\n",
    );
    has(&e, &["malformed XML", "5:"]);
    // A missing file: the path as resolved and the entry's field.
    let dir = scratch("missing");
    let task = "[task]\nname = \"t\"\nplane = \"3d\"\n[[models]]\nfile = \"models/none.sdf\"\nweld = {}\nkp = 1.0\n[query]\nstart = []\ngoal = []\nobject_bounds = []\n";
    std::fs::write(dir.join("task.toml"), task).unwrap();
    let e = Task::load(&dir.join("task.toml")).unwrap_err().to_string();
    has(
        &e,
        &[
            "models[0].file",
            "\"models/none.sdf\"",
            &dir.join("models/none.sdf").display().to_string(),
            "cannot read",
        ],
    );
    // An unknown extension.
    let (e, _) = task_error("extension", "hand.xml", "<sdf/>", "weld = {}\nkp = 1.0");
    has(&e, &["models[0].file", "hand.xml", "expected the extension .sdf or .urdf"]);
    // Not a single model.
    let e = robot_error("world", "<sdf version=\"1.7\"><world name=\"w\"/></sdf>");
    has(&e, &["<world>: not supported"]);
    // Frames the loader does not implement.
    let rel = sdf_model(
        r#"<link name="base"/><link name="l1"><pose relative_to="base">0 0 1 0 0 0</pose></link>"#,
        &[revolute("j1", "base", "l1")],
    );
    let e = robot_error("relative_to", &rel);
    has(&e, &["link \"l1\" pose relative_to = \"base\"", "not supported"]);
}

#[test]
fn entry_fields_are_checked() {
    let robot = sdf_geometry("<sphere><radius>0.01</radius></sphere>");
    let (e, _) = task_error("no_kp", "r.sdf", &robot, "weld = {}");
    has(&e, &["models[0].kp", "missing", "robot"]);
    let (e, _) = task_error("kp_negative", "r.sdf", &robot, "weld = {}\nkp = -1.0");
    has(&e, &["models[0].kp", "-1.0", "> 0"]);
    let (e, _) =
        task_error("two_rpy", "r.sdf", &robot, "weld = { rpy = [0, 0, 0], rpy_deg = [0, 0, 0] }\nkp = 1.0");
    has(&e, &["models[0].weld.rpy_deg", "not both"]);
    let (e, _) = task_error("weld_short", "r.sdf", &robot, "weld = { xyz = [0, 0] }\nkp = 1.0");
    has(&e, &["models[0].weld.xyz", "expected 3 values"]);
    let (e, _) = task_error("unknown_key", "r.sdf", &robot, "weld = {}\nkp = 1.0\nstiffness = 3.0");
    has(&e, &["unknown field `stiffness`"]);
    // Without a weld the model is an object: links with inertials (massless ones fold into
    // their only child), no kp.
    let (e, _) = task_error("object_links", "r.sdf", &robot, "");
    has(&e, &["without `weld`", "massless link", "link \"l1\""]);
    let (e, _) = task_error("object_kp", "r.sdf", &robot, "kp = 3.0");
    has(&e, &["models[0].kp", "object"]);
    let lone = sdf_model(
        r#"<link name="lone"><collision name="c"><geometry><sphere><radius>0.1</radius></sphere></geometry></collision></link>"#,
        &[],
    );
    let (e, _) = task_error("object_inertial", "o.sdf", &lone, "");
    has(&e, &["link \"lone\"", "needs an <inertial>"]);
    // A planar task takes a model file only when it moves in the task plane (this joint turns
    // about y; tests/planar_models.rs has the rest).
    let dir = scratch("planar");
    std::fs::write(dir.join("r.sdf"), &robot).unwrap();
    let task = "[task]\nname = \"t\"\nplane = \"xy\"\n[[models]]\nfile = \"r.sdf\"\nweld = {}\nkp = 1.0\n[query]\nstart = []\ngoal = []\nobject_bounds = []\n";
    std::fs::write(dir.join("task.toml"), task).unwrap();
    let e = Task::load(&dir.join("task.toml")).unwrap_err().to_string();
    has(&e, &["models[0].file", "joint \"j1\"", "plane normal", "task.plane = \"xy\""]);
    let e = Task::parse(&task.replace("\"xy\"", "\"3d\""), "built-in:x").unwrap_err().to_string();
    has(&e, &["built-in tasks cannot take model files"]);
}

#[test]
fn names_must_not_clash_across_models() {
    let dir = scratch("clash");
    let robot = sdf_geometry("<sphere><radius>0.01</radius></sphere>");
    std::fs::write(dir.join("models/r.sdf"), &robot).unwrap();
    let task = "[task]\nname = \"t\"\nplane = \"3d\"\n[[models]]\nfile = \"models/r.sdf\"\nweld = {}\nkp = 1.0\n[[models]]\nfile = \"models/r.sdf\"\nweld = { xyz = [1, 0, 0] }\nkp = 1.0\n[query]\nstart = []\ngoal = []\nobject_bounds = []\n";
    std::fs::write(dir.join("task.toml"), task).unwrap();
    let e = Task::load(&dir.join("task.toml")).unwrap_err().to_string();
    has(&e, &["models[1].file", "link \"base\" clashes with models[0]"]);
}

#[test]
fn bad_urdf_files_are_errors() {
    let urdf = |body: &str| format!("<?xml version=\"1.0\"?>\n<robot name=\"r\">\n{body}\n</robot>\n");
    let two = |joint: &str| {
        urdf(&format!(
            "<link name=\"base\"/>\n<link name=\"l1\"><collision name=\"c\"><geometry><sphere radius=\"0.1\"/></geometry></collision></link>\n{joint}"
        ))
    };
    let err = |case: &str, text: &str, fields: &str| {
        let (e, model) = task_error(case, &format!("{case}.urdf"), text, fields);
        has(&e, &["models[0].file", &model.display().to_string()]);
        e
    };
    let robot = "weld = {}\nkp = 2.0";
    // A negative mass, even on a robot link whose mass the quasi-static model does not use.
    let e = err(
        "u_mass",
        &urdf(
            "<link name=\"base\"/>\n<link name=\"l1\"><inertial><mass value=\"-1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>\n<joint name=\"j\" type=\"fixed\"><parent link=\"base\"/><child link=\"l1\"/></joint>",
        ),
        robot,
    );
    has(&e, &["link \"l1\" inertial mass = -1", "must be finite and >= 0"]);
    let e = err(
        "u_continuous",
        &two(r#"<joint name="j" type="continuous"><parent link="base"/><child link="l1"/></joint>"#),
        robot,
    );
    has(&e, &["line 5: joint \"j\"", "type = \"continuous\"", "models[0].continuous_limits"]);
    for t in ["floating", "planar"] {
        let e = err(
            &format!("u_{t}"),
            &two(&format!(r#"<joint name="j" type="{t}"><parent link="base"/><child link="l1"/></joint>"#)),
            robot,
        );
        has(&e, &["joint \"j\"", &format!("type = \"{t}\""), "not supported"]);
    }
    let e = err(
        "u_no_limit",
        &two(
            r#"<joint name="j" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>"#,
        ),
        robot,
    );
    has(&e, &["joint \"j\" limit: missing"]);
    let e = err(
        "u_ghost",
        &two(r#"<joint name="j" type="fixed"><parent link="base"/><child link="ghost"/></joint>"#),
        robot,
    );
    has(&e, &["child link \"ghost\": no link with this name"]);
    let cyl = urdf(
        "<link name=\"base\"><collision name=\"can\"><geometry><cylinder radius=\"0.1\" length=\"0.2\"/></geometry></collision></link>",
    );
    let e = err("u_cylinder", &cyl, robot);
    has(&e, &["line 3: link \"base\" collision \"can\" geometry: `cylinder` is not supported"]);
    let neg = urdf(
        "<link name=\"base\"><collision><geometry><sphere radius=\"-1\"/></geometry></collision></link>",
    );
    let e = err("u_negative", &neg, robot);
    has(&e, &["link \"base\" collision \"collision_0\" geometry radius = [-1.0]", "must be > 0"]);
    let e = err("u_malformed", "<robot name=\"r\">\n<link name=\"a\">\n</robot>\n", robot);
    has(&e, &["malformed XML", "3:"]);
    let e = err(
        "u_object",
        &urdf(
            "<link name=\"ball\"><collision><geometry><sphere radius=\"0.1\"/></geometry></collision></link>",
        ),
        "",
    );
    has(&e, &["link \"ball\"", "needs an <inertial>"]);
    let e = err(
        "u_mimic",
        &two(
            r#"<joint name="j" type="revolute"><parent link="base"/><child link="l1"/><limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="k"/></joint>"#,
        ),
        robot,
    );
    has(&e, &["joint \"j\" mimic", "not supported"]);
}

#[test]
fn task_text_resolves_model_paths_against_its_origin() {
    let text = std::fs::read_to_string(data("allegro_min.toml")).unwrap();
    // An origin that names the file: relative to its directory.
    let origin = data("allegro_min.toml").display().to_string();
    let from_file = Task::parse(&text, &origin).unwrap_or_else(|e| panic!("{e}"));
    // Any other origin: relative to the current directory (the package root under cargo test).
    let cwd = std::env::current_dir().unwrap();
    let inline = text.replace("../../planners/models/", "planners/models/");
    let parsed = if cwd == Path::new(env!("CARGO_MANIFEST_DIR")) {
        Task::parse(&inline, "inline text").unwrap_or_else(|e| panic!("{e}"))
    } else {
        from_file.clone()
    };
    assert_eq!(parsed.model.coordinate_names(), from_file.model.coordinate_names());
    assert_eq!(parsed.model.geometries.len(), 20);
    // The same text with the task file's relative paths fails from elsewhere, naming the path.
    let e = Task::parse(&text, "inline text").unwrap_err().to_string();
    has(
        &e,
        &[
            "models[0].file",
            "../../planners/models/allegro_hand_description_right_spheres.sdf",
            "cannot read",
        ],
    );
}

/// The Allegro task with its hand file cut short at many places, and with numbers replaced by
/// NaN, infinity, huge, negative or empty values: every load returns (an error naming the hand
/// file, or a model when the cut leaves a complete file), never a panic.
#[test]
fn truncated_and_corrupted_model_files_are_errors_not_panics() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners");
    let task = std::fs::read_to_string(root.join("allegro_hand_ball.toml")).unwrap();
    let hand_name = "allegro_hand_description_right_spheres.sdf";
    let hand = std::fs::read_to_string(root.join("models").join(hand_name)).unwrap();
    let ball = std::fs::read_to_string(root.join("models/sphere_r0.06m.sdf")).unwrap();
    let dir = scratch("corrupted");
    std::fs::write(dir.join("models/sphere_r0.06m.sdf"), &ball).unwrap();
    std::fs::write(dir.join("task.toml"), &task).unwrap();
    let hand_path = dir.join("models").join(hand_name);
    let mut variants: Vec<(String, String)> = Vec::new();
    for k in 1..60 {
        let cut = hand.len() * k / 60;
        let cut = (0..=cut).rev().find(|&i| hand.is_char_boundary(i)).unwrap();
        variants.push((format!("cut at byte {cut}"), hand[..cut].to_string()));
    }
    for bad in ["nan", "inf", "-1e308", "1e400", "", "-0.5", "x"] {
        for element in ["<radius>", "<lower>", "<upper>", "<pose>", "<xyz>", "<mass>"] {
            if let Some(i) = hand.find(element) {
                let start = i + element.len();
                let end = start + hand[start..].find('<').unwrap();
                let text = format!("{}{bad}{}", &hand[..start], &hand[end..]);
                variants.push((format!("{element} = {bad:?}"), text));
            }
        }
    }
    let mut errors = 0;
    for (what, text) in &variants {
        std::fs::write(&hand_path, text).unwrap();
        let path = dir.join("task.toml");
        let result = std::panic::catch_unwind(|| Task::load(&path));
        match result {
            Err(_) => panic!("{what}: the loader panicked"),
            Ok(Err(e)) => {
                let e = e.to_string();
                assert!(e.contains(hand_name), "{what}: the error does not name the file: {e}");
                errors += 1;
            }
            // An empty pose is the identity, and a lower limit of -0.5 rad is valid.
            Ok(Ok(_)) => assert!(
                what.starts_with("cut") || what == "<pose> = \"\"" || what == "<lower> = \"-0.5\"",
                "{what}: loaded"
            ),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    // Every cut but the last few (inside the closing tags) breaks the XML.
    assert!(errors >= 55, "{errors} of {} variants were errors", variants.len());
}

/// Numbers beyond the solvers' range (|x| > 1e12, SI units) in a model file are errors naming the
/// file and the element, as in task files.
#[test]
fn huge_numbers_in_a_model_file_are_errors_naming_the_element() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners");
    let task = std::fs::read_to_string(root.join("allegro_hand_ball.toml")).unwrap();
    let hand_name = "allegro_hand_description_right_spheres.sdf";
    let hand = std::fs::read_to_string(root.join("models").join(hand_name)).unwrap();
    let ball = std::fs::read_to_string(root.join("models/sphere_r0.06m.sdf")).unwrap();
    let dir = scratch("huge");
    std::fs::write(dir.join("models").join(hand_name), &hand).unwrap();
    std::fs::write(dir.join("task.toml"), &task).unwrap();
    for (element, what) in [("<mass>", "mass"), ("<radius>", "radius"), ("<mu>", "mu")] {
        // Every occurrence (the visual's radius comes first and is ignored).
        let mut text = ball.clone();
        let mut from = 0;
        while let Some(i) = text[from..].find(element) {
            let start = from + i + element.len();
            let end = start + text[start..].find('<').unwrap();
            text = format!("{}1e300{}", &text[..start], &text[end..]);
            from = start;
        }
        assert_ne!(text, ball, "{element} in the ball file");
        std::fs::write(dir.join("models/sphere_r0.06m.sdf"), text).unwrap();
        let e = match Task::load(&dir.join("task.toml")) {
            Ok(t) => panic!("{element} = 1e300: loaded (mass {})", t.model.bodies[0].mass),
            Err(e) => e.to_string(),
        };
        assert!(
            e.contains("sphere_r0.06m.sdf") && e.contains(what) && e.contains("beyond the range"),
            "{element}: {e}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// A model file with several root links: Drake's planar gripper, one weld per finger base.

const GRIPPER: &str = "../../../planners/models/planar_gripper.sdf";

/// Drake's `WeldGripperFrames`: base k at `RollPitchYaw(a_k, 0, 0) * Translation(0, 0, 0.19)`.
const FINGER_ANGLES_DEG: [f64; 3] = [60.0, 180.0, 300.0];

fn gripper_welds() -> String {
    let mut s = String::from("welds = { ");
    for (k, a) in FINGER_ANGLES_DEG.iter().enumerate() {
        let r = a.to_radians();
        let (y, z) = (-0.19 * r.sin(), 0.19 * r.cos());
        s += &format!("finger{}_base = {{ xyz = [0.0, {y}, {z}], rpy_deg = [{a}, 0.0, 0.0] }}, ", k + 1);
    }
    s.truncate(s.len() - 2);
    s + " }"
}

#[test]
fn several_root_links_take_one_weld_each() {
    let e = entry(&format!("file = \"{GRIPPER}\"\n{}\nkp = 1.0", gripper_welds()));
    // The link boxes of different fingers (box-box pairs, not supported yet) left out.
    let boxes = |k: usize| format!("finger{k}_link2/link2_collision");
    let exclude = vec![[boxes(1), boxes(2)], [boxes(1), boxes(3)], [boxes(2), boxes(3)]];
    let m = build_with(&[e], ContactsSpec { exclude, ..ContactsSpec::default() }).unwrap();
    // Fingertip spheres against other fingers' spheres and boxes: 3 + 6 pairs.
    assert_eq!(m.pairs.len(), 9);
    let names: Vec<&str> = m.robot_joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "finger1_BaseJoint",
            "finger1_MidJoint",
            "finger2_BaseJoint",
            "finger2_MidJoint",
            "finger3_BaseJoint",
            "finger3_MidJoint"
        ]
    );
    // At q = 0 each fingertip sphere is at the file's model-frame point (0, 0, -0.13 - 0.0263)
    // carried by its base's weld: Rx(a) (0, 0, 0.19 - 0.1563).
    let tip = |m: &Model, q: &[f64], k: usize| {
        m.geometry_pose(&frames(m, q), geometry(m, &format!("finger{k}_tip_link/tip_sphere_collision")))
            .pos
            .re()
    };
    let q0 = vec![0.0; 6];
    for (k, a) in FINGER_ANGLES_DEG.iter().enumerate() {
        let theirs = iso([0.0; 3], [a.to_radians(), 0.0, 0.0]) * Point3::new(0.0, 0.0, 0.19 - 0.1563);
        assert!(
            close(tip(&m, &q0, k + 1), theirs.coords, 1e-12),
            "finger {}: {:?}",
            k + 1,
            tip(&m, &q0, k + 1)
        );
    }
    // The fingers are separate trees: moving finger 2 leaves fingers 1 and 3 where they were.
    let q = [0.0, 0.0, 0.4, -0.7, 0.0, 0.0];
    assert!(close(tip(&m, &q, 1), Vector3::from(tip(&m, &q0, 1)), 1e-15));
    assert!(close(tip(&m, &q, 3), Vector3::from(tip(&m, &q0, 3)), 1e-15));
    assert!(!close(tip(&m, &q, 2), Vector3::from(tip(&m, &q0, 2)), 1e-3));
}

#[test]
fn welds_must_name_every_root_link_and_nothing_else() {
    let err = |fields: &str| {
        let e = entry(&format!("file = \"{GRIPPER}\"\n{fields}\nkp = 1.0"));
        build(&[e]).unwrap_err()
    };
    let two = "welds = { finger1_base = {}, finger2_base = {} }";
    let e = err(two);
    has(&e, &["models[0].welds.finger3_base", "every root link"]);
    let e = err("welds = { finger1_base = {}, finger2_base = {}, finger3_base = {}, palm = {} }");
    has(&e, &["models[0].welds.palm", "not a root link", "finger1_base"]);
    let e = err("weld = {}\nwelds = { finger1_base = {}, finger2_base = {}, finger3_base = {} }");
    has(&e, &["models[0].welds", "either `weld` or `welds`"]);
    let e = err("welds = { finger1_base = { xyz = [0.0] }, finger2_base = {}, finger3_base = {} }");
    has(&e, &["models[0].welds.finger1_base.xyz", "expected 3 values"]);
    // One weld for a file with several roots names them.
    let e = err("weld = {}");
    has(&e, &["finger1_base", "finger2_base", "welds"]);
}
