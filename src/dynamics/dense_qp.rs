//! A dense primal-dual interior-point solver (Mehrotra predictor-corrector) for the small QPs of
//! the exact step: `min 1/2 v'Qv - tau'v  s.t.  G v + c >= 0`, with the unconstrained minimizer
//! `Q^-1 tau` tried first. Checked against Clarabel in the tests.

use super::problem::{CostMatrix, RowPattern, add_gtdg_sparse, row_dot, tr_mul_sparse};
use super::status::StepStatus;
use crate::math::{DenseMat, cholesky_in_place, cholesky_solve_in_place, dot};

/// Reusable buffers.
#[derive(Clone, Debug, Default)]
pub struct QpWorkspace {
    /// Primal solution `v`.
    pub v: Vec<f64>,
    /// Multipliers (contact impulses) `lambda >= 0`, one per row.
    pub lambda: Vec<f64>,
    z: Vec<f64>,
    rd: Vec<f64>,
    rp: Vec<f64>,
    rc: Vec<f64>,
    dv: Vec<f64>,
    dz: Vec<f64>,
    dl: Vec<f64>,
    dza: Vec<f64>,
    dla: Vec<f64>,
    d: Vec<f64>,
    k: Vec<f64>,
    rhs: Vec<f64>,
    tmp: Vec<f64>,
    gv: Vec<f64>,
}

/// Outcome of a dense QP solve.
#[derive(Clone, Copy, Debug)]
pub struct QpOutcome {
    /// `Solved`, `IterationLimit` or `NumericalError`.
    pub status: StepStatus,
    /// Interior-point iterations (0 when the unconstrained minimizer is feasible).
    pub iterations: usize,
}

/// Clears `v` and fills it with `n` copies of `x`.
pub(super) fn set(v: &mut Vec<f64>, n: usize, x: f64) {
    v.clear();
    v.resize(n, x);
}

/// The largest absolute entry.
pub(super) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| f64::max(m, x.abs()))
}

/// Solves the QP into `ws.v`, `ws.lambda`.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    cost: &CostMatrix,
    tau: &[f64],
    g: &DenseMat,
    pattern: &RowPattern,
    c: &[f64],
    tol: f64,
    max_iter: usize,
    ws: &mut QpWorkspace,
) -> QpOutcome {
    solve_until(cost, tau, g, pattern, c, tol, max_iter, ws, |_| false)
}

/// [`solve`], stopped early (status `Solved`, `ws.v` the iterate) as soon as an interior-point
/// iterate `v` satisfies `good(v)`: phase 1 of the smoothed step needs a strictly feasible
/// point, not the optimum.
#[allow(clippy::too_many_arguments)]
pub fn solve_until<F: FnMut(&[f64]) -> bool>(
    cost: &CostMatrix,
    tau: &[f64],
    g: &DenseMat,
    pattern: &RowPattern,
    c: &[f64],
    tol: f64,
    max_iter: usize,
    ws: &mut QpWorkspace,
    mut good: F,
) -> QpOutcome {
    let n = cost.n_v;
    let m = g.rows;
    // Unconstrained minimizer.
    ws.v.clear();
    ws.v.extend_from_slice(tau);
    cholesky_solve_in_place(&cost.q_chol, n, &mut ws.v);
    set(&mut ws.lambda, m, 0.0);
    ws.gv.clear();
    for r in 0..m {
        ws.gv.push(row_dot(g, pattern, r, &ws.v));
    }
    if ws.gv.iter().zip(c).all(|(a, b)| a + b >= 0.0) {
        return QpOutcome { status: StepStatus::Solved, iterations: 0 };
    }
    // Interior point from the unconstrained minimizer.
    ws.z.clear();
    ws.z.extend(ws.gv.iter().zip(c).map(|(a, b)| f64::max(a + b, 1.0)));
    set(&mut ws.lambda, m, 1.0);
    let scale_d = 1.0 + inf_norm(tau);
    let scale_p = 1.0 + inf_norm(c);
    for it in 1..=max_iter {
        // Residuals.
        set(&mut ws.rd, n, 0.0);
        super::problem::mat_vec(&cost.q, n, &ws.v, &mut ws.rd);
        set(&mut ws.tmp, n, 0.0);
        tr_mul_sparse(g, pattern, &ws.lambda, &mut ws.tmp);
        for i in 0..n {
            ws.rd[i] = ws.rd[i] - tau[i] - ws.tmp[i];
        }
        ws.rp.clear();
        for r in 0..m {
            ws.rp.push(row_dot(g, pattern, r, &ws.v) + c[r] - ws.z[r]);
        }
        let mu = dot(&ws.z, &ws.lambda) / m as f64;
        let finite = mu.is_finite() && ws.rd.iter().chain(&ws.rp).chain(&ws.v).all(|x| x.is_finite());
        // Multipliers growing without bound signal an infeasible problem: leave the verdict to
        // Clarabel's certificates.
        if !finite || inf_norm(&ws.lambda) > 1e12 {
            return QpOutcome { status: StepStatus::NumericalError, iterations: it };
        }
        if inf_norm(&ws.rd) <= tol * scale_d
            && inf_norm(&ws.rp) <= tol * scale_p
            && mu <= tol * scale_p * scale_d.max(1.0) * 1e-2
        {
            return QpOutcome { status: StepStatus::Solved, iterations: it - 1 };
        }
        // Reduced matrix K = Q + G' D G, D = lambda / z.
        ws.d.clear();
        ws.d.extend(ws.lambda.iter().zip(&ws.z).map(|(l, z)| l / z));
        ws.k.clear();
        ws.k.extend_from_slice(&cost.q);
        add_gtdg_sparse(g, pattern, &ws.d, &mut ws.k);
        if !cholesky_in_place(&mut ws.k, n) {
            return QpOutcome { status: StepStatus::NumericalError, iterations: it };
        }
        // Affine (predictor) direction: rc = -z lambda.
        ws.rc.clear();
        ws.rc.extend(ws.z.iter().zip(&ws.lambda).map(|(z, l)| -z * l));
        direction(g, pattern, n, ws);
        let alpha_aff = max_step(&ws.z, &ws.dz).min(max_step(&ws.lambda, &ws.dl));
        let mut mu_aff = 0.0;
        for r in 0..m {
            mu_aff += (ws.z[r] + alpha_aff * ws.dz[r]) * (ws.lambda[r] + alpha_aff * ws.dl[r]);
        }
        mu_aff /= m as f64;
        let sigma = (mu_aff / mu).powi(3).clamp(0.0, 1.0);
        std::mem::swap(&mut ws.dza, &mut ws.dz);
        std::mem::swap(&mut ws.dla, &mut ws.dl);
        // Corrector: rc = -z lambda - dz_aff dl_aff + sigma mu.
        for r in 0..m {
            ws.rc[r] = -ws.z[r] * ws.lambda[r] - ws.dza[r] * ws.dla[r] + sigma * mu;
        }
        direction(g, pattern, n, ws);
        let alpha = (0.99 * max_step(&ws.z, &ws.dz).min(max_step(&ws.lambda, &ws.dl))).min(1.0);
        for i in 0..n {
            ws.v[i] += alpha * ws.dv[i];
        }
        for r in 0..m {
            ws.z[r] = f64::max(ws.z[r] + alpha * ws.dz[r], 1e-300);
            ws.lambda[r] = f64::max(ws.lambda[r] + alpha * ws.dl[r], 1e-300);
        }
        if good(&ws.v) {
            return QpOutcome { status: StepStatus::Solved, iterations: it };
        }
    }
    QpOutcome { status: StepStatus::IterationLimit, iterations: max_iter }
}

/// Newton direction for complementarity right-hand side `ws.rc`, with `ws.k` factored.
fn direction(g: &DenseMat, pattern: &RowPattern, n: usize, ws: &mut QpWorkspace) {
    let m = g.rows;
    // (Q + G'DG) dv = -rd + G' D (-rp + rc / lambda)
    ws.tmp.clear();
    for r in 0..m {
        ws.tmp.push(ws.d[r] * (-ws.rp[r] + ws.rc[r] / ws.lambda[r]));
    }
    set(&mut ws.rhs, n, 0.0);
    tr_mul_sparse(g, pattern, &ws.tmp, &mut ws.rhs);
    for i in 0..n {
        ws.rhs[i] -= ws.rd[i];
    }
    cholesky_solve_in_place(&ws.k, n, &mut ws.rhs);
    ws.dv.clear();
    ws.dv.extend_from_slice(&ws.rhs);
    // dl = (lambda / z)(-rp - G dv + rc / lambda); dz = (rc - z dl) / lambda.
    ws.dl.clear();
    ws.dz.clear();
    for r in 0..m {
        let gdv = row_dot(g, pattern, r, &ws.dv);
        let dl = ws.d[r] * (-ws.rp[r] - gdv + ws.rc[r] / ws.lambda[r]);
        ws.dl.push(dl);
        ws.dz.push((ws.rc[r] - ws.z[r] * dl) / ws.lambda[r]);
    }
}

fn max_step(x: &[f64], dx: &[f64]) -> f64 {
    let mut a: f64 = 1.0;
    for (xi, di) in x.iter().zip(dx) {
        if *di < 0.0 {
            a = a.min(-xi / di);
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `min 1/2 |v|^2 - tau'v` with `tau = (-1, 0.5)` (unconstrained minimizer infeasible) subject
    /// to `v0 >= 1` and `v0 + v1 >= 0.5`.
    fn problem() -> (CostMatrix, Vec<f64>, DenseMat, RowPattern, Vec<f64>) {
        let q = vec![1.0, 0.0, 0.0, 1.0];
        let cost = CostMatrix { n_v: 2, q: q.clone(), q_chol: q };
        let mut g = DenseMat::zeros(2, 2);
        *g.at_mut(0, 0) = 1.0;
        *g.at_mut(1, 0) = 1.0;
        *g.at_mut(1, 1) = 1.0;
        let mut pattern = RowPattern::default();
        let cols = [0usize, 1];
        pattern.rebuild(std::iter::repeat_n(&cols[..], 2), 1);
        (cost, vec![-1.0, 0.5], g, pattern, vec![-1.0, -0.5])
    }

    #[test]
    fn solves_to_the_kkt_point_and_stops_early_on_request() {
        let (cost, tau, g, pattern, c) = problem();
        let mut ws = QpWorkspace::default();
        let full = solve(&cost, &tau, &g, &pattern, &c, 1e-12, 100, &mut ws);
        assert!(full.status.is_ok() && full.iterations > 2, "{full:?}");
        // Optimum: v0 = 1 (active), v1 = 0.5 (free), multiplier of row 0 = v0 - tau0 = 2.
        assert!((ws.v[0] - 1.0).abs() < 1e-9 && (ws.v[1] - 0.5).abs() < 1e-9, "{:?}", ws.v);
        assert!((ws.lambda[0] - 2.0).abs() < 1e-8 && ws.lambda[1].abs() < 1e-8, "{:?}", ws.lambda);
        // As phase 1 uses it: the rows pushed in by 0.1, stopped as soon as the iterate is
        // inside the unshifted rows by 0.01.
        let shifted: Vec<f64> = c.iter().map(|c| c - 0.1).collect();
        let interior = |v: &[f64]| v[0] >= 1.01 && v[0] + v[1] >= 0.51;
        let early = solve_until(&cost, &tau, &g, &pattern, &shifted, 1e-12, 100, &mut ws, |v| interior(v));
        assert!(early.status.is_ok() && early.iterations < full.iterations, "{early:?} vs {full:?}");
        assert!(interior(&ws.v), "{:?}", ws.v);
    }
}
