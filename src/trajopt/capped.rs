//! The capped least-squares command: `min_u ||e0 - B u||^2_W + reg |u|^2` (`e0 = x_g (-) c` the
//! object error in the tangent space, `B` the tangent-space object rows; for goal points `e0`
//! their residual at `c` and `B = J_p B_x`, [`GoalCost::residual_rows`]) subject to
//! `|u_k| <= u_max` and the joint limits `lo <= q_a + u <= hi`: a small box QP, solved by the
//! dense active-set method ([`super::solve_box_qp`]) with Clarabel as the fallback and reference.

use crate::dynamics::StepStatus;
use crate::goal::GoalCost;
use crate::math::{DenseMat, csc_from_dense};
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// A capped command.
#[derive(Clone, Debug, PartialEq)]
pub struct CappedCommand {
    /// The relative command `u_r*` (length `n_a`).
    pub u_r: Vec<f64>,
    /// The linear prediction `c (+) B u_r*` of the object pose (`q` coordinates; `c + B u_r*` for
    /// scalar coordinates, `exp(B u_r*) (x) Q_c` for a quaternion block).
    pub predicted: Vec<f64>,
    /// `Solved` / `AlmostSolved`, or the failure (then `u_r` is zero).
    pub status: StepStatus,
}

/// Solves the capped least-squares problem. `c` is the predicted object pose at `u_r = 0` (`q`
/// coordinates, `n_u_obj` values), `b_x` the tangent-space object rows of `B` (`n_v_obj x n_a`,
/// [`super::Linearization::b_tan`]), `q_a` the robot configuration and `limits` its joint
/// limits. A robot coordinate outside its limits may only move back towards them.
pub fn capped_command(
    goal: &GoalCost,
    c: &[f64],
    b_x: &DenseMat,
    q_a: &[f64],
    limits: &[[f64; 2]],
    u_max: f64,
    regularization: f64,
) -> CappedCommand {
    solve(goal, c, b_x, q_a, limits, u_max, regularization, false)
}

/// [`capped_command`] solved by Clarabel alone (the reference the dense solver is checked against).
pub fn capped_command_clarabel(
    goal: &GoalCost,
    c: &[f64],
    b_x: &DenseMat,
    q_a: &[f64],
    limits: &[[f64; 2]],
    u_max: f64,
    regularization: f64,
) -> CappedCommand {
    solve(goal, c, b_x, q_a, limits, u_max, regularization, true)
}

#[allow(clippy::too_many_arguments)]
fn solve(
    goal: &GoalCost,
    c: &[f64],
    b_x: &DenseMat,
    q_a: &[f64],
    limits: &[[f64; 2]],
    u_max: f64,
    regularization: f64,
    clarabel_only: bool,
) -> CappedCommand {
    let (no, na) = (b_x.rows, b_x.cols);
    let nq = goal.layout.n_q;
    // The residual e0 at c and its rows B_e (B_x itself for a pose goal): e ~ e0 - B_e u.
    let rows = goal.residual_rows(c, b_x);
    let b_e = rows.as_ref().unwrap_or(b_x);
    let mut e0 = vec![0.0; goal.residual_len()];
    goal.residual(c, &mut e0);
    let w = goal.residual_weights();
    // P = 2 (B_e'WB_e + reg I), q = -2 B_e'W e0.
    let mut p = vec![0.0; na * na];
    let mut q = vec![0.0; na];
    for i in 0..na {
        for j in 0..na {
            let mut s = 0.0;
            for r in 0..e0.len() {
                s += b_e.at(r, i) * w[r] * b_e.at(r, j);
            }
            p[i * na + j] = 2.0 * s + if i == j { 2.0 * regularization } else { 0.0 };
        }
        let mut s = 0.0;
        for r in 0..e0.len() {
            s += b_e.at(r, i) * w[r] * e0[r];
        }
        q[i] = -2.0 * s;
    }
    let mut lo = vec![0.0; na];
    let mut hi = vec![0.0; na];
    for k in 0..na {
        // Within the limits: the cap intersected with the limits. Outside: no further out.
        lo[k] = (-u_max).max((limits[k][0] - q_a[k]).min(0.0));
        hi[k] = u_max.min((limits[k][1] - q_a[k]).max(0.0));
    }
    let fail = |status| CappedCommand { u_r: vec![0.0; na], predicted: c[..nq].to_vec(), status };
    let predict = |u_r: &[f64]| -> Vec<f64> {
        let delta: Vec<f64> = (0..no).map(|r| (0..na).map(|k| b_x.at(r, k) * u_r[k]).sum::<f64>()).collect();
        let mut out = vec![0.0; nq];
        goal.layout.retract(c, &delta, &mut out);
        out
    };
    if !clarabel_only && let Some(u_r) = super::solve_box_qp(&p, &q, &lo, &hi) {
        let predicted = predict(&u_r);
        return CappedCommand { u_r, predicted, status: StepStatus::Solved };
    }
    let pm = csc_from_dense(na, na, |i, j| p[i * na + j], true);
    // Rows: u <= hi, -u <= -lo  (A u + s = b, s >= 0).
    let am = csc_from_dense(
        2 * na,
        na,
        |i, j| {
            if i == j {
                1.0
            } else if i == j + na {
                -1.0
            } else {
                0.0
            }
        },
        false,
    );
    let mut b = hi.clone();
    b.extend(lo.iter().map(|x| -x));
    let cones = [SupportedConeT::NonnegativeConeT(2 * na)];
    let settings = match DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
    {
        Ok(s) => s,
        Err(_) => return fail(StepStatus::NumericalError),
    };
    let mut solver = match DefaultSolver::new(&pm, &q, &am, &b, &cones, settings) {
        Ok(s) => s,
        Err(_) => return fail(StepStatus::NumericalError),
    };
    solver.solve();
    let status = match solver.solution.status {
        SolverStatus::Solved => StepStatus::Solved,
        SolverStatus::AlmostSolved => StepStatus::AlmostSolved,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => StepStatus::IterationLimit,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => StepStatus::Infeasible,
        _ => StepStatus::NumericalError,
    };
    if !status.is_ok() || solver.solution.x.iter().any(|x| !x.is_finite()) {
        return fail(if status.is_ok() { StepStatus::NumericalError } else { status });
    }
    // Clip the interior-point solution onto the box (it is feasible to ~1e-10).
    let u_r: Vec<f64> =
        solver.solution.x.iter().zip(lo.iter().zip(&hi)).map(|(x, (l, h))| x.clamp(*l, *h)).collect();
    let predicted = predict(&u_r);
    CappedCommand { u_r, predicted, status }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unconstrained_optimum_inside_the_cap_is_exact_and_the_cap_binds_otherwise() {
        // x+ = c + u (identity B): the optimum is u = x_g - c when within the cap.
        let goal = GoalCost::scalar(vec![0.1, -0.2], vec![1.0, 1.0]);
        let mut b = DenseMat::zeros(2, 2);
        *b.at_mut(0, 0) = 1.0;
        *b.at_mut(1, 1) = 1.0;
        let lim = [[-5.0, 5.0], [-5.0, 5.0]];
        let r = capped_command(&goal, &[0.0, 0.0], &b, &[0.0, 0.0], &lim, 0.3, 0.0);
        assert!((r.u_r[0] - 0.1).abs() < 1e-7 && (r.u_r[1] + 0.2).abs() < 1e-7, "{:?}", r.u_r);
        let far = GoalCost::scalar(vec![2.0, -0.1], vec![1.0, 1.0]);
        let r = capped_command(&far, &[0.0, 0.0], &b, &[0.0, 0.0], &lim, 0.3, 0.0);
        assert!((r.u_r[0] - 0.3).abs() < 1e-9 && (r.u_r[1] + 0.1).abs() < 1e-7, "{:?}", r.u_r);
        // Joint limit closer than the cap.
        let r = capped_command(&far, &[0.0, 0.0], &b, &[4.9, 0.0], &lim, 0.3, 0.0);
        assert!((r.u_r[0] - 0.1).abs() < 1e-9, "{:?}", r.u_r);
    }
}
