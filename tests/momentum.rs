//! The step with the object's momentum carried in (`Simulator::set_momentum`, the MPC's
//! velocity-aware model): its velocity derivatives (`velocity_gradients`: `dv/dq`, `dv/du`,
//! `dv/dp`) against central finite differences of the smoothed step, in 3D (every pair type, a
//! turning mass matrix) and in the plane; and its physics against closed forms.

mod common;

use common::min_phi;
use contactplan::dynamics::{Gradients, Simulator, StepRequest};
use contactplan::math::DenseMat;
use contactplan::task::Task;
use proptest::prelude::*;

fn pairs_3d() -> Task {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pairs_3d.toml")).unwrap();
    Task::parse(&text, "pairs_3d").unwrap()
}

/// `dv/dq`, `dv/du`, `dv/dp` by central differences of the smoothed step's `v` at step `eps`;
/// `None` when a perturbed step does not solve.
fn differences(
    sim: &mut Simulator<'_>,
    q: &[f64],
    u: &[f64],
    p: &[f64],
    kappa: f64,
    eps: f64,
) -> Option<[DenseMat; 3]> {
    let m = sim.model();
    let (nq, nv, na, np) = (m.n_q, m.n_v, m.n_a, m.n_v_obj);
    let req = StepRequest::smoothed(kappa, Gradients::None);
    let mut out = [DenseMat::zeros(nv, nq), DenseMat::zeros(nv, na), DenseMat::zeros(nv, np)];
    for (which, n) in [nq, na, np].into_iter().enumerate() {
        for k in 0..n {
            let mut v = [Vec::new(), Vec::new()];
            for (side, sign) in [1.0, -1.0].into_iter().enumerate() {
                let (mut qs, mut us, mut ps) = (q.to_vec(), u.to_vec(), p.to_vec());
                [&mut qs, &mut us, &mut ps][which][k] += sign * eps;
                sim.set_momentum(Some(&ps));
                let o = sim.step(&qs, &us, &req).unwrap();
                if !o.status().is_ok() {
                    return None;
                }
                v[side] = o.v;
            }
            for (r, (a, b)) in v[0].iter().zip(&v[1]).enumerate() {
                *out[which].at_mut(r, k) = (a - b) / (2.0 * eps);
            }
        }
    }
    Some(out)
}

fn rel_err(x: &DenseMat, y: &DenseMat) -> f64 {
    let scale = y.data.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-3);
    x.data.iter().zip(&y.data).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
}

/// The three velocity derivatives at `(q, u, p)` within `tol` of central differences (a draw
/// where the step map jumps within the differences' step is rejected as in `check_gradients`).
fn check(task: &Task, q: &[f64], u: &[f64], p: &[f64], kappa: f64, tol: f64) -> Result<(), TestCaseError> {
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    sim.set_momentum(Some(p));
    let out = sim.step(q, u, &StepRequest::smoothed(kappa, Gradients::B)).unwrap();
    prop_assert!(out.status().is_ok());
    let g = sim.velocity_gradients(q, u, kappa);
    let fd = differences(&mut sim, q, u, p, kappa, 1e-6);
    // A draw whose neighbouring steps do not all solve cannot be checked.
    prop_assume!(fd.is_some());
    let fd = fd.unwrap();
    let errs = [rel_err(&g.dq, &fd[0]), rel_err(&g.du, &fd[1]), rel_err(&g.dp, &fd[2])];
    if errs.iter().any(|e| *e >= tol) {
        let fine = differences(&mut sim, q, u, p, kappa, 1e-7);
        prop_assume!(fine.is_some_and(|fine| (0..3).all(|i| rel_err(&fine[i], &fd[i]) < tol)));
    }
    for (name, e) in ["dv/dq", "dv/du", "dv/dp"].iter().zip(errs) {
        prop_assert!(e < tol, "{name} relative error {e:.2e} at q = {q:?}, u = {u:?}, p = {p:?}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, max_global_rejects: 20_000, ..ProptestConfig::default() })]

    #[test]
    fn velocity_gradients_match_finite_differences_in_3d(
        quat in prop::array::uniform4(-1.0f64..1.0),
        pos in (-0.05f64..0.05, -0.05f64..0.05, 0.07f64..0.15),
        f in (0.05f64..0.25, -0.15f64..0.15, 0.0f64..0.15, -1.0f64..1.0),
        du in prop::array::uniform4(-0.1f64..0.1),
        p in prop::array::uniform6(-0.01f64..0.01),
        log_kappa in 1.0f64..3.0,
    ) {
        let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        prop_assume!(n > 0.3);
        let t = pairs_3d();
        let mut q: Vec<f64> = quat.iter().map(|x| x / n).collect();
        q.extend_from_slice(&[pos.0, pos.1, pos.2, f.0, f.1, f.2, f.3]);
        prop_assume!(min_phi(&t.model, &q) > 0.01);
        let u: Vec<f64> = q[7..].iter().zip(du).map(|(a, b)| a + b).collect();
        check(&t, &q, &u, &p, 10f64.powf(log_kappa), 1e-5)?;
    }

    #[test]
    fn velocity_gradients_match_finite_differences_in_the_plane(
        x in -0.1f64..0.1,
        y in -0.1f64..0.1,
        theta in -3.0f64..3.0,
        du in prop::array::uniform2(-0.1f64..0.1),
        p in prop::array::uniform3(-0.2f64..0.2),
        log_kappa in 1.0f64..3.0,
    ) {
        let t = Task::builtin("planar_pushing").unwrap();
        let mut q = t.query.start.clone();
        q[0] += x * 0.2;
        q[1] += y * 0.2;
        q[2] = theta;
        prop_assume!(min_phi(&t.model, &q) > 0.005);
        let no = t.model.n_u_obj;
        let u: Vec<f64> = q[no..].iter().zip(du).map(|(a, b)| a + b).collect();
        check(&t, &q, &u, &p, 10f64.powf(log_kappa), 1e-5)?;
    }
}

/// With the true mass and no contact, the step with momentum `p = M v0` is the semi-implicit
/// Euler step of a free fall: `v+ = v0 + h g`, `x+ = x + h v+`; no momentum is the
/// quasi-dynamic step (`v+ = h g M / (eps M)`) bit for bit.
#[test]
fn a_free_body_keeps_its_momentum_and_falls() {
    let t = pairs_3d();
    let mut m = t.model.clone();
    m.unactuated_mass_scale = None;
    let mut sim = Simulator::new(&m, t.dynamics.clone());
    let h = t.dynamics.h;
    // Far above everything: no pair in range.
    let q = vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.1, 0.0, 0.05, 0.0];
    let u = q[7..].to_vec();
    let plain = sim.step(&q, &u, &StepRequest::exact()).unwrap();
    sim.set_momentum(Some(&[0.0; 6]));
    let zero = sim.step(&q, &u, &StepRequest::exact()).unwrap();
    assert_eq!(plain.q_next, zero.q_next, "zero momentum is the quasi-dynamic step");
    let mass = m.mass_matrix().to_vec();
    let v0 = [0.0, 0.0, 0.0, 0.3, -0.2, 1.0];
    let p: Vec<f64> = (0..6).map(|i| (0..6).map(|c| mass[i * 6 + c] * v0[c]).sum()).collect();
    sim.set_momentum(Some(&p));
    let o = sim.step(&q, &u, &StepRequest::exact()).unwrap();
    let g = t.model.gravity_force()[5] / mass[35];
    for (i, want) in [v0[3], v0[4], v0[5] + h * g].iter().enumerate() {
        assert!((o.v[3 + i] - want).abs() < 1e-9, "v[{}] = {} want {want}", 3 + i, o.v[3 + i]);
        assert!((o.q_next[4 + i] - (q[4 + i] + h * want)).abs() < 1e-9);
    }
}
