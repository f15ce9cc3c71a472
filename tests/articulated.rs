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
