//! Goals on points: points fixed on object bodies with target world positions and weights
//! (what a rope needs: its shape, not its joint angles). The goal cost is
//! `d(x) = sum_i w_i |p_i(x) - t_i|^2`, `p_i(x)` the world position of point `i` at the object
//! configuration `x`; its gradient and the residual Jacobian are exact, through the kinematics
//! (dual numbers for the gradient in `q` coordinates, the point Jacobian in the tangent space).

use crate::math::{Dual, LANES, Real, V3};
use crate::model::{Frames, Model};
use std::sync::Arc;

/// A point on an object body and where it should be.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalPoint {
    /// The object body the point is fixed on (index into `Model::bodies`).
    pub body: usize,
    /// The point in the body frame (m).
    pub point: [f64; 3],
    /// Its target world position (m).
    pub target: [f64; 3],
    /// Weight `w_i` of its squared distance (dimensionless, finite, >= 0).
    pub weight: f64,
}

impl GoalPoint {
    /// The point's world position at `frames` (the model's frames at some `q`).
    pub fn position<T: Real>(&self, frames: &Frames<T>) -> V3<T> {
        frames.body[self.body].apply(&V3::cst(self.point))
    }
}

/// Point goals with the model whose kinematics place the points (two are equal when their
/// points are: they are made for one model).
#[derive(Clone)]
pub struct PointGoal {
    model: Arc<Model>,
    points: Vec<GoalPoint>,
    /// `w_i` three times per point (the weights of the residual rows).
    row_weights: Vec<f64>,
}

impl std::fmt::Debug for PointGoal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PointGoal").field("points", &self.points).finish()
    }
}

impl PartialEq for PointGoal {
    fn eq(&self, other: &Self) -> bool {
        self.points == other.points
    }
}

/// Why a list of goal points does not fit a model.
#[derive(Clone, Debug, PartialEq)]
pub enum PointGoalError {
    /// No points.
    Empty,
    /// Point `i`'s body is not an object body, or an object joint does not move it alone (it
    /// hangs from a robot).
    NotObject(usize),
    /// Point `i` has a non-finite number or a negative weight.
    Invalid(usize),
    /// Every weight is zero.
    ZeroWeights,
}

impl PointGoal {
    /// Goal points on `model`'s object bodies. Each body must move with object coordinates
    /// only; numbers finite, weights >= 0 and not all zero.
    pub fn new(model: Arc<Model>, points: Vec<GoalPoint>) -> Result<PointGoal, PointGoalError> {
        if points.is_empty() {
            return Err(PointGoalError::Empty);
        }
        for (i, p) in points.iter().enumerate() {
            let object = model.bodies.get(p.body).is_some_and(|b| b.role == crate::model::Role::Object)
                && model.chain(p.body).iter().all(|&j| model.joints[j].q_index < model.n_u_obj);
            if !object {
                return Err(PointGoalError::NotObject(i));
            }
            let finite = p.point.iter().chain(&p.target).all(|x| x.is_finite()) && p.weight.is_finite();
            if !finite || p.weight < 0.0 {
                return Err(PointGoalError::Invalid(i));
            }
        }
        if points.iter().all(|p| p.weight == 0.0) {
            return Err(PointGoalError::ZeroWeights);
        }
        let row_weights = points.iter().flat_map(|p| [p.weight; 3]).collect();
        Ok(PointGoal { model, points, row_weights })
    }

    /// The points.
    pub fn points(&self) -> &[GoalPoint] {
        &self.points
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Number of residual rows: 3 per point.
    pub fn residual_len(&self) -> usize {
        3 * self.points.len()
    }

    /// The weight of each residual row.
    pub fn row_weights(&self) -> &[f64] {
        &self.row_weights
    }

    /// The world frames at object configuration `x` (its first `n_u_obj` entries; the robot
    /// coordinates, which move no object body, at zero).
    fn frames<T: Real>(&self, x: &[T]) -> Frames<T> {
        let m = &self.model;
        let mut q = vec![T::zero(); m.n_q];
        q[..m.n_u_obj].copy_from_slice(&x[..m.n_u_obj]);
        let mut f = Frames {
            body: Vec::new(),
            joint_axis: Vec::new(),
            joint_origin: Vec::new(),
            joint_frame: Vec::new(),
        };
        m.frames_into(&q, &mut f);
        f
    }

    /// World position of every point at `x` (one 3-vector each).
    pub fn positions(&self, x: &[f64]) -> Vec<[f64; 3]> {
        let f = self.frames(x);
        self.points.iter().map(|p| p.position(&f).re()).collect()
    }

    /// `d(x) = sum_i w_i |p_i(x) - t_i|^2`.
    pub fn cost(&self, x: &[f64]) -> f64 {
        let f = self.frames(x);
        self.points
            .iter()
            .map(|p| {
                let d = p.position(&f).re();
                p.weight * (0..3).map(|k| (d[k] - p.target[k]).powi(2)).sum::<f64>()
            })
            .sum()
    }

    /// The residual `t_i - p_i(x)` (3 rows per point) into `out`.
    pub fn residual(&self, x: &[f64], out: &mut [f64]) {
        let f = self.frames(x);
        for (i, p) in self.points.iter().enumerate() {
            let w = p.position(&f).re();
            for k in 0..3 {
                out[3 * i + k] = p.target[k] - w[k];
            }
        }
    }

    /// `d d / d x` in `q` coordinates (`n_u_obj` values into `out`), exact: forward-mode dual
    /// numbers through the kinematics, [`LANES`] coordinates per pass.
    pub fn gradient(&self, x: &[f64], out: &mut [f64]) {
        let n = self.model.n_u_obj;
        for first in (0..n).step_by(LANES) {
            let xd: Vec<Dual<LANES>> = (0..n)
                .map(|j| {
                    if j >= first && j < first + LANES { Dual::var(x[j], j - first) } else { Dual::cst(x[j]) }
                })
                .collect();
            let f = self.frames(&xd);
            let mut g = [0.0; LANES];
            for p in &self.points {
                let w = p.position(&f);
                for k in 0..3 {
                    let e = w.get(k) - p.target[k];
                    for (l, gl) in g.iter_mut().enumerate() {
                        *gl += 2.0 * p.weight * e.v * e.d[l];
                    }
                }
            }
            for (l, gl) in g.iter().enumerate().take(n - first) {
                out[first + l] = *gl;
            }
        }
    }

    /// `J = d p / d v` (`3 n_points x n_v_obj`, row-major): the points' world velocities per
    /// object tangent coordinate (the rows of the residual's Jacobian with the sign flipped).
    pub fn point_jacobian(&self, x: &[f64]) -> crate::math::DenseMat {
        let m = &self.model;
        let f = self.frames(x);
        let mut j = crate::math::DenseMat::zeros(self.residual_len(), m.n_v_obj);
        let mut cols = vec![V3::<f64>::zero(); m.n_v];
        for (i, p) in self.points.iter().enumerate() {
            cols.iter_mut().for_each(|c| *c = V3::zero());
            m.add_point_jacobian(&f, Some(p.body), &p.position(&f), 1.0, &mut cols);
            for (v, c) in cols[..m.n_v_obj].iter().enumerate() {
                for k in 0..3 {
                    *j.at_mut(3 * i + k, v) = c.get(k);
                }
            }
        }
        j
    }
}

impl PointGoal {
    /// A configuration that meets the points, for what needs a pose (plots, nearest-node
    /// queries): Levenberg-Marquardt on the weighted residual from `x0` (`n_u_obj` values) over
    /// the object tangent coordinates, each step a retraction ([`crate::model::ObjectLayout::retract`]) with
    /// the scalar coordinates kept within `bounds` (per tangent coordinate; quaternion blocks
    /// unbounded). The damping makes the steps small where the points leave the pose free (a
    /// rope's shape between its goal points), so the pose stays near `x0` there. Deterministic;
    /// a local minimum when the points cannot all be met.
    pub fn solve_pose(
        &self,
        layout: &crate::model::ObjectLayout,
        x0: &[f64],
        bounds: &[[f64; 2]],
    ) -> Vec<f64> {
        let n = layout.n_v;
        let mut x = x0[..layout.n_q].to_vec();
        let mut cost = self.cost(&x);
        let mut mu = 1e-3;
        let mut r = vec![0.0; self.residual_len()];
        for _ in 0..200 {
            if cost <= 1e-24 || mu > 1e8 {
                break;
            }
            self.residual(&x, &mut r);
            let j = self.point_jacobian(&x);
            // H = J'WJ + mu I, g = J'W r: the step delta with r(x (+) delta) ~ r - J delta.
            let mut h = vec![0.0; n * n];
            let mut g = vec![0.0; n];
            for row in 0..j.rows {
                let w = self.row_weights[row];
                for a in 0..n {
                    let ja = w * j.at(row, a);
                    g[a] += ja * r[row];
                    for b in 0..n {
                        h[a * n + b] += ja * j.at(row, b);
                    }
                }
            }
            (0..n).for_each(|a| h[a * n + a] += mu);
            if !crate::math::cholesky_in_place(&mut h, n) {
                mu *= 10.0;
                continue;
            }
            crate::math::cholesky_solve_in_place(&h, n, &mut g);
            let mut next = vec![0.0; layout.n_q];
            layout.retract(&x, &g, &mut next);
            clamp_scalars(layout, &mut next, bounds);
            let c = self.cost(&next);
            if c < cost {
                let gain = (cost - c) / cost;
                (x, cost, mu) = (next, c, (mu / 3.0).max(1e-12));
                if gain < 1e-12 {
                    break;
                }
            } else {
                mu *= 10.0;
            }
        }
        layout.normalize(&mut x);
        x
    }
}

/// Clamps the scalar coordinates of `x` into `bounds` (per tangent coordinate).
fn clamp_scalars(layout: &crate::model::ObjectLayout, x: &mut [f64], bounds: &[[f64; 2]]) {
    for b in &layout.blocks {
        if let crate::model::ObjectBlock::Scalar { q, v } = *b {
            x[q] = x[q].clamp(bounds[v][0], bounds[v][1]);
        }
    }
}
