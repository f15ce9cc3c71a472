//! The smoothed step: damped Newton on the log-barrier problem
//! `F(v) = kappa (1/2 v'Qv - tau'v) - sum log(barrier terms)`.

use super::friction::Cone;
use super::problem::{CostMatrix, RowPattern, mat_vec, row_dot};
use super::settings::DynamicsSettings;
use super::status::StepStatus;
use crate::math::{DenseMat, cholesky_in_place, cholesky_solve_in_place, dot};

/// The constraint data of the barrier, in `f64`.
#[derive(Clone, Debug, Default)]
pub struct BarrierData {
    /// Rows `G` (pyramid) or `C` (cones), `n_rows x n_v`.
    pub g: DenseMat,
    /// Offsets `c`.
    pub c: Vec<f64>,
    /// The cone of the rows (pyramid rows: nonnegative; icecream: Lorentz blocks).
    pub cone: Cone,
    /// Structural non-zero columns of each row.
    pub pattern: RowPattern,
    /// Support friction (empty without): its smoothed term is part of `F`.
    pub support: super::support::SupportRows,
}

/// Reusable buffers of the Newton solver.
#[derive(Clone, Debug, Default)]
pub struct NewtonWorkspace {
    /// Current iterate.
    pub v: Vec<f64>,
    /// Barrier arguments `G v + c` at the iterate.
    pub s: Vec<f64>,
    /// Hessian of `F` (its Cholesky factor after [`newton`] / [`hessian_factor`]).
    pub h: Vec<f64>,
    grad: Vec<f64>,
    dv: Vec<f64>,
    gdv: Vec<f64>,
    trial: Vec<f64>,
    w: Vec<f64>,
    tmp: Vec<f64>,
}

/// Outcome of a Newton solve.
#[derive(Clone, Copy, Debug)]
pub struct NewtonOutcome {
    /// Status.
    pub status: StepStatus,
    /// Newton iterations (Hessian factorizations).
    pub iterations: usize,
}

fn resize(v: &mut Vec<f64>, n: usize) {
    v.clear();
    v.resize(n, 0.0);
}

/// Whether `v` is strictly inside the barrier's domain.
pub fn strictly_feasible(bar: &BarrierData, v: &[f64], s: &mut Vec<f64>) -> bool {
    eval_args(bar, v, s);
    bar.cone.barrier_value(s).is_some()
}

fn eval_args(bar: &BarrierData, v: &[f64], s: &mut Vec<f64>) {
    s.clear();
    for r in 0..bar.g.rows {
        s.push(row_dot(&bar.g, &bar.pattern, r, v) + bar.c[r]);
    }
}

/// Objective `F(v)` given the barrier arguments at `v`.
fn objective(
    cost: &CostMatrix,
    tau: &[f64],
    kappa: f64,
    v: &[f64],
    s: &[f64],
    bar: &BarrierData,
    tmp: &mut Vec<f64>,
) -> Option<f64> {
    let b = bar.cone.barrier_value(s)?;
    resize(tmp, cost.n_v);
    mat_vec(&cost.q, cost.n_v, v, tmp);
    Some(kappa * (0.5 * dot(v, tmp) - dot(tau, v)) + b + bar.support.value(kappa, v))
}

/// Gradient of `F` at the workspace iterate (needs `ws.s` current), into `ws.grad`; and the
/// Hessian into `ws.h` (lower triangle, unfactored).
fn gradient_hessian(cost: &CostMatrix, tau: &[f64], kappa: f64, bar: &BarrierData, ws: &mut NewtonWorkspace) {
    let n = cost.n_v;
    resize(&mut ws.grad, n);
    mat_vec(&cost.q, n, &ws.v, &mut ws.grad);
    for i in 0..n {
        ws.grad[i] = kappa * (ws.grad[i] - tau[i]);
    }
    ws.h.clear();
    ws.h.extend(cost.q.iter().map(|x| kappa * x));
    bar.cone.add_barrier_derivatives(&bar.g, &bar.pattern, &ws.s, &mut ws.grad, &mut ws.h, &mut ws.w);
    if !bar.support.is_empty() {
        bar.support.add_derivatives(kappa, &ws.v, &mut ws.grad, &mut ws.h);
    }
}

/// Computes and factors the Hessian of `F` at `ws.v` into `ws.h`. Returns `false` if the
/// factorization fails.
pub fn hessian_factor(
    cost: &CostMatrix,
    tau: &[f64],
    kappa: f64,
    bar: &BarrierData,
    ws: &mut NewtonWorkspace,
) -> bool {
    let v = std::mem::take(&mut ws.v);
    eval_args(bar, &v, &mut ws.s);
    ws.v = v;
    gradient_hessian(cost, tau, kappa, bar, ws);
    cholesky_in_place(&mut ws.h, cost.n_v)
}

/// The Newton direction `dv = -H^-1 grad` at the workspace iterate (`ws.s` current) into `ws.dv`,
/// with `H` factored in `ws.h`; returns the squared Newton decrement `lambda^2`, or `None` when the
/// factorization fails or a value is not finite.
fn newton_direction(
    cost: &CostMatrix,
    tau: &[f64],
    kappa: f64,
    bar: &BarrierData,
    ws: &mut NewtonWorkspace,
) -> Option<f64> {
    let n = cost.n_v;
    gradient_hessian(cost, tau, kappa, bar, ws);
    if !cholesky_in_place(&mut ws.h, n) {
        return None;
    }
    ws.dv.clear();
    ws.dv.extend(ws.grad.iter().map(|g| -g));
    cholesky_solve_in_place(&ws.h, n, &mut ws.dv);
    let lam2 = -dot(&ws.grad, &ws.dv);
    lam2.is_finite().then_some(lam2)
}

/// How iteration `it` ends: converged, or no acceptable step (then solved only at the precision
/// limit of `F`), or `None` to go on.
fn iteration_outcome(
    converged: bool,
    accepted: bool,
    lam2: f64,
    it: usize,
    settings: &DynamicsSettings,
) -> Option<NewtonOutcome> {
    if converged {
        return Some(NewtonOutcome { status: StepStatus::Solved, iterations: it + 1 });
    }
    if !accepted {
        // No decrease along a descent direction: at the precision limit of F.
        let status = if lam2 * 0.5 <= settings.newton_tol * 1e4 {
            StepStatus::Solved
        } else {
            StepStatus::NumericalError
        };
        return Some(NewtonOutcome { status, iterations: it + 1 });
    }
    None
}

/// Damped Newton from the strictly feasible `ws.v`. On return `ws.v` is the solution.
pub fn newton(
    cost: &CostMatrix,
    tau: &[f64],
    kappa: f64,
    bar: &BarrierData,
    settings: &DynamicsSettings,
    ws: &mut NewtonWorkspace,
) -> NewtonOutcome {
    match bar.cone {
        Cone::Nonnegative => newton_linear(cost, tau, kappa, bar, settings, ws),
        Cone::Lorentz { .. } => newton_cone(cost, tau, kappa, bar, settings, ws),
    }
}

/// Newton on nonnegative barrier rows. The line search evaluates the change of `F` in closed
/// form, `kappa (t dv'Qv + t^2/2 dv'Q dv - t tau'dv) - sum ln(1 + t (G dv)_r / s_r)`
/// ([`Cone::nonnegative_change`]), which is exact near convergence (no cancellation).
fn newton_linear(
    cost: &CostMatrix,
    tau: &[f64],
    kappa: f64,
    bar: &BarrierData,
    settings: &DynamicsSettings,
    ws: &mut NewtonWorkspace,
) -> NewtonOutcome {
    let n = cost.n_v;
    let mut s = std::mem::take(&mut ws.s);
    eval_args(bar, &ws.v, &mut s);
    ws.s = s;
    if ws.s.iter().any(|x| x.is_nan() || *x <= 0.0) {
        return NewtonOutcome { status: StepStatus::Infeasible, iterations: 0 };
    }
    for it in 0..settings.newton_max_iterations {
        let Some(lam2) = newton_direction(cost, tau, kappa, bar, ws) else {
            return NewtonOutcome { status: StepStatus::NumericalError, iterations: it + 1 };
        };
        // Ratios a_r = (G dv)_r / s_r; the step keeps 1 + t a_r > 0.
        ws.gdv.clear();
        let mut t_max = f64::INFINITY;
        for r in 0..bar.g.rows {
            let a = row_dot(&bar.g, &bar.pattern, r, &ws.dv) / ws.s[r];
            if a < 0.0 {
                t_max = t_max.min(-1.0 / a);
            }
            ws.gdv.push(a);
        }
        resize(&mut ws.tmp, n);
        mat_vec(&cost.q, n, &ws.dv, &mut ws.tmp);
        let dqd = dot(&ws.dv, &ws.tmp);
        let dqv = dot(&ws.v, &ws.tmp);
        let tdv = dot(tau, &ws.dv);
        // Converged: the last Newton step lies deep in the quadratic region, where F cannot
        // resolve its decrease; take it (it squares the remaining error).
        let converged = lam2 * 0.5 <= settings.newton_tol;
        let mut t = f64::min(1.0, 0.99 * t_max);
        let mut accepted = converged;
        while !accepted && t > 1e-18 {
            let quad = kappa * (t * dqv + 0.5 * t * t * dqd - t * tdv);
            let mut df = quad + Cone::nonnegative_change(&ws.gdv, t);
            if !bar.support.is_empty() {
                df += bar.support.change(kappa, &ws.v, &ws.dv, t);
            }
            if df <= -settings.armijo * t * lam2 {
                accepted = true;
            } else {
                t *= settings.backtrack;
            }
        }
        if accepted {
            for i in 0..n {
                ws.v[i] += t * ws.dv[i];
            }
            for r in 0..bar.g.rows {
                ws.s[r] *= 1.0 + t * ws.gdv[r];
            }
        }
        if let Some(done) = iteration_outcome(converged, accepted, lam2, it, settings) {
            return done;
        }
    }
    NewtonOutcome { status: StepStatus::IterationLimit, iterations: settings.newton_max_iterations }
}

/// Newton on Lorentz-cone barrier blocks (backtracking on `F` with domain checks).
fn newton_cone(
    cost: &CostMatrix,
    tau: &[f64],
    kappa: f64,
    bar: &BarrierData,
    settings: &DynamicsSettings,
    ws: &mut NewtonWorkspace,
) -> NewtonOutcome {
    let mut s = std::mem::take(&mut ws.s);
    eval_args(bar, &ws.v, &mut s);
    ws.s = s;
    let mut tmp = std::mem::take(&mut ws.tmp);
    let mut f = match objective(cost, tau, kappa, &ws.v, &ws.s, bar, &mut tmp) {
        Some(f) => f,
        None => {
            ws.tmp = tmp;
            return NewtonOutcome { status: StepStatus::Infeasible, iterations: 0 };
        }
    };
    ws.tmp = tmp;
    for it in 0..settings.newton_max_iterations {
        let Some(lam2) = newton_direction(cost, tau, kappa, bar, ws) else {
            return NewtonOutcome { status: StepStatus::NumericalError, iterations: it + 1 };
        };
        let mut t = 1.0;
        let converged = lam2 * 0.5 <= settings.newton_tol;
        let slope = -lam2;
        let mut accepted = false;
        for _ in 0..60 {
            ws.trial.clear();
            ws.trial.extend(ws.v.iter().zip(&ws.dv).map(|(v, d)| v + t * d));
            let mut s = std::mem::take(&mut ws.w);
            eval_args(bar, &ws.trial, &mut s);
            let mut tmp = std::mem::take(&mut ws.tmp);
            let ft = objective(cost, tau, kappa, &ws.trial, &s, bar, &mut tmp);
            ws.tmp = tmp;
            if let Some(ft) = ft
                && (ft <= f + settings.armijo * t * slope
                    || (converged && ft <= f + 1e-14 * f.abs().max(1.0)))
            {
                std::mem::swap(&mut ws.v, &mut ws.trial);
                ws.w = std::mem::replace(&mut ws.s, s);
                f = ft;
                accepted = true;
                break;
            }
            ws.w = s;
            if converged {
                break;
            }
            t *= settings.backtrack;
        }
        if let Some(done) = iteration_outcome(converged, accepted, lam2, it, settings) {
            return done;
        }
    }
    NewtonOutcome { status: StepStatus::IterationLimit, iterations: settings.newton_max_iterations }
}
