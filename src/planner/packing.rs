//! The packing ratio of a tree (Pang et al., T-RO 2023; DESIGN.md section 3): how much of the
//! object space the tree covers, measured by its own reachability metric.

use super::node::Node;
use crate::model::ObjectLayout;
use rand::{Rng, RngExt};

/// Uniform object samples of the packing ratio (Pang et al.: 100).
pub const PACKING_SAMPLES: usize = 100;

/// A sample counts as covered when its reachability-metric distance to some node is at most this
/// (dimensionless, Pang et al.: 3).
pub const PACKING_RADIUS: f64 = 3.0;

/// The fraction, in [0, 1], of `samples` object poses drawn uniformly from `bounds` (one
/// `[lower, upper]` per object tangent coordinate, the planner's subgoal box: roll, pitch, yaw for
/// a quaternion block) whose reachability-metric distance `d_i(x)` to some node `i` of `nodes` is
/// at most `radius`. Always the reachability metric of each node ([`Node::reach`]), whatever
/// nearest-node metric the planner used, so trees of different planner variants are measured
/// alike. Every draw comes from `rng`. `NaN` when `samples` is 0 or there are no nodes.
pub fn packing_ratio(
    nodes: &[Node],
    layout: &ObjectLayout,
    bounds: &[[f64; 2]],
    samples: usize,
    radius: f64,
    rng: &mut impl Rng,
) -> f64 {
    if samples == 0 || nodes.is_empty() {
        return f64::NAN;
    }
    let mut x = vec![0.0; layout.n_q];
    let mut covered = 0usize;
    for _ in 0..samples {
        let s: Vec<f64> = bounds.iter().map(|b| rng.random_range(b[0]..=b[1])).collect();
        layout.from_sampling(&s, &mut x);
        if nodes.iter().any(|n| n.reach.distance(layout, &x) <= radius) {
            covered += 1;
        }
    }
    covered as f64 / samples as f64
}
