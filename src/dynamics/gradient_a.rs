//! `A = dq+/dq = I + h dv*/dq` by the implicit function theorem: `dv*/dq = -H^-1 d(grad F)/dq`
//! at the fixed solution `v*`. The derivative of `grad F` comes from evaluating it with dual-number
//! configurations, which carries exact derivatives of the signed distances, normals, witness points
//! and contact Jacobians; `N` lanes give `N` columns per pass.

use super::constraints::Constraints;
use super::problem::CostMatrix;
use super::settings::DynamicsSettings;
use crate::math::{DenseMat, Dual, Real, cholesky_solve_in_place, dot};
use crate::model::{Frames, Model};

/// Buffers for passes with `N` lanes.
#[derive(Clone, Debug, Default)]
pub struct DualWorkspace<const N: usize> {
    cons: Constraints<Dual<N>>,
    q: Vec<Dual<N>>,
    grad: Vec<Dual<N>>,
    s: Vec<Dual<N>>,
    w: Vec<Dual<N>>,
    col: Vec<f64>,
    frames: Frames<Dual<N>>,
    mass: Vec<Dual<N>>,
    force: Vec<Dual<N>>,
    dq: Vec<f64>,
    out: Vec<f64>,
    support_rows: Vec<Dual<N>>,
    support_a: Vec<f64>,
}

/// The solved step that `A` differentiates.
pub struct Solved<'a> {
    /// The system.
    pub model: &'a Model,
    /// Its settings.
    pub settings: &'a DynamicsSettings,
    /// `Q`.
    pub cost: &'a CostMatrix,
    /// Cholesky factor of the Hessian of `F` at `v*`.
    pub h_factor: &'a [f64],
    /// The solution `v*`.
    pub v: &'a [f64],
    /// Configuration.
    pub q: &'a [f64],
    /// Command.
    pub u: &'a [f64],
    /// Barrier weight.
    pub kappa: f64,
}

/// Writes columns `start..start + lanes` (`lanes <= N`) of `A` into `a`, at column
/// `k - col_offset` for coordinate `k`; with `velocity`, the columns of `dv*/dq` instead (`a`
/// has `n_v` rows then).
pub fn columns<const N: usize>(
    p: &Solved<'_>,
    ws: &mut DualWorkspace<N>,
    start: usize,
    lanes: usize,
    a: &mut DenseMat,
    col_offset: usize,
    velocity: bool,
) {
    let m = p.model;
    let (n, nq, h) = (m.n_v, m.n_q, p.settings.h);
    ws.q.clear();
    ws.q.extend(
        p.q.iter().enumerate().map(|(i, &x)| {
            if i >= start && i < start + lanes { Dual::var(x, i - start) } else { Dual::cst(x) }
        }),
    );
    ws.cons.build(m, p.settings.friction_cone, p.settings.n_d, h, &ws.q);
    // grad F = kappa (Q(q) v - tau(q)) + sum_r rows_r' * dbarrier/ds_r
    let nvo = m.n_v_obj;
    if m.mass_varies() {
        m.object_mass_matrix_at(&ws.q, &mut ws.frames, &mut ws.mass);
    }
    if m.object_force_varies() {
        if !m.mass_varies() {
            m.frames_into(&ws.q, &mut ws.frames);
        }
        m.object_force_at(&ws.q, &ws.frames, &mut ws.force);
    }
    // Q's object block as a function of q: eps(q) M_u(q), eps from max diag M_u(q) (the springs
    // and dampers on its diagonal are constant: no derivative).
    let eps = if m.mass_varies() { m.mass_scale_for(&ws.mass, h) } else { Dual::cst(m.mass_scale(h)) };
    ws.grad.clear();
    for i in 0..n {
        let qv = if i < nvo && m.mass_varies() {
            let mut acc = Dual::cst(0.0);
            for c in 0..nvo {
                acc += ws.mass[i * nvo + c] * (eps * p.v[c]);
            }
            acc
        } else {
            Dual::cst(dot(&p.cost.q[i * n..(i + 1) * n], p.v))
        };
        let tau_i = if i < nvo && m.object_force_varies() {
            ws.force[i] * h
        } else if i < nvo {
            Dual::cst(h * m.gravity_force()[i])
        } else {
            let k = i - nvo;
            (Dual::cst(p.u[k]) - ws.q[m.n_u_obj + k]) * (h * m.kp[k])
        };
        ws.grad.push((qv - tau_i) * p.kappa);
    }
    let rows = ws.cons.n_rows();
    ws.s.clear();
    for r in 0..rows {
        let row = &ws.cons.rows[r * n..(r + 1) * n];
        let mut acc = ws.cons.offsets[r];
        for (g, vi) in row.iter().zip(p.v) {
            acc += *g * *vi;
        }
        ws.s.push(acc);
    }
    ws.cons.friction.constraint_cone().barrier_gradient(&ws.s, &mut ws.w);
    for r in 0..rows {
        let row = &ws.cons.rows[r * n..(r + 1) * n];
        for i in 0..n {
            ws.grad[i] += row[i] * ws.w[r];
        }
    }
    if m.support.is_some() {
        // The support term's gradient through J_k(q), the support points' Jacobians (at the
        // frames the constraints were built at).
        super::support::build(m, ws.cons.frames(), h, &mut ws.support_rows, &mut ws.support_a);
        super::support::add_gradient(&ws.support_rows, &ws.support_a, p.kappa, p.v, &mut ws.grad);
    }
    for lane in 0..lanes {
        ws.col.clear();
        ws.col.extend(ws.grad.iter().map(|g| -g.d[lane]));
        cholesky_solve_in_place(p.h_factor, n, &mut ws.col);
        let k = start + lane;
        if velocity {
            for i in 0..n {
                *a.at_mut(i, k - col_offset) = ws.col[i];
            }
        } else if m.has_ball_joint() {
            ws.dq.clear();
            ws.dq.resize(nq, 0.0);
            ws.dq[k] = 1.0;
            ws.out.resize(nq, 0.0);
            m.integrate_derivative(p.q, p.v, &ws.dq, &ws.col, h, &mut ws.out);
            for i in 0..nq {
                *a.at_mut(i, k - col_offset) = ws.out[i];
            }
        } else {
            for i in 0..nq {
                *a.at_mut(i, k - col_offset) = if i == k { 1.0 } else { 0.0 } + h * ws.col[i];
            }
        }
    }
}
