//! The goal-distance cost `d(x_g, x) = (x_g - x)' W (x_g - x)` on the object pose (`W`
//! diagonal, from the task's `query.goal_weights`). Angles are compared without wrapping, as in
//! the report.

/// A goal pose with its weights.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalCost {
    /// Goal object pose `x_g`.
    pub goal: Vec<f64>,
    /// Diagonal of `W`, each >= 0.
    pub weights: Vec<f64>,
}

impl GoalCost {
    /// A goal with weights.
    pub fn new(goal: Vec<f64>, weights: Vec<f64>) -> Self {
        assert_eq!(goal.len(), weights.len());
        GoalCost { goal, weights }
    }

    /// `d(x_g, x)`; `x` may be the full state (only the first `goal.len()` entries are read).
    #[inline]
    pub fn cost(&self, x: &[f64]) -> f64 {
        self.goal.iter().zip(&self.weights).zip(x).map(|((g, w), x)| w * (g - x) * (g - x)).sum()
    }

    /// `d d / d x = -2 W (x_g - x)` into `out` (length `goal.len()`).
    #[inline]
    pub fn gradient(&self, x: &[f64], out: &mut [f64]) {
        for i in 0..self.goal.len() {
            out[i] = -2.0 * self.weights[i] * (self.goal[i] - x[i]);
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
        let g = GoalCost::new(vec![2.0, 0.0, 0.0], vec![1.0, 1.0, 0.5]);
        assert_eq!(g.cost(&[0.0, 1.0, 2.0, 99.0]), 4.0 + 1.0 + 2.0);
        let mut d = [0.0; 3];
        g.gradient(&[0.0, 1.0, 2.0], &mut d);
        assert_eq!(d, [-4.0, 2.0, 2.0]);
        assert_eq!(n_best_mean(&[5.0, f64::NAN, 1.0, 3.0], 2), 2.0);
        assert_eq!(n_best_mean(&[5.0], 3), 5.0);
        assert!(n_best_mean(&[], 3).is_infinite());
    }
}
