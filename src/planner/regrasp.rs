//! Regrasps: a new robot configuration for the same object pose.

use super::settings::{PlannerSettings, RegraspMode};
use crate::dynamics::DynamicsSettings;
use crate::goal::GoalCost;
use crate::model::Model;
use crate::sampler::{self, Admissible, SamplerProblem, SamplerSettings};
use crate::trajopt::{TrajoptSettings, evaluate_all};
use rand::{Rng, RngExt};

/// Everything a regrasp needs.
pub struct Regrasper<'a> {
    /// The system.
    pub model: &'a Model,
    /// Dynamics settings.
    pub dynamics: &'a DynamicsSettings,
    /// The one-step optimization that scores candidates.
    pub trajopt: &'a TrajoptSettings,
    /// The sampler settings for goal-conditioned regrasps (budget from the planner settings).
    pub sampler: SamplerSettings,
    /// Planner settings.
    pub settings: &'a PlannerSettings,
    /// The objective candidates descend on and are chosen by: its weights and object layout
    /// (its goal is replaced by each subgoal).
    pub objective: GoalCost,
    admissible: Admissible<'a>,
}

impl<'a> Regrasper<'a> {
    /// A regrasper; the sampler runs `regrasp_samples` samples for `regrasp_iterations`
    /// iterations, otherwise with the task's sampler settings.
    pub fn new(
        model: &'a Model,
        dynamics: &'a DynamicsSettings,
        trajopt: &'a TrajoptSettings,
        sampler: &SamplerSettings,
        settings: &'a PlannerSettings,
        objective: GoalCost,
    ) -> Self {
        let sampler = SamplerSettings {
            samples: settings.regrasp_samples,
            iterations: settings.regrasp_iterations,
            best: 1,
            initial_contact_distance: Some(settings.contact_distance),
            ..sampler.clone()
        };
        let admissible = Admissible::new(model, model.robot_limits(), sampler.margin);
        Regrasper { model, dynamics, trajopt, sampler, settings, objective, admissible }
    }

    /// A new robot configuration for the object at `x`, towards `subgoal` (both object poses in
    /// `q` coordinates, quaternions normalized); `None` when none was found. Draws its seed from
    /// `rng`.
    pub fn regrasp<R: Rng>(&mut self, x: &[f64], subgoal: &[f64], rng: &mut R) -> Option<Vec<f64>> {
        let goal = self.objective.towards(subgoal);
        self.regrasp_towards(x, &goal, rng)
    }

    /// A new robot configuration for the object at `x` towards the goal cost `goal` (a pose or
    /// goal points); [`Regrasper::regrasp`] otherwise.
    pub fn regrasp_towards<R: Rng>(&mut self, x: &[f64], goal: &GoalCost, rng: &mut R) -> Option<Vec<f64>> {
        match self.settings.regrasp {
            RegraspMode::None => None,
            RegraspMode::Random => {
                self.admissible.bounds = self.sampler.bounds(self.model, x);
                self.admissible.sample_with(
                    x,
                    rng,
                    self.sampler.max_attempts,
                    Some(self.settings.contact_distance),
                    self.sampler.repair,
                )
            }
            RegraspMode::Goal => {
                let p = SamplerProblem {
                    model: self.model,
                    dynamics: self.dynamics,
                    x,
                    goal,
                    settings: &self.sampler,
                    trajopt: self.trajopt,
                };
                let seed: u64 = rng.random();
                let run = sampler::run(&p, seed, false, None).ok()?;
                let qs: Vec<Vec<f64>> =
                    run.samples.iter().map(|s| x.iter().chain(&s.final_q).copied().collect()).collect();
                let evals = evaluate_all(self.model, self.dynamics, goal, self.trajopt, &qs);
                let best = (0..qs.len())
                    .filter(|&i| evals[i].cost_smoothed.is_finite())
                    .min_by(|&a, &b| evals[a].cost_smoothed.total_cmp(&evals[b].cost_smoothed))?;
                Some(run.samples[best].final_q.clone())
            }
        }
    }
}
