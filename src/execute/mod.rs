//! Executing a trajectory in second-order dynamics ([`crate::dynamics::SecondOrder`]): the robot
//! tracks the first-order hold of the plan's commands with its joint PD controllers, and the
//! object moves as physics says, not as the plan says. Reports how far the object ends from the
//! plan at every contact segment's end and from the goal, the deepest penetration and the peak
//! joint torque.
//!
//! The reference over step `k` (length `h`) goes linearly from the previous command (the robot's
//! position at a segment's first step) to `u_k`, reaching it at the step's end; its slope is the
//! velocity reference. A regrasp step without transition motion (a teleport) places the robot at
//! the step's configuration at rest, the object where the execution left it.
//!
//! With [`Controller::Mpc`] the command of every contact step (not of transition steps, which
//! run open loop) comes from a short-horizon optimization from the measured state
//! ([`MpcSettings`]), and is tracked the same way.

mod momentum;
mod mpc;
mod report;

pub use mpc::{MpcModel, MpcSettings, MpcStats};
pub use report::{ExecutionReport, ExecutionStatus, SegmentReport};

use crate::dynamics::{SecondOrder, SecondOrderOutput, SecondOrderSettings};
use crate::model::{JointKind, Model, Role};
use crate::task::Task;
use crate::trajectory::Trajectory;
use std::sync::atomic::{AtomicBool, Ordering};

/// Where each contact segment starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reset {
    /// Never: the execution runs through the whole trajectory as a robot would (chained).
    Never,
    /// At every segment's first step the plant is reset to the planned state at rest: each
    /// segment's agreement with the plan, independent of the others.
    Segments,
}

/// Where the commands come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Controller {
    /// The plan's commands (open loop).
    Open,
    /// Model-predictive control on the momentum model or the quasi-dynamic one ([`MpcSettings`]).
    Mpc(MpcSettings),
}

impl Controller {
    /// `open` or `mpc`, as reported.
    pub fn name(&self) -> &'static str {
        match self {
            Controller::Open => "open",
            Controller::Mpc(_) => "mpc",
        }
    }
}

/// How to execute.
#[derive(Clone, Debug, PartialEq)]
pub struct ExecuteOptions {
    /// The simulator's settings (the task's `[dynamics.second_order]`, possibly overridden).
    pub settings: SecondOrderSettings,
    /// Where segments start.
    pub reset: Reset,
    /// The goal object pose (`n_u_obj` values) the final state is measured against.
    pub goal: Vec<f64>,
    /// Where the commands come from.
    pub controller: Controller,
    /// Each trajectory step of length `h` runs over `time_scale h` seconds (slow motion), > 0;
    /// `time_scale h` must be a whole multiple of `settings.dt`. 1 runs the plan at its speed.
    pub time_scale: f64,
}

/// One executed state, for logs: the trajectory step index and the simulated configuration at
/// that step's end.
pub struct ExecutedState<'a> {
    /// Trajectory step index.
    pub step: usize,
    /// Simulated configuration.
    pub q: &'a [f64],
}

/// Executes `traj` (validated against `task.model`, with `traj.h` a whole multiple of
/// `opts.settings.dt`); `on_state` sees the simulated state at every trajectory step; `stop`
/// ends the run at the next step (status [`ExecutionStatus::Interrupted`], the report covers
/// the steps done).
pub fn execute(
    task: &Task,
    traj: &Trajectory,
    opts: &ExecuteOptions,
    stop: &AtomicBool,
    on_state: &mut dyn FnMut(ExecutedState),
) -> Result<ExecutionReport, String> {
    let model = &task.model;
    if model.has_articulated_object() {
        return Err(format!(
            "task {}: an articulated object; the second-order simulator has no Coriolis terms for object trees yet, so it runs single-body objects only",
            model.name
        ));
    }
    let substeps = opts.settings.substeps(opts.time_scale * traj.h)?;
    let duration = opts.time_scale * traj.h;
    let started = std::time::Instant::now();
    let mut sim = SecondOrder::new(model, &task.dynamics, opts.settings.clone());
    let mut run = Run::new(model, traj, substeps);
    let weights = task.goal_cost(&opts.goal);
    let mut problem = task.refine_problem(&weights);
    if let Controller::Mpc(MpcSettings { max_speed: Some(v), .. }) = &opts.controller {
        problem.u_max = v * task.dynamics.h;
    }
    let mut true_mass = model.clone();
    true_mass.unactuated_mass_scale = None;
    let mut mpc = match &opts.controller {
        Controller::Open => None,
        Controller::Mpc(s) => {
            s.validate().map_err(|e| e.to_string())?;
            if substeps % s.replans != 0 {
                return Err(format!(
                    "mpc.replans = {}: must divide the {substeps} second-order steps of a trajectory step",
                    s.replans
                ));
            }
            Some(mpc::Mpc::new(task, &true_mass, traj, &problem, &weights, s)?)
        }
    };
    let mut status = ExecutionStatus::Completed;
    on_state(ExecutedState { step: 0, q: &run.q });
    for k in 1..traj.steps.len() {
        if stop.load(Ordering::SeqCst) {
            status = ExecutionStatus::Interrupted;
            break;
        }
        run.step(&mut sim, traj, k, duration, opts.reset, mpc.as_mut());
        on_state(ExecutedState { step: k, q: &run.q });
    }
    run.close_segment(traj);
    let mut r =
        report::build(model, traj, opts, run.segments, &run.q, status, started.elapsed().as_secs_f64());
    r.mpc = mpc.map(|m| m.stats());
    r.goal_distance = weights.distance(&run.q);
    Ok(r)
}

/// The state of an execution.
struct Run<'a> {
    model: &'a Model,
    substeps: usize,
    q: Vec<f64>,
    v: Vec<f64>,
    /// The reference at the start of the current step.
    r: Vec<f64>,
    out: SecondOrderOutput,
    segments: Vec<SegmentReport>,
    current: SegmentReport,
}

impl<'a> Run<'a> {
    fn new(model: &'a Model, traj: &Trajectory, substeps: usize) -> Self {
        let q = traj.steps[0].q.clone();
        Run {
            model,
            substeps,
            r: q[model.n_u_obj..].to_vec(),
            v: vec![0.0; model.n_v],
            q,
            out: SecondOrderOutput::default(),
            segments: Vec::new(),
            current: SegmentReport::new(traj.steps[0].segment, 0),
        }
    }

    /// Trajectory step `k`: a new segment (reset or teleport), then its command if it has one.
    fn step(
        &mut self,
        sim: &mut SecondOrder,
        traj: &Trajectory,
        k: usize,
        duration: f64,
        reset: Reset,
        mpc: Option<&mut mpc::Mpc>,
    ) {
        let planned = &traj.steps[k];
        let no = self.model.n_u_obj;
        // A new part: a new trajectory segment, or the contact steps after a transition motion
        // (they share its segment index).
        if planned.segment != self.current.segment || planned.transition != self.current.transition {
            self.close_segment(traj);
            self.current = SegmentReport::new(planned.segment, k);
            self.current.transition = planned.transition;
            if reset == Reset::Segments {
                // A segment that starts with a command (a transition motion) starts from the
                // state before it; one that starts with a regrasp, at the regrasp's state.
                let start = if planned.u.is_some() { &traj.steps[k - 1].q } else { &planned.q };
                self.q.clone_from(start);
                self.v.iter_mut().for_each(|x| *x = 0.0);
                self.r.copy_from_slice(&start[no..]);
            }
        }
        let Some(u) = &planned.u else {
            // A teleport: the robot at the new grasp, at rest; the object where it is.
            self.q[no..].copy_from_slice(&planned.q[no..]);
            self.v[self.model.n_v_obj..].iter_mut().for_each(|x| *x = 0.0);
            self.r.copy_from_slice(&planned.q[no..]);
            self.current.teleports += 1;
            return;
        };
        match mpc {
            Some(m) if !planned.transition => {
                let n = m.replans();
                for j in 0..n {
                    let u = m.command(traj, k, &self.q, &self.v, &self.r);
                    // The reference heads for `u` over the rest of the step; one part of it now.
                    let left = (n - j) as f64;
                    let part: Vec<f64> = u.iter().zip(&self.r).map(|(u, r)| r + (u - r) / left).collect();
                    self.track(sim, &part, duration / n as f64, self.substeps / n);
                }
                self.current.commanded_steps += 1;
            }
            _ => {
                self.track(sim, u, duration, self.substeps);
                self.current.commanded_steps += 1;
            }
        }
        self.current.end = k;
    }

    /// One step of length `h` towards command `u`: `substeps` second-order steps along the
    /// first-order hold from the current reference.
    fn track(&mut self, sim: &mut SecondOrder, u: &[f64], h: f64, n: usize) {
        let r_dot: Vec<f64> = u.iter().zip(&self.r).map(|(u, r)| (u - r) / h).collect();
        let r0 = self.r.clone();
        let mut r = r0.clone();
        for i in 1..=n {
            let s = i as f64 / n as f64;
            for (k, x) in r.iter_mut().enumerate() {
                *x = r0[k] + s * (u[k] - r0[k]);
            }
            let ok = sim.step_into(&self.q, &self.v, &r, &r_dot, &mut self.out).is_ok();
            if !ok || !self.out.status().is_ok() {
                self.current.failed_substeps += 1;
            }
            if ok {
                self.q.clone_from(&self.out.q_next);
                self.v.clone_from(&self.out.v_next);
                self.current.record(&self.out);
            }
        }
        self.r.copy_from_slice(u);
    }

    /// Ends the current segment: its object error against the plan at its last step.
    fn close_segment(&mut self, traj: &Trajectory) {
        if self.current.commanded_steps == 0 {
            return;
        }
        let planned = &traj.steps[self.current.end].q;
        let (rot, pos) =
            object_errors(self.model, &planned[..self.model.n_u_obj], &self.q[..self.model.n_u_obj]);
        self.current.rotation_error = rot;
        self.current.position_error = pos;
        let seg = std::mem::replace(&mut self.current, SegmentReport::new(usize::MAX, 0));
        self.segments.push(seg);
    }
}

/// The rotation error (rad: the norm of the rotational tangent coordinates of `target (-) x`,
/// free bodies' rotation vectors and revolute joints' angles) and the position error (m: the norm
/// of the prismatic ones) of object pose `x` against `target`.
pub fn object_errors(model: &Model, target: &[f64], x: &[f64]) -> (f64, f64) {
    let mut e = vec![0.0; model.n_v_obj];
    model.object_error(target, x, &mut e);
    let (mut rot, mut pos) = (0.0, 0.0);
    for j in model.joints.iter().filter(|j| model.bodies[j.body].role == Role::Object) {
        match j.kind {
            JointKind::Ball => rot += (0..3).map(|c| e[j.v_index + c].powi(2)).sum::<f64>(),
            JointKind::Revolute { .. } => rot += e[j.v_index].powi(2),
            JointKind::Prismatic { .. } => pos += e[j.v_index].powi(2),
        }
    }
    (rot.sqrt(), pos.sqrt())
}
