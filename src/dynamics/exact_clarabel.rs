//! The exact step with Clarabel: a QP (pyramid) or SOCP (icecream).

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
    let tol = tol.max(1e-12);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(max_iter as u32)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .build();
    let settings = match settings {
        Ok(s) => s,
        Err(_) => {
            return ClarabelOutcome {
                status: StepStatus::NumericalError,
                iterations: 0,
                v: vec![0.0; n],
                z: vec![0.0; g.rows],
            };
        }
    };
    let mut solver = match DefaultSolver::new(&p, &q, &a, c, &cones, settings) {
        Ok(s) => s,
        Err(_) => {
            return ClarabelOutcome {
                status: StepStatus::NumericalError,
                iterations: 0,
                v: vec![0.0; n],
                z: vec![0.0; g.rows],
            };
        }
    };
    solver.solve();
    let sol = &solver.solution;
    let status = map_status(sol.status);
    let finite = sol.x.iter().all(|x| x.is_finite());
    ClarabelOutcome {
        status: if finite { status } else { StepStatus::NumericalError },
        iterations: sol.iterations as usize,
        v: sol.x.clone(),
        z: sol.z.clone(),
    }
}
