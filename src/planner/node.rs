//! Tree nodes with their smoothed linearization and reachability metric.

use crate::math::DenseMat;
use crate::model::ObjectLayout;
use nalgebra::{DMatrix, SymmetricEigen};

/// How a node was reached from its parent.
#[derive(Clone, Debug, PartialEq)]
pub enum Edge {
    /// The root.
    Root,
    /// A command `u` rolled out from the parent.
    Command(Vec<f64>),
    /// A regrasp: same object pose, a new robot configuration (the robot moves off-contact).
    Regrasp,
}

/// The reachability ellipsoid of a node: `d(x) = e' Sigma_u^-1 e` with `e = x (-) c_u` the
/// tangent-space object error of `x` from the node's prediction `c_u` (`x - c_u` for scalar
/// coordinates) and `Sigma_u = B_u B_u' + eps I`, `B_u` the tangent-space object rows of `B`.
#[derive(Clone, Debug, PartialEq)]
pub struct Reachability {
    /// Predicted object pose under the nominal command (`n_u_obj` values, `q` coordinates).
    pub c_u: Vec<f64>,
    /// `Sigma_u^-1` (row-major, `n_v_obj x n_v_obj`).
    pub sigma_inv: Vec<f64>,
    /// Largest eigenvalue of `Sigma_u` (the KD-tree lower bound uses it).
    pub lambda_max: f64,
}

impl Reachability {
    /// From the prediction `c_u` (`q` coordinates) and the tangent-space object rows of `B`
    /// (`n_v_obj x n_a`, [`crate::trajopt::Linearization::b_tan`]).
    pub fn new(c_u: &[f64], b_u: &DenseMat, eps: f64) -> Reachability {
        let n = b_u.rows;
        let b = DMatrix::from_row_slice(n, b_u.cols, &b_u.data);
        let sigma = &b * b.transpose() + DMatrix::identity(n, n) * eps;
        let eig = SymmetricEigen::new(sigma.clone());
        let lambda_max = eig.eigenvalues.iter().copied().fold(eps, f64::max);
        let inv = sigma.cholesky().map(|c| c.inverse()).unwrap_or_else(|| DMatrix::identity(n, n) / eps);
        let mut sigma_inv = vec![0.0; n * n];
        for r in 0..n {
            for c in 0..n {
                sigma_inv[r * n + c] = inv[(r, c)];
            }
        }
        Reachability { c_u: c_u.to_vec(), sigma_inv, lambda_max }
    }

    /// The weighted object-pose distance `e' W e` from `q_u` (`e = x (-) q_u`, `W =
    /// diag(weights)`, one weight >= 0 per object tangent coordinate) in the same form: the
    /// nearest-node distance of [`crate::planner::NearestMetric::Euclidean`]. `lambda_max` is
    /// `1 / min(weights)` (infinite when a weight is 0: the index then scans every node).
    pub fn weighted(q_u: &[f64], weights: &[f64]) -> Reachability {
        let n = weights.len();
        let mut sigma_inv = vec![0.0; n * n];
        for i in 0..n {
            sigma_inv[i * n + i] = weights[i];
        }
        let w_min = weights.iter().copied().fold(f64::INFINITY, f64::min);
        let lambda_max = if w_min > 0.0 { 1.0 / w_min } else { f64::INFINITY };
        Reachability { c_u: q_u.to_vec(), sigma_inv, lambda_max }
    }

    /// The metric distance of the object pose `x` (`q` coordinates) from this node; `layout`
    /// is the object layout the node was made for.
    #[inline]
    pub fn distance(&self, layout: &ObjectLayout, x: &[f64]) -> f64 {
        if layout.balls == 0 {
            let n = self.c_u.len();
            let mut d = 0.0;
            for r in 0..n {
                let dr = x[r] - self.c_u[r];
                let mut s = 0.0;
                for c in 0..n {
                    s += self.sigma_inv[r * n + c] * (x[c] - self.c_u[c]);
                }
                d += dr * s;
            }
            return d;
        }
        let n = layout.n_v;
        let mut buf = [0.0; 16];
        let mut heap = Vec::new();
        let e: &mut [f64] = if n <= buf.len() {
            &mut buf[..n]
        } else {
            heap.resize(n, 0.0);
            &mut heap
        };
        layout.error(x, &self.c_u, e);
        let mut d = 0.0;
        for r in 0..n {
            let mut s = 0.0;
            for c in 0..n {
                s += self.sigma_inv[r * n + c] * e[c];
            }
            d += e[r] * s;
        }
        d
    }
}

/// A node of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    /// Full configuration.
    pub q: Vec<f64>,
    /// Parent index (`None` for the root).
    pub parent: Option<usize>,
    /// The edge from the parent.
    pub edge: Edge,
    /// Smoothed next state under the nominal command `u = q_a` (`c`).
    pub c: Vec<f64>,
    /// `B = dq+/du` at the nominal command (`q` coordinates).
    pub b: DenseMat,
    /// The tangent-space object rows of `B` (`n_v_obj x n_a`; what extensions and the
    /// reachability metric use).
    pub b_tan: DenseMat,
    /// The reachability metric.
    pub reach: Reachability,
    /// Iteration that added it.
    pub iteration: usize,
    /// The transition motion that reaches this regrasp node (`(q, u)` after each
    /// exact step, the last `q` the node's, [`crate::trajectory::transition`]) when the planner
    /// checks transitions (`[planner] check_transitions`); empty otherwise. It starts from the
    /// nearest ancestor that is not a regrasp (the reported path collapses a run of regrasps into
    /// its last, [`super::collapse_regrasps`]). The executable export replays it, so the node's
    /// state is where the motion leaves the object.
    pub motion: Vec<(Vec<f64>, Vec<f64>)>,
}
