//! Linearization at the nominal command and evaluation of one capped command.

use super::capped::capped_command;
use super::settings::TrajoptSettings;
use crate::dynamics::{Gradients, Mode, Simulator, StepOutput, StepRequest, StepStatus};
use crate::goal::GoalCost;
use crate::math::DenseMat;

/// The smoothed dynamics linearized at `u = q_a` (relative command `u_r = 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization {
    /// Next full state under the nominal command, `f_smoothed(q, q_a)`.
    pub c: Vec<f64>,
    /// `B = dq+/du` (`n_q x n_a`, `q` coordinates).
    pub b: DenseMat,
    /// The object rows of `B` in the tangent space, `h dv_u/du` (`n_v_obj x n_a`: a rotation
    /// vector per quaternion block, then translations; for planar tasks the object rows of `B`).
    pub b_tan: DenseMat,
    /// Status of the smoothed step.
    pub status: StepStatus,
}

impl Linearization {
    /// The object rows of `B` in `q` coordinates (`n_obj x n_a`).
    pub fn b_object(&self, n_obj: usize) -> DenseMat {
        self.b.top_rows(n_obj)
    }
}

/// Linearizes the smoothed dynamics (weight `kappa`) at `q` with the nominal command `u = q_a`.
pub fn linearize(sim: &mut Simulator<'_>, q: &[f64], kappa: f64, out: &mut StepOutput) -> Linearization {
    let m = sim.model();
    let u = q[m.n_u_obj..].to_vec();
    let res = sim.step_into(q, &u, &StepRequest::smoothed(kappa, Gradients::B), out);
    let status = if res.is_ok() { out.status() } else { StepStatus::NumericalError };
    match (&out.b, status.is_ok()) {
        (Some(b), true) => {
            // Without quaternions the tangent rows are the q rows (the same numbers, bit for bit).
            let b_tan = if m.n_u_obj == m.n_v_obj {
                b.top_rows(m.n_u_obj)
            } else {
                sim.object_velocity_gradient(kappa)
            };
            Linearization { c: out.q_next.clone(), b: b.clone(), b_tan, status }
        }
        _ => Linearization {
            c: q.to_vec(),
            b: DenseMat::zeros(m.n_q, m.n_a),
            b_tan: DenseMat::zeros(m.n_v_obj, m.n_a),
            status,
        },
    }
}

/// The result of the one-step trajectory optimization at one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct OneStep {
    /// The capped relative command `u_r*`.
    pub u_r: Vec<f64>,
    /// Goal cost after `u = q_a + u_r*` on the smoothed dynamics (the report's metric).
    pub cost_smoothed: f64,
    /// Goal cost after the same command on the exact dynamics.
    pub cost_exact: f64,
    /// The first failure among linearization, QP and the two steps, or `Solved`.
    pub status: StepStatus,
}

/// Linearizes at `q`, solves for the capped command towards `goal`, and evaluates it on both
/// dynamics. Failed evaluations give an infinite cost and a failure status.
pub fn evaluate(sim: &mut Simulator<'_>, q: &[f64], goal: &GoalCost, settings: &TrajoptSettings) -> OneStep {
    let m = sim.model();
    let (no, na) = (m.n_u_obj, m.n_a);
    let mut out = StepOutput::default();
    let lin = linearize(sim, q, settings.kappa, &mut out);
    let failed = |status| OneStep {
        u_r: vec![0.0; na],
        cost_smoothed: f64::INFINITY,
        cost_exact: f64::INFINITY,
        status,
    };
    if !lin.status.is_ok() {
        return failed(lin.status);
    }
    let limits = m.robot_limits();
    let cmd = capped_command(
        goal,
        &lin.c[..no],
        &lin.b_tan,
        &q[no..],
        &limits,
        settings.u_max,
        settings.regularization,
    );
    if !cmd.status.is_ok() {
        return failed(cmd.status);
    }
    let u: Vec<f64> = q[no..].iter().zip(&cmd.u_r).map(|(a, b)| a + b).collect();
    let mut cost = |mode: Mode| -> (f64, StepStatus) {
        match sim.step_into(q, &u, &StepRequest { mode, ..StepRequest::exact() }, &mut out) {
            Ok(()) if out.status().is_ok() => (goal.cost(&out.q_next), out.status()),
            Ok(()) => (f64::INFINITY, out.status()),
            Err(_) => (f64::INFINITY, StepStatus::NumericalError),
        }
    };
    let (cost_smoothed, s1) = cost(Mode::Smoothed { kappa: settings.kappa });
    let (cost_exact, s2) = cost(Mode::Exact);
    let status = if !s1.is_ok() {
        s1
    } else if !s2.is_ok() {
        s2
    } else {
        StepStatus::Solved
    };
    OneStep { u_r: cmd.u_r, cost_smoothed, cost_exact, status }
}

/// The n-best metric of a set of evaluated configurations (DESIGN section 2): the `n`
/// configurations with the lowest smoothed cost after the capped command define it.
#[derive(Clone, Debug, PartialEq)]
pub struct NBest {
    /// Indices of the defining configurations, lowest smoothed cost first (ties by index). Only
    /// configurations whose smoothed evaluation succeeded count, so there are
    /// `min(n, successful evaluations)` of them.
    pub indices: Vec<usize>,
    /// The metric (the report's definition): the mean smoothed cost of `indices`; `inf` when
    /// `indices` is empty.
    pub smoothed: f64,
    /// The same configurations' mean cost after the same command on the exact dynamics; `inf`
    /// when `indices` is empty or one of them failed on the exact dynamics. Defined on the
    /// smoothed-best set, so both numbers describe the same `n` configurations.
    pub exact: f64,
}

/// The n-best metric of `evals` with `n` configurations (see [`NBest`]).
pub fn n_best(evals: &[OneStep], n: usize) -> NBest {
    let mut indices: Vec<usize> = (0..evals.len()).filter(|&i| evals[i].cost_smoothed.is_finite()).collect();
    indices.sort_by(|&a, &b| evals[a].cost_smoothed.total_cmp(&evals[b].cost_smoothed).then(a.cmp(&b)));
    indices.truncate(n);
    let mean = |f: &dyn Fn(&OneStep) -> f64| {
        if indices.is_empty() {
            return f64::INFINITY;
        }
        let s: f64 = indices.iter().map(|&i| f(&evals[i])).sum();
        if s.is_finite() { s / indices.len() as f64 } else { f64::INFINITY }
    };
    let smoothed = mean(&|e| e.cost_smoothed);
    let exact = mean(&|e| e.cost_exact);
    NBest { indices, smoothed, exact }
}

/// `(smoothed, exact)` of [`n_best`].
pub fn metric(evals: &[OneStep], n: usize) -> (f64, f64) {
    let m = n_best(evals, n);
    (m.smoothed, m.exact)
}

/// [`evaluate`] for every full configuration in `qs`, in parallel (results in input order).
pub fn evaluate_all(
    model: &crate::model::Model,
    dynamics: &crate::dynamics::DynamicsSettings,
    goal: &GoalCost,
    settings: &TrajoptSettings,
    qs: &[Vec<f64>],
) -> Vec<OneStep> {
    use rayon::prelude::*;
    qs.par_iter()
        .map_init(|| Simulator::new(model, dynamics.clone()), |sim, q| evaluate(sim, q, goal, settings))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(smoothed: f64, exact: f64) -> OneStep {
        OneStep { u_r: vec![0.0], cost_smoothed: smoothed, cost_exact: exact, status: StepStatus::Solved }
    }

    #[test]
    fn the_smoothed_best_define_both_metrics() {
        let evals =
            [eval(3.0, 1.0), eval(f64::INFINITY, 0.0), eval(1.0, 5.0), eval(2.0, 2.0), eval(1.0, 4.0)];
        let m = n_best(&evals, 3);
        // Lowest smoothed first, ties by index; the failed evaluation never counts.
        assert_eq!(m.indices, vec![2, 4, 3]);
        assert_eq!(m.smoothed, 4.0 / 3.0);
        // The exact metric is on the same three, not on the three lowest exact costs (1, 2, 4).
        assert_eq!(m.exact, 11.0 / 3.0);
        assert_eq!(metric(&evals, 3), (m.smoothed, m.exact));
        // N above the successful evaluations: all of them.
        assert_eq!(n_best(&evals, 9).indices.len(), 4);
        // A selected configuration that failed on the exact dynamics makes the exact metric inf.
        let m = n_best(&[eval(1.0, f64::INFINITY), eval(2.0, 2.0)], 2);
        assert!(m.smoothed == 1.5 && m.exact.is_infinite());
        assert!(n_best(&[], 3).smoothed.is_infinite() && n_best(&evals, 0).indices.is_empty());
    }
}
