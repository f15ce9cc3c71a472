//! Articulated and elastic objects (DESIGN.md section 8): the configuration-dependent mass
//! matrix, gravity and springs against closed forms, the step against its linear solve, and
//! `A`, `B` against finite differences.

mod common;

use common::{check_gradients, min_phi};
use contactplan::dynamics::{Simulator, StepRequest};
use contactplan::model::Frames;
use contactplan::task::Task;
use proptest::prelude::*;

/// A rod of two links (each 0.1 m, 0.1 kg, inertia 0.001 kg m^2 about its centre, centre of mass
/// at its middle) on a planar base in the plane xz with gravity, the second link on an elastic
/// hinge (stiffness 0.5 N m/rad, rest `REST`, damping 0.01 N m s/rad); a disk finger on x, z.
const ROD: &str = r#"
[task]
name = "rod"
plane = "xz"
gravity = [0.0, -9.81]

[dynamics]
h = 0.1
friction_cone = "pyramid"
n_d = 2

[[bodies]]
name = "link1"
role = "object"
joint = "planar"
mass = 0.1
inertia = 0.001
com = [0.05, 0.0]
friction = 0.5
shapes = [{ type = "capsule", radius = 0.01, length = 0.1, origin = [0.05, 0.0] }]

[[bodies]]
name = "link2"
role = "object"
parent = "link1"
origin = [0.1, 0.0]
mass = 0.1
inertia = 0.001
com = [0.05, 0.0]
friction = 0.5
joints = [{ name = "bend", type = "revolute", stiffness = 0.5, rest = 0.2, damping = 0.01 }]
shapes = [{ type = "capsule", radius = 0.01, length = 0.1, origin = [0.05, 0.0] }]

[[bodies]]
name = "finger"
role = "robot"
friction = 1.0
joints = [
  { name = "fx", type = "prismatic", axis = [1.0, 0.0], limits = [-1.0, 1.0], kp = 100.0 },
  { name = "fz", type = "prismatic", axis = [0.0, 1.0], limits = [-1.0, 1.0], kp = 100.0 },
]
shapes = [{ type = "sphere", radius = 0.02 }]

[query]
start = [0.0, 0.0, 0.0, 0.0, 0.05, 0.05]
goal = [0.0, 0.0, 0.0, 1.0]
object_bounds = [[-1.0, 1.0], [-1.0, 1.0], [-3.2, 3.2], [-3.2, 3.2]]
goal_weights = [1.0, 1.0, 1.0, 1.0]
"#;

const REST: f64 = 0.2;
const L: f64 = 0.1;
const C: f64 = 0.05;
const MASS: f64 = 0.1;
const INERTIA: f64 = 0.001;
const K: f64 = 0.5;
const D: f64 = 0.01;
const G: f64 = 9.81;

fn rod() -> Task {
    Task::parse(ROD, "rod.toml").unwrap()
}

/// The closed-form translational Jacobians (rows x, z; columns x, z, theta, bend) of the two
/// centres of mass of the rod at `q = [x, z, theta, bend]` (the plane xz turns positive from x
/// towards z).
fn com_jacobians(q: &[f64]) -> [[[f64; 4]; 2]; 2] {
    let (t1, t12) = (q[2], q[2] + q[3]);
    let d = |a: f64, t: f64| [-a * t.sin(), a * t.cos()];
    let j1t = d(C, t1);
    let (a, b) = (d(L, t1), d(C, t12));
    [
        [[1.0, 0.0, j1t[0], 0.0], [0.0, 1.0, j1t[1], 0.0]],
        [[1.0, 0.0, a[0] + b[0], b[0]], [0.0, 1.0, a[1] + b[1], b[1]]],
    ]
}

/// The closed-form mass matrix `sum_i m J_i' J_i + I w_i' w_i` (w_1 = [0, 0, 1, 0], w_2 = [0, 0,
/// 1, 1]) and gravity force `sum_i m J_i' g` of the rod.
fn closed_form(q: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let jac = com_jacobians(q);
    let w = [[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 1.0]];
    let mut m = vec![0.0; 16];
    let mut g = vec![0.0; 4];
    for (j, w) in jac.iter().zip(&w) {
        for r in 0..4 {
            for c in 0..4 {
                m[r * 4 + c] += MASS * (j[0][r] * j[0][c] + j[1][r] * j[1][c]) + INERTIA * w[r] * w[c];
            }
            g[r] += MASS * j[1][r] * -G;
        }
    }
    (m, g)
}

#[test]
fn the_mass_matrix_and_the_forces_of_an_elastic_rod_equal_their_closed_forms() {
    let task = rod();
    let m = &task.model;
    assert!(m.mass_varies() && m.object_force_varies() && m.has_articulated_object());
    // The two links joined by the hinge do not collide with each other.
    let joined = m.pairs.iter().any(|p| {
        let names = [m.geometry_body_name(p.a), m.geometry_body_name(p.b)];
        names.contains(&"link1") && names.contains(&"link2")
    });
    assert!(!joined);
    let mut frames = Frames::default();
    for q in [[0.0, 0.0, 0.0, 0.0], [0.3, -0.2, 0.7, -1.1], [-0.1, 0.4, -2.5, 2.9]] {
        let full = [q.to_vec(), vec![0.5, 0.5]].concat();
        let mut mass = Vec::new();
        m.object_mass_matrix_at(&full, &mut frames, &mut mass);
        let mut force = Vec::new();
        m.object_force_at(&full, &frames, &mut force);
        let (mass_cf, gravity_cf) = closed_form(&q);
        for (a, b) in mass.iter().zip(&mass_cf) {
            assert!((a - b).abs() <= 1e-14, "M at {q:?}: {mass:?} vs {mass_cf:?}");
        }
        let mut force_cf = gravity_cf.clone();
        force_cf[3] -= K * (q[3] - REST);
        for (a, b) in force.iter().zip(&force_cf) {
            assert!((a - b).abs() <= 1e-14, "tau at {q:?}: {force:?} vs {force_cf:?}");
        }
    }
}

/// Solves `Q v = tau` (4 x 4, Gaussian elimination with partial pivoting).
fn solve4(mut a: Vec<f64>, mut b: Vec<f64>) -> Vec<f64> {
    for c in 0..4 {
        let p = (c..4).max_by(|&i, &j| a[i * 4 + c].abs().total_cmp(&a[j * 4 + c].abs())).unwrap();
        for k in 0..4 {
            a.swap(c * 4 + k, p * 4 + k);
        }
        b.swap(c, p);
        for r in c + 1..4 {
            let f = a[r * 4 + c] / a[c * 4 + c];
            for k in 0..4 {
                a[r * 4 + k] -= f * a[c * 4 + k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; 4];
    for r in (0..4).rev() {
        let s: f64 = (r + 1..4).map(|k| a[r * 4 + k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r * 4 + r];
    }
    x
}

#[test]
fn a_free_rod_falls_and_unbends_as_the_implicit_step_says() {
    // The finger far away: no contact, so the exact step is the unconstrained minimizer
    // v = Q^-1 tau with Q = M_u(q) + h^2 K + h D and tau = h (tau_g(q) - K (q - rest)).
    let task = rod();
    let h = task.dynamics.h;
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let q = vec![0.1, 0.2, 0.4, 1.0, 0.9, -0.9];
    let u = vec![0.9, -0.9];
    let out = sim.step(&q, &u, &StepRequest::exact()).unwrap();
    assert!(out.status().is_ok());
    let (mut qm, g) = closed_form(&q[..4]);
    qm[15] += h * h * K + h * D;
    let mut tau: Vec<f64> = g.iter().map(|x| h * x).collect();
    tau[3] -= h * K * (q[3] - REST);
    let v = solve4(qm, tau);
    for i in 0..4 {
        assert!((out.q_next[i] - (q[i] + h * v[i])).abs() <= 1e-7, "{i}: {:?} vs {v:?}", out.q_next);
    }
    // It falls, and the spring turns the hinge back towards its rest angle.
    assert!(out.q_next[1] < q[1]);
    assert!(out.q_next[3] < q[3]);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn rod_a_and_b_match_finite_differences(
        x in -0.1f64..0.1, z in -0.1f64..0.1, th in -1.0f64..1.0, bend in -1.2f64..1.2,
        s in 0.0f64..1.0, side in prop::bool::ANY, gap in 0.005f64..0.03,
        du in prop::array::uniform2(-0.05f64..0.05), log_kappa in 1.0f64..3.0,
    ) {
        // The finger near a point of the rod, on one side of it.
        let task = rod();
        let q_obj = [x, z, th, bend];
        let (t1, t12) = (th, th + bend);
        let along = 2.0 * L * s;
        let (p, t) = if along < L {
            ([x + along * t1.cos(), z + along * t1.sin()], t1)
        } else {
            let a = along - L;
            ([x + L * t1.cos() + a * t12.cos(), z + L * t1.sin() + a * t12.sin()], t12)
        };
        let n = if side { [-t.sin(), t.cos()] } else { [t.sin(), -t.cos()] };
        let r = 0.01 + 0.02 + gap;
        let q = vec![q_obj[0], q_obj[1], q_obj[2], q_obj[3], p[0] + r * n[0], p[1] + r * n[1]];
        prop_assume!(min_phi(&task.model, &q) > 0.004);
        let u = vec![q[4] - 0.05 * n[0] + du[0], q[5] - 0.05 * n[1] + du[1]];
        check_gradients(&task, &q, &u, 10f64.powf(log_kappa), 1e-6)?;
    }
}

fn manifest() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The closed-form mass matrix of a planar chain of `n` equal links (length `l`, centre of mass
/// `c` along it, mass `m`, inertia `i` about it) on a planar base `[x, y, theta, bend_1 ..]`.
fn planar_chain_mass(q: &[f64], l: f64, c: f64, m: f64, i: f64) -> Vec<f64> {
    let n = q.len() - 2;
    let mut angles = vec![q[2]];
    for k in 1..n {
        angles.push(angles[k - 1] + q[2 + k]);
    }
    let d = |a: f64, len: f64| [-len * a.sin(), len * a.cos()];
    let dim = q.len();
    let mut out = vec![0.0; dim * dim];
    for k in 0..n {
        // Columns x, y, theta, bend_1 .. of the centre of mass of link k.
        let mut jac = vec![[0.0; 2]; dim];
        jac[0] = [1.0, 0.0];
        jac[1] = [0.0, 1.0];
        let mut w = vec![0.0; dim];
        for j in 0..=k {
            // Coordinate 2 + j turns links j.. about the joint at the start of link j.
            let mut col = d(angles[k], c);
            for a in &angles[j..k] {
                let e = d(*a, l);
                col = [col[0] + e[0], col[1] + e[1]];
            }
            jac[2 + j] = col;
            w[2 + j] = 1.0;
        }
        for r in 0..dim {
            for s in 0..dim {
                out[r * dim + s] += m * (jac[r][0] * jac[s][0] + jac[r][1] * jac[s][1]) + i * w[r] * w[s];
            }
        }
    }
    out
}

#[test]
fn the_rope_file_is_an_elastic_chain_on_drakes_planar_dummy_links() {
    let task = Task::load(&manifest().join("tests/data/rope.toml")).unwrap();
    let m = &task.model;
    let names = m.coordinate_names();
    let bends: Vec<String> = (1..=9).map(|k| format!("bend_{k}")).collect();
    assert_eq!(names[..3], ["rope_x_joint", "rope_y_joint", "rope_theta"]);
    assert_eq!(names[3..12], bends[..]);
    assert_eq!((m.n_u_obj, m.n_a), (12, 4));
    // The dummy links are folded into the first link; every hinge has the file's spring.
    assert_eq!(m.bodies.iter().filter(|b| b.role == contactplan::model::Role::Object).count(), 10);
    for j in &m.joints[3..12] {
        assert_eq!((j.stiffness, j.rest, j.damping), (0.02, 0.0, 0.0), "{}", j.name);
    }
    assert!(m.joints[..3].iter().all(|j| j.stiffness == 0.0));
    // `exclude_ancestors`: no rope self-contact; every link meets both fingers.
    assert_eq!(m.pairs.len(), 10 * 2 + 1);
    let mut frames = Frames::default();
    let mut mass = Vec::new();
    let mut rng_state = 7u64;
    let mut next = || {
        rng_state = rng_state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (rng_state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..5 {
        let mut q = task.query.start.clone();
        for x in &mut q[..12] {
            *x = 1.5 * next();
        }
        m.object_mass_matrix_at(&q, &mut frames, &mut mass);
        let expected = planar_chain_mass(&q[..12], 0.05, 0.025, 0.02, 4.666667e-6);
        let worst = mass.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(worst <= 1e-15, "M_u at {:?}: off by {worst:e}", &q[..12]);
    }
}

#[test]
fn the_door_file_is_a_hinge_from_the_world_with_a_handle() {
    let task = Task::load(&manifest().join("tests/drake/door_check.toml")).unwrap();
    let m = &task.model;
    assert_eq!(m.coordinate_names()[..2], ["z_rotation", "x_rotation"]);
    assert_eq!(m.bodies[1].parent, Some(0));
    let mut frames = Frames::default();
    let mut mass = Vec::new();
    m.object_mass_matrix_at(&task.query.start, &mut frames, &mut mass);
    // About the hinge (through the door link's origin, 0.5 m from the model origin): the door's
    // izz, and the handle's izz plus 0.3 kg at (-0.075, 0.425) from the axis.
    let hinge = 0.0020216666666666664 + 0.001 + 0.3 * (0.075f64.powi(2) + 0.425f64.powi(2));
    assert!((mass[0] - hinge).abs() <= 1e-15, "{mass:?}");
    assert_eq!(mass[1], 0.0);
    assert!((mass[3] - 0.001).abs() <= 1e-18);
}

/// A 3D task with the model file `sdf` (entry fields `entry`) and one finger on x.
fn file_task(sdf: &std::path::Path, entry: &str) -> String {
    format!(
        r#"
[task]
name = "t"
plane = "3d"

[dynamics]
h = 0.1

[[models]]
file = "{}"
{entry}

[[bodies]]
name = "f"
role = "robot"
friction = 1.0
joints = [{{ name = "fx", type = "prismatic", axis = [1.0, 0.0, 0.0], limits = [-1.0, 1.0], kp = 10.0 }}]
shapes = [{{ type = "sphere", radius = 0.01, origin = [0.5, 0.0, 0.0] }}]

[query]
start = [0.0, 0.0]
goal = [0.0]
object_bounds = [[-1.0, 1.0]]
"#,
        sdf.display()
    )
}

#[test]
fn articulated_model_files_that_cannot_fold_or_attach_say_which_link() {
    let dir = common::scratch_dir("articulated", "files");
    let link = |name: &str, mass: f64, collision: bool| {
        let c = if collision {
            "<collision name='c'><geometry><sphere><radius>0.01</radius></sphere></geometry></collision>"
        } else {
            ""
        };
        let i = if mass == 0.0 { 0.0 } else { 1e-6 };
        format!(
            "<link name='{name}'><inertial><mass>{mass}</mass><inertia><ixx>{i}</ixx><iyy>{i}</iyy><izz>{i}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>{c}</link>"
        )
    };
    let joint = |name: &str, parent: &str, child: &str| {
        format!(
            "<joint name='{name}' type='revolute'><parent>{parent}</parent><child>{child}</child><axis><xyz>0 0 1</xyz></axis></joint>"
        )
    };
    let cases = [
        // A massless link with a collision cannot fold into its child.
        (
            format!("{}{}{}", link("ghost", 0.0, true), link("body", 0.1, true), joint("j", "ghost", "body")),
            "ghost",
        ),
        // A massless root without a joint to the world floats.
        (
            format!(
                "{}{}{}",
                link("ghost", 0.0, false),
                link("body", 0.1, true),
                joint("j", "ghost", "body")
            ),
            "floats",
        ),
    ];
    for (i, (links, named)) in cases.iter().enumerate() {
        let sdf = dir.join(format!("m{i}.sdf"));
        std::fs::write(&sdf, format!("<sdf version='1.7'><model name='m'>{links}</model></sdf>")).unwrap();
        let toml = file_task(&sdf, "");
        let err = Task::parse(&toml, "t.toml").map(|_| ()).unwrap_err().to_string();
        assert!(err.contains(named), "case {i}: {err}");
    }
    // A welded model (a robot) has no joints to the world.
    let sdf = dir.join("welded.sdf");
    let links = format!("{}{}", link("a", 0.1, true), joint("j", "world", "a"));
    std::fs::write(&sdf, format!("<sdf version='1.7'><model name='m'>{links}</model></sdf>")).unwrap();
    let toml = file_task(&sdf, "weld = {}\nkp = 10.0\n");
    let err = Task::parse(&toml, "t.toml").map(|_| ()).unwrap_err().to_string();
    assert!(err.contains("world"), "{err}");
}

#[test]
fn contactplan_model_reports_the_mass_matrix_forces_and_distances() {
    let rope = manifest().join("tests/data/rope.toml").display().to_string();
    let o = common::contactplan(&["model", &rope, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["coordinates"].as_array().unwrap().len(), 16);
    assert_eq!(r["mass_matrix"].as_array().unwrap().len(), 12);
    assert_eq!(r["pairs"].as_array().unwrap().len(), 21);
    // Straight at the start: no spring force; the mass is the rope's 0.2 kg.
    assert!(r["elastic_force"].as_array().unwrap().iter().all(|x| x.as_f64() == Some(0.0)));
    assert!((r["mass_matrix"][0][0].as_f64().unwrap() - 0.2).abs() < 1e-15);
    let bent = "0,0,0,0.5,0,0,0,0,0,0,0,0,0.15,0.08,0.35,0.08";
    let o = common::contactplan(&["model", &rope, "--q", bent, "--json"]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((r["elastic_force"][3].as_f64().unwrap() + 0.01).abs() < 1e-15);
    let text = String::from_utf8(common::contactplan(&["model", &rope]).stdout).unwrap();
    assert!(text.contains("bend_9") && text.contains("spring 0.02"), "{text}");
    let o = common::contactplan(&["model", &rope, "--q", "1,2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--q"));
}

#[test]
fn joint_dynamics_in_the_task_override_the_files_springs() {
    let text = std::fs::read_to_string(manifest().join("tests/data/rope.toml")).unwrap();
    let sdf = manifest().join("planners/models/rope_planar_10.sdf").display().to_string();
    let line = text.lines().find(|l| l.starts_with("file = ")).unwrap();
    let with = |extra: &str| text.replace(line, &format!("file = \"{sdf}\"\n{extra}"));
    let task = Task::parse(
        &with(r#"joint_dynamics = { "*" = { damping = 0.01 }, bend_1 = { stiffness = 0.05, rest = 0.3 } }"#),
        "rope.toml",
    )
    .unwrap();
    let j = |name: &str| task.model.joints.iter().find(|j| j.name == name).unwrap().clone();
    assert_eq!((j("bend_1").stiffness, j("bend_1").rest, j("bend_1").damping), (0.05, 0.3, 0.0));
    assert_eq!((j("bend_2").stiffness, j("bend_2").rest, j("bend_2").damping), (0.02, 0.0, 0.01));
    assert_eq!(j("rope_theta").damping, 0.01);
    for (extra, named) in [
        (r#"joint_dynamics = { bend_10 = { damping = 0.01 } }"#, "joint_dynamics.bend_10"),
        (r#"joint_dynamics = { bend_1 = { damping = -1.0 } }"#, "joint_dynamics.bend_1.damping"),
        (r#"joint_dynamics = { bend_1 = { spring = 1.0 } }"#, "spring"),
    ] {
        let err = Task::parse(&with(extra), "rope.toml").map(|_| ()).unwrap_err().to_string();
        assert!(err.contains(named), "{extra}: {err}");
    }
}

/// A door (a 0.5 m capsule on a hinge from the world, limits [-0.3, 0.3] rad) in the plane xy
/// and a disk finger on x, y.
const DOOR: &str = r#"
[task]
name = "door"
plane = "xy"

[dynamics]
h = 0.1
friction_cone = "CONE"
n_d = 2

[[bodies]]
name = "door"
role = "object"
mass = 0.5
inertia = 0.01
com = [0.25, 0.0]
friction = 0.5
joints = [{ name = "hinge", type = "revolute", limits = [-0.3, 0.3] }]
shapes = [{ type = "capsule", radius = 0.01, length = 0.5, origin = [0.25, 0.0] }]

[[bodies]]
name = "finger"
role = "robot"
friction = 1.0
joints = [
  { name = "fx", type = "prismatic", axis = [1.0, 0.0], limits = [-1.0, 1.0], kp = 100.0 },
  { name = "fy", type = "prismatic", axis = [0.0, 1.0], limits = [-1.0, 1.0], kp = 100.0 },
]
shapes = [{ type = "sphere", radius = 0.02 }]

[query]
start = [0.0, 0.4, -0.1]
goal = [0.3]
object_bounds = [[-0.3, 0.3]]
"#;

/// The finger `gap` below the door's point at 0.4 m when the hinge is at `theta`, and a
/// command pushing it `push` m further along the door's normal.
fn door_state(theta: f64, gap: f64, push: f64) -> (Vec<f64>, Vec<f64>) {
    let (p, n) = ([0.4 * theta.cos(), 0.4 * theta.sin()], [-theta.sin(), theta.cos()]);
    let d = 0.03 + gap;
    let f = [p[0] - d * n[0], p[1] - d * n[1]];
    (vec![theta, f[0], f[1]], vec![f[0] + push * n[0], f[1] + push * n[1]])
}

#[test]
fn a_door_pushed_past_its_hinge_limit_stops_there() {
    for cone in ["pyramid", "icecream"] {
        let task = Task::parse(&DOOR.replace("CONE", cone), "door.toml").unwrap();
        assert!(task.model.has_object_limits());
        let mut sim = Simulator::new(&task.model, task.dynamics.clone());
        // Far from the limit the push turns the door by more than 0.05 rad ...
        let (q, u) = door_state(0.0, 0.002, 0.2);
        let free = sim.step(&q, &u, &StepRequest::exact()).unwrap();
        assert!(free.status().is_ok() && free.q_next[0] > 0.05, "{cone}: {:?}", free.q_next);
        // ... near it, the door stops at 0.3 in the exact step and stays inside in the smoothed.
        let (q, u) = door_state(0.27, 0.002, 0.2);
        let exact = sim.step(&q, &u, &StepRequest::exact()).unwrap();
        assert!(exact.status().is_ok(), "{cone}: {:?}", exact.status());
        assert!((exact.q_next[0] - 0.3).abs() <= 1e-6, "{cone}: {:?}", exact.q_next);
        let smooth =
            sim.step(&q, &u, &StepRequest::smoothed(100.0, contactplan::dynamics::Gradients::None)).unwrap();
        assert!(
            smooth.status().is_ok() && smooth.q_next[0] < 0.3 && smooth.q_next[0] > 0.27,
            "{cone}: {:?}",
            smooth.q_next
        );
        // A door left beyond its limit is pushed back to it.
        let (q, u) = door_state(0.32, 0.05, 0.0);
        let back = sim.step(&q, &u, &StepRequest::exact()).unwrap();
        assert!((back.q_next[0] - 0.3).abs() <= 1e-6, "{cone}: {:?}", back.q_next);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn door_a_and_b_match_finite_differences_near_its_limit(
        theta in 0.15f64..0.29, gap in 0.004f64..0.03, push in 0.0f64..0.1,
        ice in prop::bool::ANY, log_kappa in 1.0f64..3.0,
    ) {
        let cone = if ice { "icecream" } else { "pyramid" };
        let task = Task::parse(&DOOR.replace("CONE", cone), "door.toml").unwrap();
        let (q, u) = door_state(theta, gap, push);
        check_gradients(&task, &q, &u, 10f64.powf(log_kappa), 1e-6)?;
    }
}
