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
