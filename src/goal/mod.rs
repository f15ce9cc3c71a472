//! The goal-distance cost `d(x_g, x) = e' W e` on the object pose, `e = x_g (-) x` the object
//! error in the tangent space ([`ObjectLayout::error`]: `x_g - x` per scalar coordinate, a
//! rotation vector per quaternion block), `W` diagonal from the task's `query.goal_weights`.
//! Planar angles are compared without wrapping, as in the report; a quaternion's error is the
//! rotation angle in `[0, pi]` (`Q` and `-Q` are the same orientation).
//!
//! Or, for a task with `[query] goal_points`, the cost on points ([`points`]): then `goal` is a
//! configuration that meets the points (the task's solution of them, [`PointGoal::solve_pose`]),
//! kept for what needs a pose (plots, nearest-node queries), and `weights` the coordinate
//! weights of subgoals ([`GoalCost::towards`]); the cost, its gradient and the residual are the
//! points'.
//!
//! The residual view ([`GoalCost::residual`], [`GoalCost::residual_weights`]) serves the least
//! squares solvers: `d = sum_r w_r e_r^2` either way.

pub mod points;

use crate::math::DenseMat;
use crate::model::ObjectLayout;
pub use points::{GoalPoint, PointGoal, PointGoalError};

/// A goal pose with its weights, or goal points.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalCost {
    /// Goal object pose `x_g` (`n_u_obj` values, `q` coordinates); with `points`, a pose that
    /// meets them.
    pub goal: Vec<f64>,
    /// Diagonal of `W` (`n_v_obj` values, one per object tangent coordinate), each >= 0.
    pub weights: Vec<f64>,
    /// The object coordinates' layout (which are quaternion blocks).
    pub layout: ObjectLayout,
    /// Goal points: when given, the cost is theirs.
    pub points: Option<PointGoal>,
}

impl GoalCost {
    /// A goal with weights for objects laid out as `layout` (`goal`: `layout.n_q` values,
    /// `weights`: `layout.n_v`).
    pub fn new(layout: ObjectLayout, goal: Vec<f64>, weights: Vec<f64>) -> Self {
        assert_eq!(goal.len(), layout.n_q);
        assert_eq!(weights.len(), layout.n_v);
        GoalCost { goal, weights, layout, points: None }
    }

    /// The cost of goal points `points`; `goal` a pose that meets them, `weights` the
    /// coordinate weights of subgoals.
    pub fn on_points(layout: ObjectLayout, goal: Vec<f64>, weights: Vec<f64>, points: PointGoal) -> Self {
        GoalCost { points: Some(points), ..GoalCost::new(layout, goal, weights) }
    }

    /// A goal on `n` scalar object coordinates (a planar object: `x, y, theta`).
    pub fn scalar(goal: Vec<f64>, weights: Vec<f64>) -> Self {
        GoalCost::new(ObjectLayout::scalar(goal.len()), goal, weights)
    }

    /// The same weights and layout towards another goal pose (a pose goal, also when `self`
    /// is on points: subgoals are poses).
    pub fn towards(&self, goal: &[f64]) -> Self {
        GoalCost::new(self.layout.clone(), goal.to_vec(), self.weights.clone())
    }

    /// `d(x_g, x)`; `x` may be the full state (only the first `goal.len()` entries are read).
    #[inline]
    pub fn cost(&self, x: &[f64]) -> f64 {
        match &self.points {
            Some(p) => p.cost(x),
            None => self.layout.distance(&self.goal, x, &self.weights),
        }
    }

    /// The object error `x_g (-) x` (`weights.len()` values into `out`) of the pose goal.
    #[inline]
    pub fn error(&self, x: &[f64], out: &mut [f64]) {
        self.layout.error(&self.goal, x, out)
    }

    /// Number of residual rows: `n_v_obj` for a pose goal, 3 per goal point.
    pub fn residual_len(&self) -> usize {
        self.points.as_ref().map_or(self.weights.len(), PointGoal::residual_len)
    }

    /// The residual `e` with `d = sum_r w_r e_r^2`: the error `x_g (-) x` for a pose goal,
    /// `t_i - p_i(x)` for goal points ([`GoalCost::residual_len`] values into `out`).
    pub fn residual(&self, x: &[f64], out: &mut [f64]) {
        match &self.points {
            Some(p) => p.residual(x, out),
            None => self.error(x, out),
        }
    }

    /// The weights `w_r` of the residual rows.
    pub fn residual_weights(&self) -> &[f64] {
        self.points.as_ref().map_or(&self.weights, PointGoal::row_weights)
    }

    /// `d e / d delta` to first order, with the sign flipped, applied to `b_x` (tangent rows of
    /// the object, `n_v_obj x n`): `b_x` itself for a pose goal (the error moves against the
    /// pose), `J_p(c) b_x` for goal points (`J_p` their Jacobian at `c`). With it the residual
    /// after a tangent step `b_x u` from `c` is `e(c) - B_e u` to first order.
    pub fn residual_rows(&self, c: &[f64], b_x: &DenseMat) -> Option<DenseMat> {
        let p = self.points.as_ref()?;
        let j = p.point_jacobian(c);
        let mut out = DenseMat::zeros(j.rows, b_x.cols);
        for r in 0..j.rows {
            for v in 0..j.cols {
                let a = j.at(r, v);
                if a != 0.0 {
                    for k in 0..b_x.cols {
                        *out.at_mut(r, k) += a * b_x.at(v, k);
                    }
                }
            }
        }
        Some(out)
    }

    /// The numbers that define the goal (the pose, or each point's body, point, target and
    /// weight), for memo keys.
    pub fn key_numbers(&self) -> Vec<f64> {
        let mut k = self.goal.clone();
        if let Some(p) = &self.points {
            for g in p.points() {
                k.push(g.body as f64);
                k.extend(g.point.iter().chain(&g.target));
                k.push(g.weight);
            }
        }
        k
    }

    /// `d d / d x` in `q` coordinates into `out` (length `goal.len()`): `-2 W (x_g - x)` for
    /// scalar coordinates, the exact derivative with respect to the quaternion entries for a
    /// ball block.
    #[inline]
    pub fn gradient(&self, x: &[f64], out: &mut [f64]) {
        match &self.points {
            Some(p) => p.gradient(x, out),
            None => self.layout.distance_gradient(&self.goal, x, &self.weights, out),
        }
    }

    /// The weighted distance `sqrt(d)`.
    pub fn distance(&self, x: &[f64]) -> f64 {
        self.cost(x).sqrt()
    }
}

/// Mean of the `n` lowest finite values (the report's n-best metric); `inf` when there are none.
pub fn n_best_mean(values: &[f64], n: usize) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() || n == 0 {
        return f64::INFINITY;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let k = n.min(v.len());
    v[..k].iter().sum::<f64>() / k as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cost_gradient_and_metric() {
        let g = GoalCost::scalar(vec![2.0, 0.0, 0.0], vec![1.0, 1.0, 0.5]);
        assert_eq!(g.cost(&[0.0, 1.0, 2.0, 99.0]), 4.0 + 1.0 + 2.0);
        let mut d = [0.0; 3];
        g.gradient(&[0.0, 1.0, 2.0], &mut d);
        assert_eq!(d, [-4.0, 2.0, 2.0]);
        assert_eq!(n_best_mean(&[5.0, f64::NAN, 1.0, 3.0], 2), 2.0);
        assert_eq!(n_best_mean(&[5.0], 3), 5.0);
        assert!(n_best_mean(&[], 3).is_infinite());
    }
}
