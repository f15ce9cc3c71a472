//! The smoothed step: damped Newton on the log-barrier problem
//! `F(v) = kappa (1/2 v'Qv - tau'v) - sum log(barrier terms)`.

use super::problem::{CostMatrix, RowPattern, add_log_barrier, mat_vec, tr_mul_sparse};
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
    /// Cone block size (0: every row is a linear constraint).
    pub cone_dim: usize,
    /// Structural non-zero columns of each row.
    pub pattern: RowPattern,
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

/// Barrier value `-sum log(...)` at arguments `s`, or `None` if outside the domain.
fn barrier_value(bar: &BarrierData, s: &[f64]) -> Option<f64> {
    let mut f = 0.0;
    if bar.cone_dim == 0 {
        for &x in s {
            if x <= 0.0 || x.is_nan() {
                return None;
            }
            f -= x.ln();
        }
    } else {
        for w in s.chunks_exact(bar.cone_dim) {
            let g = w[0] * w[0] - w[1..].iter().map(|x| x * x).sum::<f64>();
            if w[0] <= 0.0 || g <= 0.0 || g.is_nan() {
                return None;
            }
            f -= g.ln();
        }
    }
    Some(f)
}

/// Whether `v` is strictly inside the barrier's domain.
pub fn strictly_feasible(bar: &BarrierData, v: &[f64], s: &mut Vec<f64>) -> bool {
    eval_args(bar, v, s);
    barrier_value(bar, s).is_some()
}

fn eval_args(bar: &BarrierData, v: &[f64], s: &mut Vec<f64>) {
    s.clear();
    for r in 0..bar.g.rows {
        s.push(dot(bar.g.row(r), v) + bar.c[r]);
    }
}

/// Gradient of the Lorentz-cone barrier `-sum log(w0^2 - |w_rest|^2)` with respect to its
/// arguments (into `w`), and its Hessian added to `h` through `C`. (The linear barrier has its own
/// one-pass kernel, [`add_log_barrier`].)
fn cone_barrier_derivatives(bar: &BarrierData, s: &[f64], w: &mut Vec<f64>, h: &mut [f64]) {
    resize(w, s.len());
    let m = bar.cone_dim;
    let n = bar.g.cols;
    for (k, blk) in s.chunks_exact(m).enumerate() {
        let g = blk[0] * blk[0] - blk[1..].iter().map(|x| x * x).sum::<f64>();
        // grad of -log g: -2 D w / g, D = diag(1, -1, ...).
        let mut dw = [0.0; 4];
        for i in 0..m {
            dw[i] = if i == 0 { blk[0] } else { -blk[i] };
        }
        for i in 0..m {
            w[k * m + i] = -2.0 * dw[i] / g;
        }
        // Hessian in w: -2 D / g + 4 (D w)(D w)' / g^2; H += C' Hw C (lower triangle).
        for i in 0..m {
            for j in 0..m {
                let d = if i != j {
                    0.0
                } else if i == 0 {
                    -2.0 / g
                } else {
                    2.0 / g
                };
                let hw = d + 4.0 * dw[i] * dw[j] / (g * g);
                if hw == 0.0 {
                    continue;
                }
                let (ri, rj) = (bar.g.row(k * m + i), bar.g.row(k * m + j));
                for a in 0..n {
                    let x = hw * ri[a];
                    if x != 0.0 {
                        for b in 0..=a {
                            h[a * n + b] += x * rj[b];
                        }
                    }
                }
            }
        }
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
    let b = barrier_value(bar, s)?;
    resize(tmp, cost.n_v);
    mat_vec(&cost.q, cost.n_v, v, tmp);
    Some(kappa * (0.5 * dot(v, tmp) - dot(tau, v)) + b)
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
    if bar.cone_dim == 0 {
        add_log_barrier(&bar.g, &bar.pattern, &ws.s, &mut ws.grad, &mut ws.h);
        return;
    }
    cone_barrier_derivatives(bar, &ws.s, &mut ws.w, &mut ws.h);
    resize(&mut ws.tmp, n);
    tr_mul_sparse(&bar.g, &bar.pattern, &ws.w, &mut ws.tmp);
    for i in 0..n {
        ws.grad[i] += ws.tmp[i];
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

/// `sum_r ln(x_r)` with one logarithm per block of factors (products kept within range).
#[inline]
fn sum_ln(x: impl Iterator<Item = f64>) -> f64 {
    let mut acc = 0.0;
    let mut prod = 1.0;
    for v in x {
        prod *= v;
        if !(1e-100..=1e100).contains(&prod) {
            acc += prod.ln();
            prod = 1.0;
        }
    }
    acc + prod.ln()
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
    if bar.cone_dim == 0 {
        newton_linear(cost, tau, kappa, bar, settings, ws)
    } else {
        newton_cone(cost, tau, kappa, bar, settings, ws)
    }
}

/// Newton on linear barrier rows. The line search evaluates the change of `F` in closed form,
/// `kappa (t dv'Qv + t^2/2 dv'Q dv - t tau'dv) - sum ln(1 + t (G dv)_r / s_r)`, which is exact
/// near convergence (no cancellation) and needs one logarithm per block of rows.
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
            let a = dot(bar.g.row(r), &ws.dv) / ws.s[r];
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
            let df = quad - sum_ln(ws.gdv.iter().map(|a| 1.0 + t * a));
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
