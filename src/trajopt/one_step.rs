//! Linearization at the nominal command and evaluation of one capped command.

use super::capped::capped_command;
use super::settings::TrajoptSettings;
use crate::dynamics::{Gradients, Mode, Simulator, StepOutput, StepRequest, StepStatus};
use crate::goal::{GoalCost, n_best_mean};
use crate::math::DenseMat;

/// The smoothed dynamics linearized at `u = q_a` (relative command `u_r = 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization {
    /// Next full state under the nominal command, `f_smoothed(q, q_a)`.
    pub c: Vec<f64>,
    /// `B = dq+/du` (`n_q x n_a`).
    pub b: DenseMat,
    /// Status of the smoothed step.
    pub status: StepStatus,
}

impl Linearization {
    /// The object rows of `B` (`n_obj x n_a`).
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
        (Some(b), true) => Linearization { c: out.q_next.clone(), b: b.clone(), status },
        _ => Linearization { c: q.to_vec(), b: DenseMat::zeros(m.n_q, m.n_a), status },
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
        &lin.b_object(no),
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
        match sim.step_into(
            q,
            &u,
            &StepRequest { mode, gradients: Gradients::None, contacts: false },
            &mut out,
        ) {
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

/// The n-best metric of a set of evaluated configurations: `(smoothed, exact)` means of the `n`
/// lowest costs.
pub fn metric(evals: &[OneStep], n: usize) -> (f64, f64) {
    let s: Vec<f64> = evals.iter().map(|e| e.cost_smoothed).collect();
    let e: Vec<f64> = evals.iter().map(|e| e.cost_exact).collect();
    (n_best_mean(&s, n), n_best_mean(&e, n))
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
