//! The numerical data of one step: `min 1/2 v'Qv - tau'v` subject to the contact constraints.

use crate::math::{DenseMat, cholesky_in_place};

/// Cost data that depends only on the model and `h` (constant across steps): `Q` and its
/// Cholesky factor.
#[derive(Clone, Debug)]
pub struct CostMatrix {
    /// Number of velocity coordinates.
    pub n_v: usize,
    /// `Q = blkdiag(eps M_u + h^2 K_u + h D_u, h^2 K_a)` (row-major; `K_u`, `D_u` the springs and
    /// dampers of elastic object joints, zero for rigid objects).
    pub q: Vec<f64>,
    /// Lower Cholesky factor of `Q` (row-major).
    pub q_chol: Vec<f64>,
}

impl CostMatrix {
    /// Builds `Q` for a model and time step, with the object mass matrix at the neutral
    /// configuration (scaled by [`crate::model::Model::mass_scale`]).
    ///
    /// Panics when `Q` is not positive definite in floating point (see [`CostMatrix::try_new`];
    /// a validated task never is: [`crate::task::Task`] checks it on load).
    pub fn new(model: &crate::model::Model, h: f64) -> CostMatrix {
        CostMatrix::try_new(model, h).expect("Q is positive definite (checked when the task was loaded)")
    }

    /// [`CostMatrix::new`], or `None` when `Q` is not positive definite in floating point: a
    /// time step `h` (s, > 0) so small or so large that `h^2 K_a` or the scaled object mass
    /// underflows to zero or overflows.
    pub fn try_new(model: &crate::model::Model, h: f64) -> Option<CostMatrix> {
        let n = model.n_v;
        let mut q = vec![0.0; n * n];
        for (k, kp) in model.kp.iter().enumerate() {
            let i = model.n_v_obj + k;
            q[i * n + i] = h * h * kp;
        }
        let mut c = CostMatrix { n_v: n, q, q_chol: Vec::new() };
        c.try_set_mass(model, model.mass_matrix(), h).then_some(c)
    }

    /// Sets the object block to `eps M_u` for the true mass matrix `m_u` (`n_v_obj` square) and
    /// refactors.
    pub fn set_mass(&mut self, model: &crate::model::Model, m_u: &[f64], h: f64) {
        let ok = self.try_set_mass(model, m_u, h);
        assert!(ok, "Q is positive definite by construction (masses, inertias, kp > 0)");
    }

    /// [`CostMatrix::set_mass`]; false (and `Q` left unfactored) when `Q` is not positive
    /// definite in floating point (non-finite or underflowed entries).
    pub fn try_set_mass(&mut self, model: &crate::model::Model, m_u: &[f64], h: f64) -> bool {
        let (n, nu) = (self.n_v, model.n_v_obj);
        let eps = model.mass_scale_for(m_u, h);
        for r in 0..nu {
            for c in 0..nu {
                self.q[r * n + c] = eps * m_u[r * nu + c];
            }
        }
        for (i, extra) in elastic_diagonal(model, h) {
            self.q[i * n + i] += extra;
        }
        self.q_chol.clear();
        self.q_chol.extend_from_slice(&self.q);
        self.q.iter().all(|x| x.is_finite())
            && cholesky_in_place(&mut self.q_chol, n)
            && self.q_chol.iter().all(|x| x.is_finite())
    }
}

/// The implicit springs and dampers of the elastic object joints: `(v index, h^2 k + h d)` for
/// every joint with a spring or a damper.
pub fn elastic_diagonal(model: &crate::model::Model, h: f64) -> impl Iterator<Item = (usize, f64)> + '_ {
    model
        .joints
        .iter()
        .filter(|j| j.stiffness != 0.0 || j.damping != 0.0)
        .map(move |j| (j.v_index, h * h * j.stiffness + h * j.damping))
}

/// Fills `tau = [h tau_u_ext; h K_a (u - q_a)]` with the model's constant object force; a model
/// whose object forces vary ([`crate::model::Model::object_force_varies`]) has its first
/// `n_v_obj` entries replaced by the caller.
pub fn fill_tau(model: &crate::model::Model, h: f64, q: &[f64], u: &[f64], tau: &mut Vec<f64>) {
    tau.clear();
    tau.extend(model.gravity_force().iter().map(|g| h * g));
    for (k, kp) in model.kp.iter().enumerate() {
        tau.push(h * kp * (u[k] - q[model.n_u_obj + k]));
        // (the robot coordinates follow the n_u_obj object position coordinates in q)
    }
}

/// `y = M x` for a row-major square matrix.
#[inline]
pub fn mat_vec(m: &[f64], n: usize, x: &[f64], y: &mut [f64]) {
    for i in 0..n {
        y[i] = crate::math::dot(&m[i * n..(i + 1) * n], x);
    }
}

/// Which columns of each constraint row can be non-zero (rows of one contact share the pair's
/// structural columns); lets the Hessian updates skip the zeros.
#[derive(Clone, Debug, Default)]
pub struct RowPattern {
    /// `start[r]..start[r + 1]` indexes `idx` for row `r`.
    pub start: Vec<usize>,
    /// Column indices, ascending within each row.
    pub idx: Vec<usize>,
}

impl RowPattern {
    /// Rebuilds the pattern: `rows_per_contact` rows for each contact's pair columns.
    pub fn rebuild<'a>(&mut self, contacts: impl Iterator<Item = &'a [usize]>, rows_per_contact: usize) {
        self.start.clear();
        self.idx.clear();
        self.start.push(0);
        for cols in contacts {
            for _ in 0..rows_per_contact {
                self.idx.extend_from_slice(cols);
                self.start.push(self.idx.len());
            }
        }
    }
    /// Columns of row `r`.
    #[inline(always)]
    pub fn row(&self, r: usize) -> &[usize] {
        &self.idx[self.start[r]..self.start[r + 1]]
    }
}

/// Row `r` of `g` times `v` over the row's structural columns: the full dot product's sum, in
/// the same (ascending) order, without its products with structural zeros.
#[inline(always)]
pub fn row_dot(g: &DenseMat, pattern: &RowPattern, r: usize, v: &[f64]) -> f64 {
    let row = g.row(r);
    let mut acc = -0.0;
    for &j in pattern.row(r) {
        acc += row[j] * v[j];
    }
    acc
}

/// `H += G' diag(d) G` on the lower triangle, visiting only the pattern's columns.
#[inline]
pub fn add_gtdg_sparse(g: &DenseMat, pattern: &RowPattern, d: &[f64], h: &mut [f64]) {
    let n = g.cols;
    for r in 0..g.rows {
        let row = g.row(r);
        let idx = pattern.row(r);
        let dr = d[r];
        for (p, &i) in idx.iter().enumerate() {
            let a = dr * row[i];
            let hi = &mut h[i * n..i * n + n];
            for &j in &idx[..=p] {
                hi[j] += a * row[j];
            }
        }
    }
}

/// `out = G' w`, visiting only the pattern's columns.
#[inline]
pub fn tr_mul_sparse(g: &DenseMat, pattern: &RowPattern, w: &[f64], out: &mut [f64]) {
    out.iter_mut().for_each(|x| *x = 0.0);
    for r in 0..g.rows {
        let row = g.row(r);
        let wr = w[r];
        for &i in pattern.row(r) {
            out[i] += wr * row[i];
        }
    }
}
