//! Support friction: Coulomb friction of planar objects with the table under the plane
//! (`[world] support`, [`crate::model::SupportFriction`]).
//!
//! Each object body `b` of mass `m_b` rests on the table on its support points (the end centres
//! of its capsules, the centres of its spheres, the corners of its boxes; its centre of mass
//! without geometry), each carrying an equal share `N_k` of its weight `m_b g`; over a step the
//! table's friction impulse at point `k` is at most `a_k = h mu N_k` against the point's
//! in-plane velocity `J_k v` (`J_k`: 2 rows, the in-plane axes of the point Jacobian). Two or
//! more points per body give the table's resistance to turning as well (a link of a rope turning
//! about its own centre). In the step's convex program that is the dissipation term
//! `a_k |J_k v|` per point (`b` below stands for a point):
//!
//! - **exact step**: `min 1/2 v'Qv - tau'v + sum_b a_b t_b` with `(t_b, J_b v)` in a Lorentz
//!   cone, solved by Clarabel (the epigraph variables `t_b` have no quadratic cost);
//! - **smoothed step**: the same term smoothed by the log barrier with the contacts' `kappa`:
//!   `min_t kappa a t - ln(t^2 - r^2)` is, in closed form, `psi(r) = w - ln(1 + w)` (a constant
//!   dropped), `w = sqrt(1 + c^2 r^2)`, `c = kappa a_b`, `r = |J_b v|`. It tends to
//!   `kappa a_b r` (Coulomb) for large `c r` and is `c^2 r^2 / 4` near rest: the table holds a
//!   body still against small forces as stiction does, smoothed as the contacts are. Its
//!   gradient is `c^2 / (1 + w) J'J v`, its Hessian
//!   `c^2 / (1 + w) J'J - c^4 / (w (1 + w)^2) (J'J v)(J'J v)'` (positive definite in the
//!   plane).
//!
//! The points' shares are equal, not weighted to put the load centre at the centre of mass
//! (for the symmetric links and boxes of the tasks they coincide).

use crate::math::{DenseMat, Real, V3};
use crate::model::{Frames, Model};

/// The support rows of a step: `J_k` (2 rows per support point, `n_v` columns) and `a_k`.
#[derive(Clone, Debug, Default)]
pub struct SupportRows {
    /// `J_k` of every support point, 2 rows each.
    pub rows: DenseMat,
    /// `a_k = h mu N_k` (N s), one per support point.
    pub a: Vec<f64>,
}

impl SupportRows {
    /// Whether there is no support friction.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// `J_b v` of body `k` (2 values).
    fn y(&self, k: usize, v: &[f64]) -> [f64; 2] {
        [crate::math::dot(self.rows.row(2 * k), v), crate::math::dot(self.rows.row(2 * k + 1), v)]
    }

    /// `sum_b psi_b(v)` for the barrier weight `kappa`.
    pub fn value(&self, kappa: f64, v: &[f64]) -> f64 {
        (0..self.a.len())
            .map(|k| {
                let y = self.y(k, v);
                let c = kappa * self.a[k];
                let w = (1.0 + c * c * (y[0] * y[0] + y[1] * y[1])).sqrt();
                w - w.ln_1p()
            })
            .sum()
    }

    /// `sum_b psi_b(v + t dv) - psi_b(v)`, without cancellation (`w1 - w0` from `r1^2 - r0^2`).
    pub fn change(&self, kappa: f64, v: &[f64], dv: &[f64], t: f64) -> f64 {
        (0..self.a.len())
            .map(|k| {
                let (y, d) = (self.y(k, v), self.y(k, dv));
                let c2 = (kappa * self.a[k]).powi(2);
                let r0 = y[0] * y[0] + y[1] * y[1];
                let dr = 2.0 * t * (y[0] * d[0] + y[1] * d[1]) + t * t * (d[0] * d[0] + d[1] * d[1]);
                let w0 = (1.0 + c2 * r0).sqrt();
                let w1 = (1.0 + c2 * (r0 + dr)).sqrt();
                let dw = c2 * dr / (w0 + w1);
                dw - (dw / (1.0 + w0)).ln_1p()
            })
            .sum()
    }

    /// Adds the gradient of `sum_b psi_b` at `v` to `grad` and its Hessian to `hess` (`n x n`,
    /// row-major, both triangles).
    pub fn add_derivatives(&self, kappa: f64, v: &[f64], grad: &mut [f64], hess: &mut [f64]) {
        let n = self.rows.cols;
        let mut jy = vec![0.0; n];
        let mut cols = Vec::with_capacity(n);
        for k in 0..self.a.len() {
            let y = self.y(k, v);
            let c2 = (kappa * self.a[k]).powi(2);
            let w = (1.0 + c2 * (y[0] * y[0] + y[1] * y[1])).sqrt();
            let g = c2 / (1.0 + w);
            let curve = c2 * c2 / (w * (1.0 + w) * (1.0 + w));
            let (j0, j1) = (self.rows.row(2 * k), self.rows.row(2 * k + 1));
            // Only the coordinates that move the point (its body's chain) have entries.
            cols.clear();
            cols.extend((0..n).filter(|&i| j0[i] != 0.0 || j1[i] != 0.0));
            for &i in &cols {
                jy[i] = j0[i] * y[0] + j1[i] * y[1];
                grad[i] += g * jy[i];
            }
            for &i in &cols {
                for &j in &cols {
                    hess[i * n + j] += g * (j0[i] * j0[j] + j1[i] * j1[j]) - curve * jy[i] * jy[j];
                }
            }
        }
    }
}

/// Per supported body: its name, its number of support points and the largest friction force
/// the table gives it, `mu m g` (N).
pub fn support_summary(model: &Model) -> Vec<(String, usize, f64)> {
    let Some(s) = &model.support else { return Vec::new() };
    let mut out: Vec<(String, usize, f64)> = Vec::new();
    for p in &s.points {
        let b = &model.bodies[p.body];
        match out.last_mut() {
            Some(last) if last.0 == b.name => last.1 += 1,
            _ => out.push((b.name.clone(), 1, s.mu * b.mass * s.gravity)),
        }
    }
    out
}

/// Writes `J_k` of every support point at `frames` into `rows` (2 rows of `n_v` values each,
/// row-major) and `a_k = h mu m_b g share_k` into `a`; nothing without support friction.
pub fn build<T: Real>(model: &Model, frames: &Frames<T>, h: f64, rows: &mut Vec<T>, a: &mut Vec<f64>) {
    rows.clear();
    a.clear();
    let (Some(s), Some((e1, e2))) = (&model.support, model.plane.axes()) else { return };
    let n = model.n_v;
    let mut cols = vec![V3::<T>::zero(); n];
    for p in &s.points {
        cols.iter_mut().for_each(|c| *c = V3::zero());
        let local = V3::cst(p.local);
        let world = match p.geometry {
            Some(g) => model.geometry_pose(frames, g).apply(&local),
            None => frames.body[p.body].apply(&local),
        };
        model.add_point_jacobian(frames, Some(p.body), &world, 1.0, &mut cols);
        for e in [e1, e2] {
            let e = V3::cst(e);
            rows.extend(cols.iter().map(|c| c.dot(&e)));
        }
        a.push(h * s.mu * model.bodies[p.body].mass * s.gravity * p.share);
    }
}

/// Adds the gradient of `sum_b psi_b` at `v` to `grad`, with rows `rows` of any scalar (dual
/// numbers for `A`).
pub fn add_gradient<T: Real>(rows: &[T], a: &[f64], kappa: f64, v: &[f64], grad: &mut [T]) {
    let n = v.len();
    for (k, ak) in a.iter().enumerate() {
        let (j0, j1) = (&rows[2 * k * n..(2 * k + 1) * n], &rows[(2 * k + 1) * n..(2 * k + 2) * n]);
        let (mut y0, mut y1) = (T::zero(), T::zero());
        for i in 0..n {
            y0 += j0[i] * v[i];
            y1 += j1[i] * v[i];
        }
        let c2 = (kappa * ak).powi(2);
        let w = (T::one() + (y0 * y0 + y1 * y1) * c2).sqrt();
        let g = T::cst(c2) / (T::one() + w);
        for i in 0..n {
            grad[i] += g * (j0[i] * y0 + j1[i] * y1);
        }
    }
}
