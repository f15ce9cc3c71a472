//! Settings of the global planner (the task file's `[planner]` section).

use crate::model::named_enum;
use crate::model::{FieldError, check_nonnegative, check_positive};
use serde::{Deserialize, Serialize};

named_enum! {
    /// How the planner chooses new robot configurations when it regrasps.
    pub enum RegraspMode ("planner regrasp mode") {
        /// The goal-conditioned contact sampler towards the subgoal (this project's contribution),
        /// the candidate chosen by the capped-command cost.
        Goal = "goal",
        /// Any admissible configuration in contact (the baseline of Pang et al.).
        Random = "random",
        /// Never regrasp.
        None = "none",
    }
}

named_enum! {
    /// Which dynamics the extend step rolls out.
    pub enum RolloutMode ("planner rollout mode") {
        /// The exact step (as in Pang et al.).
        Exact = "exact",
        /// The smoothed step with the trajopt kappa.
        Smoothed = "smoothed",
    }
}

named_enum! {
    /// The distance under which the planner picks the node to extend (Pang et al.'s "global
    /// metric" ablation).
    pub enum NearestMetric ("planner nearest metric") {
        /// The reachability metric `(x - c_u)' Sigma_u^-1 (x - c_u)` of each node (DESIGN.md
        /// section 3).
        Reachability = "reachability",
        /// The weighted object-pose distance `e' W e` from each node's object pose (`e = x (-)
        /// q_u`, `W = diag(query.goal_weights)`): the configuration-space baseline.
        Euclidean = "euclidean",
    }
}

/// `[planner]`: the RRT's parameters (DESIGN.md section 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSettings {
    /// Probability of taking the goal as the subgoal, in [0, 1].
    pub p_goal: f64,
    /// Probability of a regrasp instead of an extension, in [0, 1].
    pub p_regrasp: f64,
    /// Goal tolerance on the weighted distance `sqrt((x - x_g)' W (x - x_g))` (m, rad), > 0.
    pub tolerance: f64,
    /// Regularization `eps` of `Sigma_u = B_u B_u' + eps I` in the reachability metric, > 0.
    pub eps: f64,
    /// Node limit, >= 1.
    pub max_nodes: usize,
    /// Iteration limit, >= 1.
    pub max_iterations: usize,
    /// Wall-time limit (s), > 0; omitted: none.
    pub time_limit: Option<f64>,
    /// Regrasp strategy: `goal`, `random` or `none`.
    pub regrasp: RegraspMode,
    /// Dynamics of the extend rollout: `exact` or `smoothed`.
    pub rollout: RolloutMode,
    /// Nearest-node distance: `reachability` (default) or `euclidean` (the weighted object-pose
    /// distance, Pang et al.'s global-metric ablation).
    pub metric: NearestMetric,
    /// Samples of the goal-conditioned regrasp sampler, >= 1.
    pub regrasp_samples: usize,
    /// Descent iterations of the goal-conditioned regrasp sampler, >= 0.
    pub regrasp_iterations: usize,
    /// A random regrasp is in contact when its smallest signed distance is at most this (m), > 0.
    pub contact_distance: f64,
    /// Steps of a goal-directed extension: it keeps extending the new node towards the goal while
    /// the distance shrinks, up to this many steps (1: a single step), >= 1.
    pub connect_steps: usize,
    /// Weights of the planner's one-step objective — the least-squares command of extensions and
    /// the cost goal-conditioned regrasps descend on and are chosen by (diagonal, one per object
    /// tangent coordinate, each >= 0); omitted: the goal weights. Weighting the position above the angle
    /// keeps the planar hand's unsupported ball in place while the fingers turn it.
    pub extend_weights: Option<Vec<f64>>,
    /// Scales of the capped command tried by an extension; the rollout closest to the subgoal is
    /// kept (`[1.0]`: the plain capped command), each in (0, 1].
    pub command_scales: Vec<f64>,
    /// Regrasps towards the goal at a node whose goal-directed extension has already been tried,
    /// before the planner moves on to the nearest untried node, >= 0.
    pub goal_regrasps: usize,
    /// Extensions whose capped command is below this in every coordinate (m or rad) are skipped
    /// as no progress, >= 0.
    pub min_command: f64,
    /// Largest distance (m), > 0, the origin of each object body (its translational coordinates:
    /// `x, y, z` of a free body) may move from its start position; a state beyond it is invalid
    /// and not added. When set, the object bounds are only the box subgoals are drawn from (a
    /// state may leave it, at any orientation); omitted: a state is valid while its object's
    /// scalar coordinates stay within the object bounds (orientations of quaternion blocks are
    /// never bounded).
    pub max_object_travel: Option<f64>,
    /// Penetration the start may have (m), >= 0: pairs of the start configuration may
    /// overlap by up to this much (the steps resolve it: their phase 1 finds a separating
    /// velocity); 0 rejects any penetration.
    pub start_penetration: f64,
    /// Add a regrasp only when a transition motion reaches it from the parent state (lift off,
    /// collision-free move, close, with the refinement's stall-regrasp settings; a regrasp
    /// without one counts as a `transition` failure). Off: regrasps are not checked, and the
    /// export keeps the ones it finds no motion for as teleports.
    pub check_transitions: bool,
    /// Sub-steps of each extension's rollout, >= 1: the command is reached over this many exact
    /// steps of `h`, sub-step `k` commanding `q_a + k / n (u - q_a)` ([`crate::dynamics::rollout`],
    /// the report's incremental rollout). 1 is Pang et al.'s one exact step; 10 predicts the
    /// second-order plant's step from rest 5-16 times better on the Allegro hand, but whole
    /// segments no better, and costs reach (docs/execution.md). The exported trajectory records
    /// it (`increments`) and replays each step the same way.
    pub increments: usize,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        PlannerSettings {
            p_goal: 0.1,
            p_regrasp: 0.2,
            tolerance: 0.1,
            eps: 1e-2,
            max_nodes: 2000,
            max_iterations: 20000,
            time_limit: None,
            regrasp: RegraspMode::Goal,
            rollout: RolloutMode::Exact,
            metric: NearestMetric::Reachability,
            regrasp_samples: 4,
            regrasp_iterations: 15,
            contact_distance: 0.02,
            min_command: 1e-6,
            connect_steps: 10,
            goal_regrasps: 10,
            command_scales: vec![1.0],
            extend_weights: None,
            max_object_travel: None,
            start_penetration: 0.0,
            check_transitions: true,
            increments: 1,
        }
    }
}

impl PlannerSettings {
    /// Checks every field's range, with `n_obj` object tangent coordinates (`n_v_obj`).
    pub fn validate_for(&self, n_obj: usize) -> Result<(), FieldError> {
        self.validate()?;
        if let Some(w) = &self.extend_weights {
            crate::model::check_vec("planner.extend_weights", w, n_obj)?;
            if w.iter().any(|x| *x < 0.0) || w.iter().all(|x| *x == 0.0) {
                return Err(FieldError::new(
                    "planner.extend_weights",
                    w,
                    "weights must be >= 0, not all zero",
                ));
            }
        }
        Ok(())
    }

    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), FieldError> {
        for (f, p) in [("p_goal", self.p_goal), ("p_regrasp", self.p_regrasp)] {
            if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                return Err(FieldError::new(format!("planner.{f}"), p, "must be in [0, 1]"));
            }
        }
        check_positive("planner.tolerance", self.tolerance)?;
        check_positive("planner.eps", self.eps)?;
        check_positive("planner.contact_distance", self.contact_distance)?;
        check_nonnegative("planner.min_command", self.min_command)?;
        check_nonnegative("planner.start_penetration", self.start_penetration)?;
        if self.increments == 0 {
            return Err(FieldError::new("planner.increments", self.increments, "must be >= 1"));
        }
        if self.command_scales.is_empty()
            || self.command_scales.iter().any(|c| !(c.is_finite() && *c > 0.0 && *c <= 1.0))
        {
            return Err(FieldError::new(
                "planner.command_scales",
                &self.command_scales,
                "one or more scales, each in (0, 1]",
            ));
        }
        if let Some(t) = self.time_limit {
            check_positive("planner.time_limit", t)?;
        }
        if let Some(t) = self.max_object_travel {
            check_positive("planner.max_object_travel", t)?;
        }
        for (f, v) in [
            ("max_nodes", self.max_nodes),
            ("max_iterations", self.max_iterations),
            ("regrasp_samples", self.regrasp_samples),
            ("connect_steps", self.connect_steps),
        ] {
            if v == 0 {
                return Err(FieldError::new(format!("planner.{f}"), v, "must be >= 1"));
            }
        }
        Ok(())
    }
}
