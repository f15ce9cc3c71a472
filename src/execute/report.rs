//! What an execution reports: per contact segment and in total.

use super::{ExecuteOptions, MpcStats, Reset, object_errors};
use crate::dynamics::SecondOrderOutput;
use crate::model::Model;
use crate::trajectory::Trajectory;
use serde::{Deserialize, Serialize};

/// How an execution ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExecutionStatus {
    /// Every step of the trajectory was executed.
    Completed,
    /// Stopped early (Ctrl-C or SIGTERM); the report covers the steps done.
    Interrupted,
}

/// One contact segment of an execution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentReport {
    /// The trajectory's segment index (a transition motion and the contact steps after it share
    /// one; they are reported apart).
    pub segment: usize,
    /// Its first trajectory step.
    pub start: usize,
    /// Its last commanded trajectory step (where the errors are measured).
    pub end: usize,
    /// A transition motion (the robot moving to a new grasp, the object meant to stay still)
    /// rather than a contact segment.
    pub transition: bool,
    /// Steps with a command (each `h` long).
    pub commanded_steps: usize,
    /// Regrasp steps without transition motion (the robot placed at a new grasp).
    pub teleports: usize,
    /// Object rotation error against the plan at `end` (rad).
    pub rotation_error: f64,
    /// Object position error against the plan at `end` (m).
    pub position_error: f64,
    /// Deepest penetration of any contact during the segment (m, >= 0).
    pub penetration: f64,
    /// Largest robot joint torque magnitude (N m or N).
    pub peak_torque: f64,
    /// Second-order steps in which some joint was clamped at its effort limit.
    pub saturated_substeps: usize,
    /// Second-order steps whose contact program did not solve (the state was kept or used as is).
    pub failed_substeps: usize,
}

impl SegmentReport {
    pub(super) fn new(segment: usize, start: usize) -> Self {
        SegmentReport {
            segment,
            start,
            end: start,
            transition: false,
            commanded_steps: 0,
            teleports: 0,
            rotation_error: 0.0,
            position_error: 0.0,
            penetration: 0.0,
            peak_torque: 0.0,
            saturated_substeps: 0,
            failed_substeps: 0,
        }
    }

    /// Takes one second-order step's penetration, torques and clamps into the maxima.
    pub(super) fn record(&mut self, out: &SecondOrderOutput) {
        self.penetration = self.penetration.max(out.penetration());
        self.peak_torque = out.torque.iter().fold(self.peak_torque, |m, t| m.max(t.abs()));
        if out.saturated > 0 {
            self.saturated_substeps += 1;
        }
    }
}

/// Median and 90th percentile of a set of values (nearest rank; 0 when empty).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    fn of(mut v: Vec<f64>) -> Spread {
        if v.is_empty() {
            return Spread { median: 0.0, p90: 0.0, max: 0.0 };
        }
        v.sort_by(f64::total_cmp);
        let rank = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Spread { median: rank(0.5), p90: rank(0.9), max: v[v.len() - 1] }
    }
}

/// The result of [`super::execute`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExecutionReport {
    /// Completed or interrupted.
    pub status: ExecutionStatus,
    /// The controller (`open`: the first-order hold of the plan's commands; `mpc`: of the
    /// commands of model-predictive control).
    pub controller: String,
    /// What the MPC controller did (`mpc` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mpc: Option<MpcStats>,
    /// Where segments started.
    pub reset: Reset,
    /// The second-order time step (s).
    pub dt: f64,
    /// Slow motion: each trajectory step ran over `time_scale h` seconds (1: the plan's speed).
    pub time_scale: f64,
    /// Trajectory steps executed (of the trajectory's `steps.len() - 1`).
    pub steps: usize,
    /// Per segment with at least one command: contact segments and transition motions.
    pub segments: Vec<SegmentReport>,
    /// Contact-segment-end rotation errors against the plan (rad; transition motions left out).
    pub rotation_error: Spread,
    /// Contact-segment-end position errors against the plan (m).
    pub position_error: Spread,
    /// Contact segments ending within 0.1 rad and 10 mm of the plan.
    pub segments_within: usize,
    /// Transition motions executed (segments with `transition`).
    pub transition_segments: usize,
    /// The largest object rotation error against the plan at a transition motion's end (rad):
    /// how far a regrasp motion disturbed the object.
    pub transition_rotation_error: f64,
    /// The final object pose's distance to the goal weighted by the task's goal weights (the
    /// units of the planner's tolerance).
    pub goal_distance: f64,
    /// The final object pose's rotation error against the goal (rad).
    pub goal_rotation_error: f64,
    /// The final object pose's position error against the goal (m).
    pub goal_position_error: f64,
    /// The final object pose's rotation error against the plan's final pose (rad).
    pub final_rotation_error: f64,
    /// The final object pose's position error against the plan's final pose (m).
    pub final_position_error: f64,
    /// The final simulated configuration.
    pub q_final: Vec<f64>,
    /// Deepest penetration over the run (m).
    pub penetration: f64,
    /// Largest robot joint torque magnitude (N m or N).
    pub peak_torque: f64,
    /// Second-order steps with some joint at its effort limit.
    pub saturated_substeps: usize,
    /// Second-order steps whose contact program did not solve.
    pub failed_substeps: usize,
    /// Regrasps executed as teleports.
    pub teleports: usize,
    /// Wall-clock time of the execution (s).
    pub time_s: f64,
}

pub(super) fn build(
    model: &Model,
    traj: &Trajectory,
    opts: &ExecuteOptions,
    segments: Vec<SegmentReport>,
    q: &[f64],
    status: ExecutionStatus,
    time_s: f64,
) -> ExecutionReport {
    let no = model.n_u_obj;
    let (goal_rot, goal_pos) = object_errors(model, &opts.goal, &q[..no]);
    let last = &traj.steps[traj.steps.len() - 1].q;
    let (final_rot, final_pos) = object_errors(model, &last[..no], &q[..no]);
    let steps = segments.iter().map(|s| s.end).max().unwrap_or(0);
    let contact = || segments.iter().filter(|s| !s.transition);
    ExecutionReport {
        status,
        controller: opts.controller.name().into(),
        mpc: None,
        reset: opts.reset,
        dt: opts.settings.dt,
        time_scale: opts.time_scale,
        steps,
        rotation_error: Spread::of(contact().map(|s| s.rotation_error).collect()),
        position_error: Spread::of(contact().map(|s| s.position_error).collect()),
        segments_within: contact().filter(|s| s.rotation_error <= 0.1 && s.position_error <= 0.01).count(),
        transition_segments: segments.iter().filter(|s| s.transition).count(),
        transition_rotation_error: segments
            .iter()
            .filter(|s| s.transition)
            .map(|s| s.rotation_error)
            .fold(0.0, f64::max),
        goal_distance: 0.0,
        goal_rotation_error: goal_rot,
        goal_position_error: goal_pos,
        final_rotation_error: final_rot,
        final_position_error: final_pos,
        q_final: q.to_vec(),
        penetration: segments.iter().map(|s| s.penetration).fold(0.0, f64::max),
        peak_torque: segments.iter().map(|s| s.peak_torque).fold(0.0, f64::max),
        saturated_substeps: segments.iter().map(|s| s.saturated_substeps).sum(),
        failed_substeps: segments.iter().map(|s| s.failed_substeps).sum(),
        teleports: segments.iter().map(|s| s.teleports).sum(),
        segments,
        time_s,
    }
}
