//! A planning query: the model, settings, start, goal and subgoal box the planner uses, and the
//! checks of its inputs and settings.

use crate::dynamics::DynamicsSettings;
use crate::goal::GoalCost;
use crate::model::{FieldError, Model, check_bounds, check_vec};
use crate::sampler::SamplerSettings;
use crate::trajectory::TransitionSettings;
use crate::trajopt::TrajoptSettings;

use super::settings::PlannerSettings;

/// A planning query with everything it uses.
#[derive(Clone, Copy, Debug)]
pub struct PlanProblem<'a> {
    /// The system.
    pub model: &'a Model,
    /// Dynamics settings.
    pub dynamics: &'a DynamicsSettings,
    /// The capped one-step command (cap, kappa of the linearization).
    pub trajopt: &'a TrajoptSettings,
    /// Sampler settings of goal-conditioned regrasps.
    pub sampler: &'a SamplerSettings,
    /// Planner settings.
    pub settings: &'a PlannerSettings,
    /// Start configuration.
    pub start: &'a [f64],
    /// Goal object pose and weights (with the model's object layout).
    pub goal: &'a GoalCost,
    /// Bounds of the object sampling coordinates for subgoals, one per object tangent
    /// coordinate (roll, pitch, yaw for a quaternion block; see [`crate::task::QuerySpec`]).
    pub object_bounds: &'a [[f64; 2]],
    /// The transition motion every regrasp must have (from the parent state to the new robot
    /// configuration; a regrasp without one is not added and counts as a
    /// [`super::PlanFailure::Transition`]); `None`: regrasps are not checked.
    pub transition: Option<TransitionSettings>,
}

impl PlanProblem<'_> {
    /// Checks the inputs' lengths and every setting the planner uses (planner, sampler of the
    /// regrasps, one-step command), naming the field and value; the start's admissibility is
    /// [`super::check_start`]'s (the planner reports an inadmissible start as
    /// [`super::PlanStatus::InvalidStart`]).
    pub fn validate(&self) -> Result<(), FieldError> {
        let m = self.model;
        check_vec("start", self.start, m.n_q)?;
        let layout = m.object_layout();
        layout.check_pose("goal", &self.goal.goal)?;
        check_vec("goal_weights", &self.goal.weights, m.n_v_obj)?;
        if self.goal.layout != layout {
            return Err(FieldError::new(
                "goal",
                &self.goal.goal,
                "the goal cost's object layout is not the model's (make it with Task::goal_cost)",
            ));
        }
        check_bounds(
            "object_bounds",
            self.object_bounds,
            m.n_v_obj,
            "one per object tangent coordinate; roll, pitch, yaw for a quaternion",
        )?;
        self.settings.validate_for(m.n_v_obj)?;
        self.sampler.validate_for(m)?;
        self.trajopt.validate()?;
        if let Some(t) = &self.transition {
            t.validate()?;
        }
        Ok(())
    }
}
