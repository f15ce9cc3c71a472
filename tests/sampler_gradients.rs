//! The sampler's analytic gradients against central finite differences of the cost they
//! differentiate (argmin-style, proptest): report eq. 16 under the nominal command `u = q`, and
//! the same formula under the capped command `u = q + u_r*(q)`, which is exact only where no
//! bound that depends on `q` is active (see `sampler::Analytic`).

mod common;

use common::{min_phi, pushing};
use contactplan::dynamics::Simulator;
use contactplan::goal::GoalCost;
use contactplan::sampler::{Analytic, Command, Estimate, GradientEstimator, SamplerSettings};
use contactplan::task::Task;
use contactplan::trajopt::{TrajoptSettings, capped_command, linearize};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const EPS: f64 = 1e-6;

/// The analytic estimate at `q_a` (first iteration: no schedule, no warm start).
fn estimate(est: &mut Analytic<'_>, x: &[f64], q_a: &[f64]) -> Estimate {
    let mut e = Estimate::default();
    est.estimate(x, q_a, 0, 1, &mut ChaCha8Rng::seed_from_u64(0), &mut e);
    e
}

/// The analytic gradient at `q_a` and central differences of the analytic cost; their largest
/// difference relative to the largest entry of the differences (at least 1e-3).
fn gradient_error(est: &mut Analytic<'_>, x: &[f64], q_a: &[f64]) -> (Vec<f64>, Vec<f64>, f64) {
    let e = estimate(est, x, q_a);
    assert!(e.cost.is_finite() && e.failures == 0, "the estimate at {q_a:?} failed");
    let fd: Vec<f64> = (0..q_a.len())
        .map(|k| {
            let (mut p, mut m) = (q_a.to_vec(), q_a.to_vec());
            p[k] += EPS;
            m[k] -= EPS;
            (estimate(est, x, &p).cost - estimate(est, x, &m).cost) / (2.0 * EPS)
        })
        .collect();
    let scale = fd.iter().fold(1e-3f64, |s, v| s.max(v.abs()));
    let err = e.grad.iter().zip(&fd).fold(0.0f64, |s, (a, b)| s.max((a - b).abs())) / scale;
    (e.grad, fd, err)
}

/// Which bound of the capped command's QP is active per robot coordinate at `q`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Bound {
    Free,
    Cap,
    JointLimit,
}

fn active_bounds(t: &Task, s: &SamplerSettings, goal: &GoalCost, q: &[f64]) -> Vec<Bound> {
    let m = &t.model;
    let no = m.n_u_obj;
    let mut sim = Simulator::new(m, t.dynamics.clone());
    let mut out = Default::default();
    let lin = linearize(&mut sim, q, s.kappa, &mut out);
    let limits = m.robot_limits();
    let c = capped_command(
        goal,
        &lin.c[..no],
        &lin.b_object(no),
        &q[no..],
        &limits,
        t.trajopt.u_max,
        t.trajopt.regularization,
    );
    c.u_r
        .iter()
        .zip(&q[no..])
        .zip(&limits)
        .map(|((u, qa), l)| {
            let at = |b: f64| (qa + u - b).abs() < 1e-9;
            if at(l[0]) || at(l[1]) {
                Bound::JointLimit
            } else if (u.abs() - t.trajopt.u_max).abs() < 1e-9 {
                Bound::Cap
            } else {
                Bound::Free
            }
        })
        .collect()
}

/// The active bounds at `q` and at every finite-difference point, if they are all the same.
fn stable_bounds(t: &Task, s: &SamplerSettings, goal: &GoalCost, q: &[f64]) -> Option<Vec<Bound>> {
    let b = active_bounds(t, s, goal, q);
    for k in t.model.n_u_obj..q.len() {
        for d in [EPS, -EPS] {
            let mut p = q.to_vec();
            p[k] += d;
            if active_bounds(t, s, goal, &p) != b {
                return None;
            }
        }
    }
    Some(b)
}

fn pushing_state(bx: f64, by: f64, th: f64, ang: f64, dist: f64) -> Vec<f64> {
    vec![bx, by, th, bx + dist * ang.cos(), by + dist * ang.sin()]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Report eq. 16, `grad_q d = -2 (A_xq + B_x)' W (x_g - x')` under `u = q`, is the exact
    /// gradient of the analytic cost.
    #[test]
    fn nominal_analytic_gradient_matches_finite_differences(
        bx in -0.3f64..0.3, by in -0.3f64..0.3, th in -1.0f64..1.0,
        ang in 0.0f64..std::f64::consts::TAU, dist in 0.52f64..1.5,
        gx in -2.0f64..2.0, gy in -2.0f64..2.0, gt in -1.0f64..1.0, log_kappa in 1.0f64..3.0,
    ) {
        let t = pushing();
        let q = pushing_state(bx, by, th, ang, dist);
        prop_assume!(min_phi(&t.model, &q) > 0.01);
        let goal = t.goal_cost(&[gx, gy, gt]);
        let s = SamplerSettings { command: Command::Nominal, kappa: 10f64.powf(log_kappa), ..t.sampler.clone() };
        let mut est = Analytic::new(&t.model, &t.dynamics, &goal, &s, &t.trajopt);
        let (g, fd, err) = gradient_error(&mut est, &q[..3], &q[3..]);
        prop_assert!(err < 1e-5, "relative error {err:.2e}: analytic {g:?}, differences {fd:?} at q = {q:?}");
    }

    /// Under the capped command, with the cap `|u_r,k| = u_max` active in every coordinate (a
    /// bound independent of `q`; a small cap makes it so), `u_r*` is locally constant and the
    /// gradient is exact.
    #[test]
    fn capped_gradient_is_exact_where_only_the_cap_is_active(
        bx in -0.3f64..0.3, by in -0.3f64..0.3, th in -1.0f64..1.0,
        ang in 0.0f64..std::f64::consts::TAU, dist in 0.52f64..1.5,
        gx in -2.0f64..2.0, gy in -2.0f64..2.0, gt in -1.0f64..1.0,
    ) {
        let mut t = pushing();
        t.trajopt = TrajoptSettings { u_max: 0.01, ..t.trajopt.clone() };
        let q = pushing_state(bx, by, th, ang, dist);
        prop_assume!(min_phi(&t.model, &q) > 0.02);
        let goal = t.goal_cost(&[gx, gy, gt]);
        let s = SamplerSettings { command: Command::Capped, ..t.sampler.clone() };
        prop_assume!(stable_bounds(&t, &s, &goal, &q) == Some(vec![Bound::Cap, Bound::Cap]));
        let mut est = Analytic::new(&t.model, &t.dynamics, &goal, &s, &t.trajopt);
        let (g, fd, err) = gradient_error(&mut est, &q[..3], &q[3..]);
        prop_assert!(err < 1e-5, "relative error {err:.2e}: analytic {g:?}, differences {fd:?} at q = {q:?}");
    }
}

/// Outside that regime the capped gradient is the partial derivative at fixed `u_r*`: measure how
/// far it is from the total derivative with a free coordinate (only the linearization's error
/// separates them) and with an active joint limit (it misses `-dC/du_r` there).
#[test]
fn capped_gradient_error_with_free_coordinates_and_joint_limits() {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let base = pushing();
    let s = SamplerSettings { command: Command::Capped, ..base.sampler.clone() };
    let mut errors: Vec<(Vec<Bound>, f64)> = Vec::new();
    for case in 0..800 {
        if errors.len() >= 80 {
            break;
        }
        let mut t = base.clone();
        let q = pushing_state(
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-1.0..1.0),
            rng.random_range(0.0..std::f64::consts::TAU),
            rng.random_range(0.55..1.0),
        );
        if case % 2 == 1 {
            // A joint limit just beyond the pusher in x, closer than the cap.
            let lim = &mut t.model.joints[3].limits;
            *lim = if q[3] < q[0] { [-3.0, q[3] + 0.05] } else { [q[3] - 0.05, 3.0] };
        }
        if min_phi(&t.model, &q) < 0.02 {
            continue;
        }
        // Goals near the box give an unconstrained optimum inside the cap (a free coordinate).
        let r = if case % 4 == 0 { 0.1 } else { 2.0 };
        let goal = t.goal_cost(&[q[0] + rng.random_range(-r..r), q[1] + rng.random_range(-r..r), q[2]]);
        let Some(b) = stable_bounds(&t, &s, &goal, &q) else { continue };
        let mut est = Analytic::new(&t.model, &t.dynamics, &goal, &s, &t.trajopt);
        let (_, _, err) = gradient_error(&mut est, &q[..3], &q[3..]);
        errors.push((b, err));
    }
    let summary = |pick: &dyn Fn(&[Bound]) -> bool| {
        let mut e: Vec<f64> = errors.iter().filter(|(b, _)| pick(b)).map(|(_, e)| *e).collect();
        e.sort_by(|a, b| a.total_cmp(b));
        (e.len(), e.get(e.len() / 2).copied().unwrap_or(f64::NAN), e.last().copied().unwrap_or(f64::NAN))
    };
    let caps_only = summary(&|b| b.iter().all(|x| *x == Bound::Cap));
    let free = summary(&|b| b.contains(&Bound::Free) && !b.contains(&Bound::JointLimit));
    let limit = summary(&|b| b.contains(&Bound::JointLimit));
    eprintln!(
        "capped gradient relative error (cases, median, max): cap only {caps_only:?}, a free coordinate {free:?}, a joint limit {limit:?}"
    );
    assert!(caps_only.0 == 0 || caps_only.2 < 1e-5, "cap only: {caps_only:?}");
    assert!(free.0 >= 5 && limit.0 >= 5, "both regimes are exercised: {free:?}, {limit:?}");
    assert!(limit.1 > 1e-3, "an active joint limit makes the gradient inexact: {limit:?}");
}
