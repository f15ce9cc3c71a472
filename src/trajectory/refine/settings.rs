//! Stage 0 of the refinement: its settings (`[refine]` in a task file) and what it needs from
//! the task (the goal, the limits, the planner's tolerances).

use crate::goal::GoalCost;
use crate::model::{FieldError, check_nonnegative, check_positive};
use crate::planner::PlannerSettings;
use crate::sampler::{Admissible, SamplerSettings};
use crate::trajopt::TrajoptSettings;
use serde::{Deserialize, Serialize};

/// `[refine]`: settings of the trajectory refinement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineSettings {
    /// Levenberg-Marquardt iterations per horizon tried, >= 1.
    pub iterations: usize,
    /// Weight `w` of the goal-weighted squared distance to the segment's target (per unit of
    /// that distance), > 0.
    pub goal_weight: f64,
    /// Weight `lambda` of the squared command changes (per squared m or rad), >= 0.
    pub smoothness_weight: f64,
    /// Barrier weight of the smoothed dynamics whose `A`, `B` are used (velocity units), > 0;
    /// omitted: the task's `[trajopt] kappa`.
    pub kappa: Option<f64>,
    /// Horizons tried before the segment's own, as fractions of its steps in (0, 1), shortest
    /// first (the first one kept wins); empty: only the segment's own horizon.
    pub shorten: Vec<f64>,
    /// Most consecutive original segments one refined segment may replace (optimized from the
    /// first's regrasp to the last's end, the regrasps between them dropped), >= 1.
    pub merge: usize,
    /// Weighted distance (same units as the planner's tolerance) within which an intermediate
    /// segment must end of the original segment's end pose, > 0; omitted: a hundredth of the
    /// planner's goal tolerance.
    pub segment_tolerance: Option<f64>,
    /// Goal-conditioned sampler regrasps allowed when the refined trajectory still ends farther
    /// than the planner's tolerance from the goal: the optimization goes on from its end in
    /// chunks of `stall_steps` commands, and each chunk that stalls (ends less than 5% closer)
    /// is replaced by a regrasp, reached by a transition motion, and a chunk from it; >= 0.
    pub stall_regrasps: usize,
    /// Command steps of each chunk optimized after the refined trajectory stalled, >= 1.
    pub stall_steps: usize,
    /// Distance (m) a transition keeps between the robot and the object from lift-off to
    /// closing, > 0.
    pub clearance: f64,
    /// Equal steps of a transition's closing, from its last pre-grasp waypoint to the grasp, >= 1
    /// (one long step shoves the object: [`crate::trajectory::transition`]).
    pub closing_steps: usize,
    /// Steps of `h` an object may take to come to rest after a regrasp's lift-off lets go of it,
    /// at least 0: with more than 0 a regrasp (the planner's and the stall regrasps) first
    /// releases the object and lets it settle, and the new grasp is chosen for the object at
    /// rest (an elastic rope springs back when let go); 0 refuses a regrasp whose lift-off moves
    /// the object.
    pub settle_steps: usize,
    /// Seed of the sampler's draws at stall regrasps.
    pub seed: u64,
    /// Refinement passes, >= 1: each further pass refines the previous pass's output (its
    /// merged segments can merge again, and its smoother commands start the optimization) and
    /// is kept while it has no more steps and a lower product of steps and smoothness (the
    /// smoothness of a straight motion times its steps does not change with its speed).
    pub passes: usize,
    /// Cap on the speed of the refined commands (m/s or rad/s per coordinate): each command is
    /// kept within `max_speed h` of the robot's position at its step, > 0; omitted: the
    /// planner's cap `[trajopt] u_max` per step. Pang et al. refine with a looser cap than their
    /// RRT's step (Allegro hand: 5 rad/s against 0.2 rad per 0.1 s step).
    pub max_speed: Option<f64>,
    /// Further initial guesses at the span and horizon kept: the original commands filtered
    /// this many times by the kernel `[1/4, 1/2, 1/4]` (a zig-zag the planner took need not be
    /// the local optimum's); the smoothest result kept wins. Empty: none.
    pub low_pass: Vec<usize>,
    /// Complete refinements run, >= 1: the `k`-th (from 0) without the last `k` entries of
    /// `low_pass` (at most `low_pass.len() + 1`). The one with the lower steps times
    /// smoothness is returned (a refinement is a chain of local choices, and a small change
    /// early on leads elsewhere); their optimizations shared until they differ.
    pub variants: usize,
}

impl Default for RefineSettings {
    fn default() -> Self {
        RefineSettings {
            iterations: 30,
            goal_weight: 1e6,
            smoothness_weight: 1.0,
            kappa: None,
            shorten: vec![0.4, 0.55, 0.7],
            merge: 3,
            segment_tolerance: None,
            stall_regrasps: 2,
            stall_steps: 10,
            clearance: 0.005,
            closing_steps: crate::trajectory::transition::CLOSING_STEPS,
            settle_steps: 0,
            seed: 0,
            passes: 8,
            max_speed: None,
            low_pass: vec![1, 2, 4],
            variants: 1,
        }
    }
}

impl RefineSettings {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.iterations == 0 {
            return Err(FieldError::new("refine.iterations", self.iterations, "must be >= 1"));
        }
        check_positive("refine.goal_weight", self.goal_weight)?;
        check_nonnegative("refine.smoothness_weight", self.smoothness_weight)?;
        if let Some(k) = self.kappa {
            check_positive("refine.kappa", k)?;
        }
        for &f in &self.shorten {
            if !(f > 0.0 && f < 1.0) {
                return Err(FieldError::new(
                    "refine.shorten",
                    &self.shorten,
                    "every fraction must be in (0, 1)",
                ));
            }
        }
        if let Some(t) = self.segment_tolerance {
            check_positive("refine.segment_tolerance", t)?;
        }
        if self.merge == 0 {
            return Err(FieldError::new("refine.merge", self.merge, "must be >= 1"));
        }
        if let Some(v) = self.max_speed {
            check_positive("refine.max_speed", v)?;
        }
        if self.variants == 0 {
            return Err(FieldError::new("refine.variants", self.variants, "must be >= 1"));
        }
        if self.passes == 0 {
            return Err(FieldError::new("refine.passes", self.passes, "must be >= 1"));
        }
        if self.stall_steps == 0 {
            return Err(FieldError::new("refine.stall_steps", self.stall_steps, "must be >= 1"));
        }
        check_positive("refine.clearance", self.clearance)?;
        if self.closing_steps == 0 {
            return Err(FieldError::new("refine.closing_steps", self.closing_steps, "must be >= 1"));
        }
        Ok(())
    }
}

/// What else the refinement needs from the task.
#[derive(Clone, Debug)]
pub struct RefineProblem<'a> {
    /// The final goal.
    pub goal: &'a GoalCost,
    /// Robot joint limits (`n_a` pairs).
    pub limits: Vec<[f64; 2]>,
    /// The task's sampler settings (stall regrasps; their budget from `planner`).
    pub sampler: &'a SamplerSettings,
    /// The task's one-step optimization settings: the barrier weight used when the refinement
    /// settings give none, and the scoring of stall regrasp candidates.
    pub trajopt: &'a TrajoptSettings,
    /// Cap on `|u - q_a|` per coordinate and step of the refined commands (m or rad per step of
    /// length `h`): `[refine] max_speed h`, or the planner's `[trajopt] u_max`.
    pub u_max: f64,
    /// The task's planner settings: the goal tolerance (weighted distance), the penetration
    /// allowed at a regrasp state (`start_penetration`, m), the regrasp budget and contact
    /// distance.
    pub planner: &'a PlannerSettings,
}

impl RefineProblem<'_> {
    /// Command `u` clamped to `u_max` around the robot's position `qa`, then to the joint limits:
    /// what the refinement's and the MPC's rollouts apply.
    pub fn clamp(&self, u: &[f64], qa: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(qa)
            .zip(&self.limits)
            .map(|((u, qa), l)| u.clamp(qa - self.u_max, qa + self.u_max).clamp(l[0], l[1]))
            .collect()
    }

    /// The planner's goal tolerance (weighted distance).
    pub(super) fn tolerance(&self) -> f64 {
        self.planner.tolerance
    }

    /// The penetration allowed at a regrasp state (m).
    pub(super) fn penetration(&self) -> f64 {
        self.planner.start_penetration
    }

    /// Whether the state `q` (object coordinates first, `no` of them) penetrates by no more than
    /// the planner's start tolerance (a regrasp state the planner would accept).
    pub(super) fn admissible(&self, adm: &mut Admissible<'_>, q: &[f64], no: usize) -> bool {
        adm.min_phi(&q[..no], &q[no..]) >= -self.penetration() - 1e-12
    }
}
