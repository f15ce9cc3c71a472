//! 3D free bodies: `A` and `B` (in `q` coordinates, quaternion rows with their renormalization)
//! against central finite differences of the smoothed step, on a system with every supported pair
//! type (sphere-sphere, sphere-box, sphere-capsule, capsule-capsule; world and robot partners) and
//! an anisotropic object inertia, with the pyramid and the icecream cone.

mod common;

use common::{check_gradients, min_phi};
use contactplan::dynamics::{Gradients, Simulator, StepRequest};
use contactplan::model::Shape;
use contactplan::task::Task;
use proptest::prelude::*;

fn task(cone: &str) -> Task {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pairs_3d.toml")).unwrap();
    let text = text.replace("friction_cone = \"icecream\"", &format!("friction_cone = \"{cone}\"\nn_d = 4"));
    Task::parse(&text, "pairs_3d").unwrap()
}

fn state(quat: [f64; 4], p: [f64; 3], f: [f64; 4]) -> Vec<f64> {
    let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut q: Vec<f64> = quat.iter().map(|x| x / n).collect();
    q.extend_from_slice(&p);
    q.extend_from_slice(&f);
    q
}

#[test]
fn the_system_has_every_pair_type_and_a_turning_mass_matrix() {
    let t = task("icecream");
    let m = &t.model;
    assert_eq!((m.n_q, m.n_v, m.n_u_obj, m.n_v_obj, m.n_a), (11, 10, 7, 6, 4));
    assert!(m.mass_varies());
    let kind = |g: usize| match m.geometries[g].shape {
        Shape::Sphere { .. } => 0,
        Shape::Box { .. } => 1,
        Shape::Capsule { .. } => 2,
    };
    let mut kinds: Vec<(usize, usize)> = m
        .pairs
        .iter()
        .map(|p| {
            let (a, b) = (kind(p.a), kind(p.b));
            (a.min(b), a.max(b))
        })
        .collect();
    kinds.sort();
    kinds.dedup();
    assert_eq!(kinds, vec![(0, 0), (0, 1), (0, 2), (2, 2)]);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, max_global_rejects: 20_000, ..ProptestConfig::default() })]

    #[test]
    fn a_and_b_match_finite_differences_in_3d(
        quat in prop::array::uniform4(-1.0f64..1.0),
        p in (-0.05f64..0.05, -0.05f64..0.05, 0.07f64..0.15),
        f in (0.05f64..0.25, -0.15f64..0.15, 0.0f64..0.15, -1.0f64..1.0),
        du in prop::array::uniform4(-0.1f64..0.1),
        cone in prop_oneof![Just("icecream"), Just("pyramid")],
        log_kappa in 1.0f64..3.0,
    ) {
        prop_assume!(quat.iter().map(|x| x * x).sum::<f64>() > 0.1);
        let t = task(cone);
        let q = state(quat, [p.0, p.1, p.2], [f.0, f.1, f.2, f.3]);
        prop_assume!(min_phi(&t.model, &q) > 0.01);
        let u: Vec<f64> = q[7..].iter().zip(du).map(|(a, b)| a + b).collect();
        check_gradients(&t, &q, &u, 10f64.powf(log_kappa), 1e-5)?;
    }
}

#[test]
fn a_quaternion_and_its_negative_step_to_the_same_pose() {
    let t = task("icecream");
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let q = state([0.9, 0.1, -0.3, 0.2], [0.01, 0.0, 0.1], [0.12, 0.0, 0.1, 0.3]);
    let mut q_neg = q.clone();
    q_neg[..4].iter_mut().for_each(|x| *x = -*x);
    let u = vec![0.0, 0.0, 0.1, 0.3];
    for req in [StepRequest::exact(), StepRequest::smoothed(100.0, Gradients::None)] {
        let a = sim.step(&q, &u, &req).unwrap();
        let b = sim.step(&q_neg, &u, &req).unwrap();
        assert!(a.status().is_ok() && b.status().is_ok());
        // The same rotation: Q+ and -Q+ (the sign follows the input), the same position and robot.
        for k in 0..4 {
            assert!((a.q_next[k] + b.q_next[k]).abs() < 1e-9, "{:?} vs {:?}", a.q_next, b.q_next);
        }
        for k in 4..a.q_next.len() {
            assert!((a.q_next[k] - b.q_next[k]).abs() < 1e-9);
        }
        let norm: f64 = a.q_next[..4].iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12);
    }
}
