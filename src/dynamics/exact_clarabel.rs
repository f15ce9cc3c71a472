//! The exact step with Clarabel: a QP (pyramid) or SOCP (icecream), and with support friction
//! ([`super::support`]) the SOCP over `(v, t)` with an epigraph variable per supported body.

use super::friction::Cone;
use super::problem::CostMatrix;
use super::status::StepStatus;
use crate::math::{DenseMat, csc_from_dense};
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus};

/// Result of a Clarabel solve.
#[derive(Clone, Debug)]
pub struct ClarabelOutcome {
    /// Mapped status.
    pub status: StepStatus,
    /// Interior-point iterations.
    pub iterations: usize,
    /// Primal solution.
    pub v: Vec<f64>,
    /// Duals (impulses) per row.
    pub z: Vec<f64>,
}

/// Maps Clarabel's status.
pub fn map_status(s: SolverStatus) -> StepStatus {
    match s {
        SolverStatus::Solved => StepStatus::Solved,
        SolverStatus::AlmostSolved => StepStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => StepStatus::Infeasible,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => StepStatus::IterationLimit,
        _ => StepStatus::NumericalError,
    }
}

/// Solves `min 1/2 v'Qv - tau'v` s.t. `G v + c` in `cone` (every row nonnegative, or each block
/// of rows in a Lorentz cone).
pub fn solve(
    cost: &CostMatrix,
    tau: &[f64],
    g: &DenseMat,
    c: &[f64],
    cone: Cone,
    tol: f64,
    max_iter: usize,
) -> ClarabelOutcome {
    let n = cost.n_v;
    let p = csc_from_dense(n, n, |i, j| cost.q[i * n + j], true);
    let a = csc_from_dense(g.rows, n, |i, j| -g.at(i, j), false);
    let q: Vec<f64> = tau.iter().map(|t| -t).collect();
    let cones = cone.clarabel_cones(g.rows);
    run(Program { p, q, a, b: c, cones }, tol, max_iter, n, g.rows)
}

/// A conic program in Clarabel's form: `min 1/2 x'Px + q'x` s.t. `b - A x` in `cones`.
struct Program<'a> {
    p: clarabel::algebra::CscMatrix<f64>,
    q: Vec<f64>,
    a: clarabel::algebra::CscMatrix<f64>,
    b: &'a [f64],
    cones: Vec<clarabel::solver::SupportedConeT<f64>>,
}

/// Solves `program` to `tol` (at least 1e-12) in at most `max_iter` iterations; the outcome
/// keeps the first `n` primal values and the first `n_rows` duals.
fn run(program: Program<'_>, tol: f64, max_iter: usize, n: usize, n_rows: usize) -> ClarabelOutcome {
    let fail = || ClarabelOutcome {
        status: StepStatus::NumericalError,
        iterations: 0,
        v: vec![0.0; n],
        z: vec![0.0; n_rows],
    };
    let tol = tol.max(1e-12);
    let Ok(settings) = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(max_iter as u32)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .build()
    else {
        return fail();
    };
    let Program { p, q, a, b, cones } = program;
    let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, b, &cones, settings) else { return fail() };
    solver.solve();
    let sol = &solver.solution;
    let status = map_status(sol.status);
    let finite = sol.x.iter().all(|x| x.is_finite());
    ClarabelOutcome {
        status: if finite { status } else { StepStatus::NumericalError },
        iterations: sol.iterations as usize,
        v: sol.x[..n].to_vec(),
        z: sol.z[..n_rows].to_vec(),
    }
}

/// The exact step with support friction: `min 1/2 v'Qv - tau'v + sum_b a_b t_b` s.t. the
/// contact rows `G v + c` in their cone and `(t_b, J_b v)` in a Lorentz cone per supported body.
/// The solution's `v` has the `n_v` velocities (the `t_b` dropped), `z` the contact rows' duals.
pub fn solve_with_support(
    cost: &CostMatrix,
    tau: &[f64],
    bar: &super::smoothed::BarrierData,
    tol: f64,
    max_iter: usize,
) -> ClarabelOutcome {
    let (n, nb, g) = (cost.n_v, bar.support.a.len(), &bar.g);
    let nx = n + nb;
    let sup = &bar.support.rows;
    let p = csc_from_dense(nx, nx, |i, j| if i < n && j < n { cost.q[i * n + j] } else { 0.0 }, true);
    // Rows: the contacts (A = -[G 0], b = c), then per body (t_b, J_b v) = -A x (b = 0).
    let rows = g.rows + 3 * nb;
    let a = csc_from_dense(
        rows,
        nx,
        |i, j| {
            if i < g.rows {
                return if j < n { -g.at(i, j) } else { 0.0 };
            }
            let (k, r) = ((i - g.rows) / 3, (i - g.rows) % 3);
            match (r, j < n) {
                (0, false) => -f64::from(j - n == k),
                (0, true) => 0.0,
                (_, true) => -sup.at(2 * k + r - 1, j),
                (_, false) => 0.0,
            }
        },
        false,
    );
    let mut q: Vec<f64> = tau.iter().map(|t| -t).collect();
    q.extend_from_slice(&bar.support.a);
    let mut b = bar.c.clone();
    b.resize(rows, 0.0);
    let mut cones = bar.cone.clarabel_cones(g.rows);
    if g.rows == 0 {
        cones.clear();
    }
    cones.extend((0..nb).map(|_| clarabel::solver::SupportedConeT::SecondOrderConeT(3)));
    run(Program { p, q, a, b: &b, cones }, tol, max_iter, n, g.rows)
}
