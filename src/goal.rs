//! The goal-distance cost `d(x_g, x) = e' W e` on the object pose, `e = x_g (-) x` the object
//! error in the tangent space ([`ObjectLayout::error`]: `x_g - x` per scalar coordinate, a
//! rotation vector per quaternion block), `W` diagonal from the task's `query.goal_weights`.
//! Planar angles are compared without wrapping, as in the report; a quaternion's error is the
//! rotation angle in `[0, pi]` (`Q` and `-Q` are the same orientation).

use crate::model::ObjectLayout;

/// A goal pose with its weights.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalCost {
    /// Goal object pose `x_g` (`n_u_obj` values, `q` coordinates).
    pub goal: Vec<f64>,
    /// Diagonal of `W` (`n_v_obj` values, one per object tangent coordinate), each >= 0.
    pub weights: Vec<f64>,
    /// The object coordinates' layout (which are quaternion blocks).
    pub layout: ObjectLayout,
}

impl GoalCost {
    /// A goal with weights for objects laid out as `layout` (`goal`: `layout.n_q` values,
    /// `weights`: `layout.n_v`).
    pub fn new(layout: ObjectLayout, goal: Vec<f64>, weights: Vec<f64>) -> Self {
        assert_eq!(goal.len(), layout.n_q);
        assert_eq!(weights.len(), layout.n_v);
        GoalCost { goal, weights, layout }
    }

    /// A goal on `n` scalar object coordinates (a planar object: `x, y, theta`).
    pub fn scalar(goal: Vec<f64>, weights: Vec<f64>) -> Self {
        GoalCost::new(ObjectLayout::scalar(goal.len()), goal, weights)
    }

    /// The same weights and layout towards another goal pose.
    pub fn towards(&self, goal: &[f64]) -> Self {
        GoalCost::new(self.layout.clone(), goal.to_vec(), self.weights.clone())
    }

    /// `d(x_g, x)`; `x` may be the full state (only the first `goal.len()` entries are read).
    #[inline]
    pub fn cost(&self, x: &[f64]) -> f64 {
        self.layout.distance(&self.goal, x, &self.weights)
    }

    /// The object error `x_g (-) x` (`weights.len()` values into `out`).
    #[inline]
    pub fn error(&self, x: &[f64], out: &mut [f64]) {
        self.layout.error(&self.goal, x, out)
    }

    /// `d d / d x` in `q` coordinates into `out` (length `goal.len()`): `-2 W (x_g - x)` for
    /// scalar coordinates, the exact derivative with respect to the quaternion entries for a
    /// ball block.
    #[inline]
    pub fn gradient(&self, x: &[f64], out: &mut [f64]) {
        self.layout.distance_gradient(&self.goal, x, &self.weights, out)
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
