//! The packing ratio of a tree (Pang et al., T-RO 2023; DESIGN.md section 3): how much of the
//! object space the tree covers, measured by its own reachability metric, with the metric's
//! regularization taken in units of the object bounds so the ratio does not depend on the task's
//! scale.

use super::node::{Node, Reachability};
use crate::model::ObjectLayout;
use nalgebra::{DMatrix, SymmetricEigen};
use rand::{Rng, RngExt};

/// Uniform object samples of the packing ratio (Pang et al.: 100).
pub const PACKING_SAMPLES: usize = 100;

/// A sample counts as covered when its packing-metric distance ([`packing_metric`]) to some node
/// is at most this (dimensionless, Pang et al.: 3): along the object directions a node's command
/// moves, the squared norm of the command that reaches the sample (rad^2 or m^2 of the actuated
/// coordinates); across them, `3 eps` squared bound widths (with the default `eps = 0.01`, a
/// sample about 0.17 of the box's width away).
pub const PACKING_RADIUS: f64 = 3.0;

/// The metric the packing ratio measures node `node` with: its reachability ellipsoid `d(x) =
/// e' Sigma^-1 e` (`e = x (-) c_u`, [`Reachability`]) with the regularization in units of the
/// object bounds, `Sigma = B_u B_u' + eps diag(w_1^2, .., w_n^2)`, `w_k` the width of bound `k`
/// (one `[lower, upper]` per object tangent coordinate; lower < upper) and `eps` the planner's
/// regularization. The planner's own metric ([`Node::reach`], `Sigma_u = B_u B_u' + eps I`) has
/// the regularization in m^2 and rad^2: on a task a few centimetres wide every sample is within
/// any radius of every node, and the ratio reads 1 whatever the tree. Scaling object coordinate
/// `k` by `s_k` (its bounds, poses and the rows of `B_u`) leaves this distance unchanged.
pub fn packing_metric(node: &Node, bounds: &[[f64; 2]], eps: f64) -> Reachability {
    let b_u = &node.b_tan;
    let n = b_u.rows;
    let b = DMatrix::from_row_slice(n, b_u.cols, &b_u.data);
    let floor: Vec<f64> = bounds.iter().map(|b| eps * (b[1] - b[0]) * (b[1] - b[0])).collect();
    let mut sigma = &b * b.transpose();
    for (k, f) in floor.iter().enumerate() {
        sigma[(k, k)] += f;
    }
    let eig = SymmetricEigen::new(sigma.clone());
    let lambda_max = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let inv = sigma
        .cholesky()
        .map(|c| c.inverse())
        .unwrap_or_else(|| DMatrix::from_fn(n, n, |r, c| if r == c { 1.0 / floor[r] } else { 0.0 }));
    let mut sigma_inv = vec![0.0; n * n];
    for r in 0..n {
        for c in 0..n {
            sigma_inv[r * n + c] = inv[(r, c)];
        }
    }
    Reachability { c_u: node.reach.c_u.clone(), sigma_inv, lambda_max }
}

/// The fraction, in [0, 1], of `samples` object poses drawn uniformly from `bounds` (one
/// `[lower, upper]` per object tangent coordinate, the planner's subgoal box: roll, pitch, yaw for
/// a quaternion block) whose [`packing_metric`] distance to some node of `nodes` is at most
/// `radius` (dimensionless; [`PACKING_RADIUS`]); `eps` is the planner's regularization
/// (`planner.eps`). Always this reachability metric of each node, whatever nearest-node metric the
/// planner used, so trees of different planner variants are measured alike. Every draw comes from
/// `rng`. `NaN` when `samples` is 0 or there are no nodes.
pub fn packing_ratio(
    nodes: &[Node],
    layout: &ObjectLayout,
    bounds: &[[f64; 2]],
    samples: usize,
    radius: f64,
    eps: f64,
    rng: &mut impl Rng,
) -> f64 {
    if samples == 0 || nodes.is_empty() {
        return f64::NAN;
    }
    let metrics: Vec<Reachability> = nodes.iter().map(|n| packing_metric(n, bounds, eps)).collect();
    let mut x = vec![0.0; layout.n_q];
    let mut covered = 0usize;
    for _ in 0..samples {
        let s: Vec<f64> = bounds.iter().map(|b| rng.random_range(b[0]..=b[1])).collect();
        layout.from_sampling(&s, &mut x);
        if metrics.iter().any(|m| m.distance(layout, &x) <= radius) {
            covered += 1;
        }
    }
    covered as f64 / samples as f64
}
