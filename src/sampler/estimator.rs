//! Gradient estimators of the sampler's cost with respect to the robot configuration.

use super::settings::{Aggregation, Command, SamplerSettings};
use crate::dynamics::{DynamicsSettings, Gradients, Simulator, StepOutput, StepRequest, rollout};
use crate::goal::GoalCost;
use crate::model::Model;
use crate::trajopt::{TrajoptSettings, capped_command, linearize};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// One estimate: the cost and its gradient with respect to `q_a`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Estimate {
    /// The estimator's cost at `q_a` (`inf` if it could not be evaluated).
    pub cost: f64,
    /// Gradient estimate (length `n_a`; zero when the cost could not be evaluated).
    pub grad: Vec<f64>,
    /// Dynamics evaluations that failed (they are left out of the estimate).
    pub failures: usize,
}

impl Estimate {
    /// Clears the estimate for `n` robot coordinates (zero gradient, no failures).
    pub fn reset(&mut self, n: usize) {
        self.grad.clear();
        self.grad.resize(n, 0.0);
        self.failures = 0;
    }
}

/// A gradient estimator of the sampler cost.
pub trait GradientEstimator {
    /// Estimates at the robot configuration `q_a` with the object at `x`, at `iteration` of
    /// `iterations` (for schedules), drawing from `rng`.
    fn estimate<R: Rng>(
        &mut self,
        x: &[f64],
        q_a: &[f64],
        iteration: usize,
        iterations: usize,
        rng: &mut R,
        out: &mut Estimate,
    );
}

/// First order (report eq. 16): the cost `C(q_a) = d(x_g, f(x, q_a, u))` of the smoothed step
/// and the gradient `(A_xq + B_x)' grad_x d(x_g, x')` at that command (`A_xq`, `B_x` the object
/// rows in `q` coordinates, `grad_x d` the goal cost's gradient in `q` coordinates
/// ([`GoalCost::gradient`]): `-2 W (x_g - x')` for planar objects).
///
/// - Command `nominal` (`u = q_a`): this is the exact gradient of `C` (checked against central
///   differences in `tests/sampler_gradients.rs`).
/// - Command `capped` (`u = q_a + u_r*(q_a)`, `u_r*` the capped least-squares command of the
///   linearization at `q_a`): it is the partial derivative of `d(x_g, f(x, q_a, q_a + u_r))`
///   with respect to `q_a` at fixed `u_r = u_r*`. The total derivative adds
///   `(du_r*/dq_a)' grad_u_r C`, which this leaves out. That term is zero where the cap
///   `|u_r,k| = u_max` is active in every coordinate (the cap does not depend on `q_a`, so `u_r*`
///   is locally constant): there the gradient is exact. It is not an envelope-theorem gradient
///   otherwise: the QP's joint-limit bounds `lo <= q_a + u_r <= hi` depend on `q_a`
///   (`du_r,k/dq_a,k = -1` where one is active), and for a free coordinate the QP zeroes the
///   gradient of its linearized objective, not of `C`, so the term is as large as the
///   linearization's error. Measured against central differences (pushing, kappa 100, u_max
///   0.3): relative error below 1e-6 with only the cap active, median 0.12 (up to 2.4) with a
///   free coordinate, median 1.4 (up to 6.8) with an active joint limit
///   (`capped_gradient_error_with_free_coordinates_and_joint_limits`).
pub struct Analytic<'a> {
    sim: Simulator<'a>,
    goal: &'a GoalCost,
    settings: &'a SamplerSettings,
    trajopt: TrajoptSettings,
    u: Vec<f64>,
    out: StepOutput,
    q: Vec<f64>,
    dg: Vec<f64>,
    warm: Vec<f64>,
}

impl<'a> Analytic<'a> {
    /// An estimator for `model`; `trajopt` gives the cap of the `capped` command.
    pub fn new(
        model: &'a Model,
        dynamics: &DynamicsSettings,
        goal: &'a GoalCost,
        settings: &'a SamplerSettings,
        trajopt: &TrajoptSettings,
    ) -> Self {
        Analytic {
            sim: Simulator::new(model, dynamics.clone()),
            goal,
            settings,
            trajopt: trajopt.clone(),
            u: Vec::new(),
            out: StepOutput::default(),
            q: Vec::new(),
            dg: Vec::new(),
            warm: Vec::new(),
        }
    }
}

impl GradientEstimator for Analytic<'_> {
    fn estimate<R: Rng>(
        &mut self,
        x: &[f64],
        q_a: &[f64],
        iteration: usize,
        iterations: usize,
        _rng: &mut R,
        out: &mut Estimate,
    ) {
        let m = self.sim.model();
        let (no, na) = (m.n_u_obj, m.n_a);
        out.reset(na);
        self.q.clear();
        self.q.extend_from_slice(x);
        self.q.extend_from_slice(q_a);
        let kappa = self.settings.kappa_at(iteration, iterations);
        let req = StepRequest::smoothed(kappa, Gradients::ActuatedAB);
        // Warm start from the previous solution of this sample (reset at its first iteration,
        // so results do not depend on which sample ran before on this thread).
        if iteration == 0 {
            self.warm.clear();
        }
        self.u.clear();
        self.u.extend_from_slice(q_a);
        if self.settings.command == Command::Capped {
            let lin = linearize(&mut self.sim, &self.q, kappa, &mut self.out);
            if !lin.status.is_ok() {
                out.cost = f64::INFINITY;
                out.failures = 1;
                return;
            }
            let limits = m.robot_limits();
            let c = capped_command(
                self.goal,
                &lin.c[..no],
                &lin.b_tan,
                q_a,
                &limits,
                self.trajopt.u_max,
                self.trajopt.regularization,
            );
            if c.status.is_ok() {
                for (u, d) in self.u.iter_mut().zip(&c.u_r) {
                    *u += d;
                }
            } else {
                out.failures += 1;
            }
            // The linearization step solved a different command: no warm start from it.
            self.warm.clear();
        }
        let warm = if self.warm.is_empty() { None } else { Some(self.warm.as_slice()) };
        let ok = self.sim.step_into_from(&self.q, &self.u, &req, warm, &mut self.out).is_ok()
            && self.out.status().is_ok();
        if ok && self.settings.command == Command::Nominal {
            self.warm.clear();
            self.warm.extend_from_slice(&self.out.v);
        }
        let (Some(a), Some(b), true) = (&self.out.a, &self.out.b, ok) else {
            out.cost = f64::INFINITY;
            out.failures = 1;
            return;
        };
        out.cost = self.goal.cost(&self.out.q_next);
        self.dg.resize(no, 0.0);
        self.goal.gradient(&self.out.q_next, &mut self.dg);
        for k in 0..na {
            let mut s = 0.0;
            for r in 0..no {
                s += self.dg[r] * (a.at(r, k) + b.at(r, k));
            }
            out.grad[k] = s;
        }
    }
}

/// Zeroth order (report eq. 5-8): rolls out exact dynamics from `q + v` under `q + v + w` and
/// aggregates the costs (mean, or soft minimum).
pub struct Randomized<'a> {
    sim: Simulator<'a>,
    goal: &'a GoalCost,
    settings: &'a SamplerSettings,
    out: StepOutput,
    q: Vec<f64>,
    u: Vec<f64>,
    vs: Vec<f64>,
    ds: Vec<f64>,
}

impl<'a> Randomized<'a> {
    /// An estimator for `model`.
    pub fn new(
        model: &'a Model,
        dynamics: &DynamicsSettings,
        goal: &'a GoalCost,
        settings: &'a SamplerSettings,
    ) -> Self {
        Randomized {
            sim: Simulator::new(model, dynamics.clone()),
            goal,
            settings,
            out: StepOutput::default(),
            q: Vec::new(),
            u: Vec::new(),
            vs: Vec::new(),
            ds: Vec::new(),
        }
    }

    /// The rolled-out costs `d_i` and perturbations `v_i` (row-major, `n_a` each) of one call.
    pub fn samples(&self) -> (&[f64], &[f64]) {
        (&self.ds, &self.vs)
    }
}

impl GradientEstimator for Randomized<'_> {
    fn estimate<R: Rng>(
        &mut self,
        x: &[f64],
        q_a: &[f64],
        iteration: usize,
        iterations: usize,
        rng: &mut R,
        out: &mut Estimate,
    ) {
        let m = self.sim.model();
        let (no, na) = (m.n_u_obj, m.n_a);
        let s = self.settings;
        let scale = s.sigma_scale_at(iteration, iterations);
        let (sq, su) = (s.sigma_q * scale, s.sigma_u * scale);
        out.reset(na);
        self.vs.clear();
        self.ds.clear();
        let req = StepRequest::exact();
        let mut v = vec![0.0; na];
        for _ in 0..s.pairs {
            self.q.clear();
            self.q.extend_from_slice(x);
            self.u.clear();
            for k in 0..na {
                let vk = sq * Distribution::<f64>::sample(&StandardNormal, rng);
                let wk = su * Distribution::<f64>::sample(&StandardNormal, rng);
                v[k] = vk;
                self.q.push(q_a[k] + vk);
                self.u.push(q_a[k] + vk + wk);
            }
            match rollout(&mut self.sim, &self.q, &self.u, s.increments, &req, &mut self.out) {
                Ok(r) if r.status.is_ok() => {
                    self.ds.push(self.goal.cost(&r.q[..no]));
                    self.vs.extend_from_slice(&v);
                }
                _ => out.failures += 1,
            }
        }
        let n = self.ds.len();
        if n < 2 {
            out.cost = f64::INFINITY;
            return;
        }
        let mean = self.ds.iter().sum::<f64>() / n as f64;
        let inv_var = 1.0 / (sq * sq);
        match s.aggregation {
            Aggregation::Mean => {
                out.cost = mean;
                for (d, vi) in self.ds.iter().zip(self.vs.chunks_exact(na)) {
                    for k in 0..na {
                        out.grad[k] += vi[k] * (d - mean);
                    }
                }
                for g in out.grad.iter_mut() {
                    *g *= inv_var / n as f64;
                }
            }
            Aggregation::Min => {
                let var = self.ds.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / (n - 1) as f64;
                let t = s.min_temperature * var.sqrt();
                let dmin = self.ds.iter().copied().fold(f64::INFINITY, f64::min);
                if t <= 1e-300 {
                    out.cost = dmin;
                    return;
                }
                let weights: Vec<f64> = self.ds.iter().map(|d| (-(d - dmin) / t).exp()).collect();
                let z: f64 = weights.iter().sum();
                out.cost = dmin - t * (z / n as f64).ln();
                let mut vbar = vec![0.0; na];
                for vi in self.vs.chunks_exact(na) {
                    for k in 0..na {
                        vbar[k] += vi[k] / n as f64;
                    }
                }
                for (w, vi) in weights.iter().zip(self.vs.chunks_exact(na)) {
                    for k in 0..na {
                        out.grad[k] -= t * inv_var * (w / z) * (vi[k] - vbar[k]);
                    }
                }
            }
        }
    }
}
