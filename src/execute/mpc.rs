//! Model-predictive control of an execution: at every trajectory step `k` of a contact segment,
//! from the measured state of the second-order plant, the commands `U = [u_k .. u_{k+T-1}]` of
//! the next `T = min(horizon, steps left in the segment)` steps are optimized by
//! Levenberg-Marquardt on
//!
//! `C(U) = w sum_i e_i' W e_i + rho sum_i |u_i - ubar_i|^2`
//!
//! where `e_i = x^plan_i (-) x_i` is the tangent-space object error of the rollout against the
//! plan at step `i`, `W` the task's goal weights, `ubar_i` the plan's commands, `w` and `rho`
//! [`MpcSettings::tracking_weight`] and [`MpcSettings::command_weight`]. The model
//! ([`MpcSettings::model`]) is either
//!
//! - `momentum` (the default): the measured object velocity carried in, the true object mass and
//!   sub-steps along the first-order hold (`src/execute/momentum.rs`), its Jacobian exact through the
//!   sub-steps; or
//! - `quasi_dynamic` (Pang et al.'s iMPC): as in the refinement ([`crate::trajectory::refine`]),
//!   exact quasi-dynamic steps from the measured configuration (the fast exact step), the
//!   Jacobian from the smoothed steps' `A` and `B` along the rollout
//!   (`dx_i/du_j = A_i .. A_{j+1} B_j`).
//!
//! Either way each command is clamped to the joint limits and to `u_max` of the robot's position
//! at its step, and commands at their cap that the gradient pushes further are held (a projected
//! step). The first solve of a run of MPC steps starts from the plan's commands, every later one
//! from the previous solution shifted by one step (the plan's command appended). Only the first
//! command is executed, by the joint PD as in open loop.

use super::momentum::{FAST, MomentumModel, MomentumRollout};
use crate::dynamics::{Gradients, Simulator, StepOutput, StepRequest};
use crate::goal::GoalCost;
use crate::math::{cholesky_in_place, cholesky_solve_in_place};
use crate::model::{FieldError, Model, check_nonnegative, check_positive};
use crate::task::Task;
use crate::trajectory::Trajectory;
use crate::trajectory::refine::{RefineProblem, error_jacobian, rollout};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Settings of the MPC controller (command-line only; the defaults are the struct's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSettings {
    /// Trajectory steps optimized at every step (clipped at the segment's end), >= 1.
    pub horizon: usize,
    /// Levenberg-Marquardt iterations per solve at most, >= 1.
    pub iterations: usize,
    /// Weight `w` of the goal-weighted squared object error against the plan, summed over the
    /// horizon (cost per unit of the task's weighted squared distance), > 0.
    pub tracking_weight: f64,
    /// Weight `rho` of the squared deviation of the commands from the plan's (cost per squared
    /// m or rad), >= 0.
    pub command_weight: f64,
    /// Barrier weight of the smoothed dynamics whose `A`, `B` are used (velocity units), > 0;
    /// omitted: the task's `[refine] kappa`, else its `[trajopt] kappa`.
    pub kappa: Option<f64>,
    /// Cap on `|u - q_a|` per coordinate (m/s or rad/s, times `h` per step), > 0; omitted: the
    /// refinement's cap (`[refine] max_speed h`, else `[trajopt] u_max`).
    pub max_speed: Option<f64>,
    /// A solve stops when an iteration lowers the cost by less than this fraction, in [0, 1).
    pub min_decrease: f64,
    /// Offset-free tracking: the fraction, in [0, 1], of the last step's prediction error (the
    /// measured object pose minus the model's prediction, in the tangent space) assumed to
    /// recur at every step, so that the model's pose `i` steps ahead is taken as `x_i + i g d`
    /// in the tracking error; 0: the model as it is.
    pub disturbance_gain: f64,
    /// Solves per trajectory step, >= 1: with `n > 1` the controller re-solves every `h / n`
    /// seconds from the measured state, and the reference goes from where it is to the new first
    /// command over the rest of the step (the plant's time step must divide `h / n`).
    pub replans: usize,
    /// The model the commands are optimized on: `quasi_dynamic` (the planner's step: no
    /// velocity, the scaled object mass) or `momentum` (the measured object velocity carried
    /// in, the true mass, `substeps` sub-steps per step; `src/execute/momentum.rs`).
    pub model: MpcModel,
    /// Sub-steps of the `momentum` model per trajectory step, >= 1 (10: the model's one-step
    /// prediction of the Allegro plant is 0.006 rad at the median, 5: 0.012, 1: 0.089).
    pub substeps: usize,
    /// `momentum` model only: weight of the object's velocity at a segment's last step (times
    /// `h`, in the goal weights' units: a velocity that would move the object by the tolerance
    /// in one step costs as much as that error), meant to bring the object to rest before a
    /// transition lifts the fingers off; >= 0. Off by default: measured on the Allegro ball and
    /// the planar hand it does not keep the object in the hand through a transition, and it
    /// costs tracking (docs/execution.md).
    pub velocity_weight: f64,
}

/// The model of the MPC's optimization ([`MpcSettings::model`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpcModel {
    /// The planner's quasi-dynamic step (Pang et al.'s iMPC).
    QuasiDynamic,
    /// The velocity-aware model of `src/execute/momentum.rs`.
    #[default]
    Momentum,
}

impl MpcModel {
    /// `momentum` or `quasi-dynamic`, as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            MpcModel::QuasiDynamic => "quasi-dynamic",
            MpcModel::Momentum => "momentum",
        }
    }
}

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            horizon: 5,
            iterations: 5,
            tracking_weight: 1.0,
            command_weight: 1e-3,
            kappa: None,
            max_speed: None,
            min_decrease: 1e-4,
            disturbance_gain: 0.0,
            replans: 1,
            model: MpcModel::Momentum,
            substeps: 10,
            velocity_weight: 0.0,
        }
    }
}

impl MpcSettings {
    /// Checks every field's range (field names `mpc.<field>`).
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.horizon == 0 {
            return Err(FieldError::new("mpc.horizon", self.horizon, "must be >= 1"));
        }
        if self.replans == 0 {
            return Err(FieldError::new("mpc.replans", self.replans, "must be >= 1"));
        }
        if self.substeps == 0 {
            return Err(FieldError::new("mpc.substeps", self.substeps, "must be >= 1"));
        }
        check_nonnegative("mpc.velocity_weight", self.velocity_weight)?;
        if self.iterations == 0 {
            return Err(FieldError::new("mpc.iterations", self.iterations, "must be >= 1"));
        }
        check_positive("mpc.tracking_weight", self.tracking_weight)?;
        check_nonnegative("mpc.command_weight", self.command_weight)?;
        if let Some(k) = self.kappa {
            check_positive("mpc.kappa", k)?;
        }
        if let Some(v) = self.max_speed {
            check_positive("mpc.max_speed", v)?;
        }
        if !(self.min_decrease >= 0.0 && self.min_decrease < 1.0) {
            return Err(FieldError::new("mpc.min_decrease", self.min_decrease, "must be in [0, 1)"));
        }
        if !(0.0..=1.0).contains(&self.disturbance_gain) {
            return Err(FieldError::new("mpc.disturbance_gain", self.disturbance_gain, "must be in [0, 1]"));
        }
        Ok(())
    }
}

/// What the MPC controller did over an execution.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MpcStats {
    /// The model the commands were optimized on.
    pub model: MpcModel,
    /// Its sub-steps per trajectory step (1 for the quasi-dynamic model).
    pub substeps: usize,
    /// Optimizations run (one per MPC step).
    pub solves: usize,
    /// Levenberg-Marquardt iterations over all solves.
    pub iterations: usize,
    /// Solves whose initial rollout failed: the plan's command was executed instead.
    pub fallbacks: usize,
    /// Mean tracking cost of the initial guesses (the plan's commands or the shifted solution).
    pub mean_initial_cost: f64,
    /// Mean tracking cost of the solutions.
    pub mean_final_cost: f64,
    /// Mean wall-clock time of a solve (s).
    pub mean_solve_s: f64,
    /// Longest solve (s).
    pub max_solve_s: f64,
}

/// The MPC controller of one execution.
pub(super) struct Mpc<'a> {
    sim: Simulator<'a>,
    /// The velocity-aware model ([`MpcModel::Momentum`]).
    momentum: Option<MomentumModel<'a>>,
    p: &'a RefineProblem<'a>,
    s: MpcSettings,
    kappa: f64,
    weights: &'a GoalCost,
    /// The last solution, the model's prediction of the pose after its first command and the
    /// step it was computed at.
    last: Option<(usize, Vec<Vec<f64>>, Vec<f64>)>,
    stats: MpcStats,
    solve_s: f64,
}

/// One horizon's problem: the plan's object poses at the steps' ends and its commands, and the
/// per-step disturbance `g d` added to the model's poses (tangent space).
struct Horizon {
    targets: Vec<GoalCost>,
    /// Whether the horizon ends at its segment's last commanded step.
    ends_segment: bool,
    ubar: Vec<Vec<f64>>,
    offset: Vec<f64>,
}

/// The iterate: the rollout of the current commands and its cost.
struct Iterate {
    states: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
    c: f64,
    /// The momentum model's rollout (its object velocities and sub-steps).
    roll: Option<MomentumRollout>,
}

/// Where a solve starts: the measured configuration, object velocity and the reference.
struct Start<'s> {
    q: &'s [f64],
    v: &'s [f64],
    r: &'s [f64],
}

impl<'a> Mpc<'a> {
    /// The controller for `task` (its dynamics, the command cap of `p`, the goal weights of
    /// `weights`); `Err` when `traj.h` is not the task's `h` (the model's step).
    pub fn new(
        task: &'a Task,
        true_mass: &'a Model,
        traj: &Trajectory,
        p: &'a RefineProblem<'a>,
        weights: &'a GoalCost,
        s: &MpcSettings,
    ) -> Result<Self, String> {
        let h = task.dynamics.h;
        if ((traj.h - h) / h).abs() > 1e-9 {
            return Err(format!(
                "MPC needs the trajectory's h = {} s to be the task's dynamics.h = {h} s",
                traj.h
            ));
        }
        let kappa = s.kappa.or(task.refine.kappa).unwrap_or(task.trajopt.kappa);
        let momentum = (s.model == MpcModel::Momentum)
            .then(|| MomentumModel::new(true_mass, &task.dynamics, s.substeps, kappa));
        Ok(Mpc {
            sim: Simulator::new(&task.model, task.dynamics.clone()),
            momentum,
            p,
            s: s.clone(),
            kappa,
            weights,
            last: None,
            stats: MpcStats::default(),
            solve_s: 0.0,
        })
    }

    /// Solves per trajectory step.
    pub fn replans(&self) -> usize {
        self.s.replans
    }

    /// The statistics so far.
    pub fn stats(&self) -> MpcStats {
        let n = self.stats.solves.max(1) as f64;
        MpcStats {
            mean_solve_s: self.solve_s / n,
            mean_initial_cost: self.stats.mean_initial_cost / n,
            mean_final_cost: self.stats.mean_final_cost / n,
            model: self.s.model,
            substeps: if self.momentum.is_some() { self.s.substeps } else { 1 },
            ..self.stats.clone()
        }
    }

    /// The command for trajectory step `k` (which has a command and is no transition step) from
    /// the measured configuration `q`, velocity `v` (`n_v`) and joint reference `r`.
    pub fn command(&mut self, traj: &Trajectory, k: usize, q: &[f64], v: &[f64], r: &[f64]) -> Vec<f64> {
        let clock = Instant::now();
        let mut hz = self.horizon(traj, k);
        let t = hz.ubar.len();
        let mut u0: Vec<Vec<f64>> = match self.last.take() {
            Some((j, prev, _)) if j == k => {
                // A re-solve within the step: warm-started from the last solution as it is.
                prev.into_iter().take(t).collect()
            }
            Some((j, prev, predicted)) if j + 1 == k && traj.steps[j].segment == traj.steps[k].segment => {
                // d = measured (-) predicted = -(predicted (-) measured) to first order.
                self.weights.towards(&predicted).error(q, &mut hz.offset);
                hz.offset.iter_mut().for_each(|x| *x *= -self.s.disturbance_gain);
                prev.into_iter().skip(1).take(t).collect()
            }
            _ => Vec::new(),
        };
        let have = u0.len();
        u0.extend(hz.ubar[have..].iter().cloned());
        let solved = self.solve(&Start { q, v, r }, &hz, u0);
        self.stats.solves += 1;
        let elapsed = clock.elapsed().as_secs_f64();
        self.solve_s += elapsed;
        self.stats.max_solve_s = self.stats.max_solve_s.max(elapsed);
        match solved {
            Some((u, predicted)) => {
                let first = u[0].clone();
                self.last = Some((k, u, predicted));
                first
            }
            None => {
                self.stats.fallbacks += 1;
                hz.ubar[0].clone()
            }
        }
    }

    /// Steps `k ..` of `k`'s segment with commands and without transition motion, at most
    /// `horizon` of them.
    fn horizon(&self, traj: &Trajectory, k: usize) -> Horizon {
        let seg = traj.steps[k].segment;
        let offset = vec![0.0; self.weights.weights.len()];
        let mut hz = Horizon { targets: Vec::new(), ends_segment: false, ubar: Vec::new(), offset };
        for st in traj.steps[k..].iter().take(self.s.horizon) {
            let Some(u) = &st.u else { break };
            if st.segment != seg || st.transition {
                break;
            }
            hz.targets.push(self.weights.towards(&st.q[..self.weights.goal.len()]));
            hz.ubar.push(u.clone());
        }
        let next = traj.steps.get(k + hz.ubar.len());
        hz.ends_segment = next.is_none_or(|st| st.u.is_none() || st.segment != seg || st.transition);
        hz
    }

    /// The tracking error of step `i` (0: the first) at the model's pose `x`:
    /// `x^plan_i (-) x - (i + 1) g d`.
    fn tracking_error(hz: &Horizon, i: usize, x: &[f64], e: &mut [f64]) {
        hz.targets[i].error(x, e);
        for (e, o) in e.iter_mut().zip(&hz.offset) {
            *e -= (i + 1) as f64 * o;
        }
    }

    /// The weights of the velocity residual `sqrt(w_v W_j) h v_j` at a segment's end (the goal
    /// weights where they are per velocity coordinate, else 1), empty when it has none.
    fn velocity_weights(&self, hz: &Horizon) -> Vec<f64> {
        let nvo = self.sim.model().n_v_obj;
        if self.momentum.is_none() || !hz.ends_segment || self.s.velocity_weight == 0.0 {
            return Vec::new();
        }
        let h = self.sim.settings().h;
        let w = &self.weights.weights;
        (0..nvo)
            .map(|j| (self.s.velocity_weight * if w.len() == nvo { w[j] } else { 1.0 }).sqrt() * h)
            .collect()
    }

    /// The rollout of `u` from `start` on the controller's model.
    fn rollout(&mut self, start: &Start, u: &[Vec<f64>]) -> Option<Iterate> {
        match &mut self.momentum {
            Some(m) => {
                let ((states, u), roll) = m.rollout(self.p, start.q, start.v, start.r, u, &FAST)?;
                Some(Iterate { states, u, c: 0.0, roll: Some(roll) })
            }
            None => {
                let (states, u) = rollout(&mut self.sim, self.p, start.q, u, true)?;
                Some(Iterate { states, u, c: 0.0, roll: None })
            }
        }
    }

    /// `w sum_i e_i' W e_i + rho sum_i |u_i - ubar_i|^2` of a rollout, plus the velocity term at
    /// a segment's end ([`MpcSettings::velocity_weight`]).
    fn cost(&self, hz: &Horizon, x: &Iterate) -> f64 {
        let vw = self.velocity_weights(hz);
        let vel = match (&x.roll, vw.is_empty()) {
            (Some(r), false) => {
                r.vels.last().map_or(0.0, |v| v.iter().zip(&vw).map(|(v, w)| (v * w).powi(2)).sum())
            }
            _ => 0.0,
        };
        vel + self.track_cost(hz, &x.states, &x.u)
    }

    /// The tracking and command terms of [`Mpc::cost`].
    fn track_cost(&self, hz: &Horizon, states: &[Vec<f64>], u: &[Vec<f64>]) -> f64 {
        let mut e = vec![0.0; hz.offset.len()];
        let mut track = 0.0;
        for (i, x) in states[1..].iter().enumerate() {
            Self::tracking_error(hz, i, x, &mut e);
            track += e.iter().zip(&self.weights.weights).map(|(e, w)| w * e * e).sum::<f64>();
        }
        let reg: f64 =
            u.iter().zip(&hz.ubar).flat_map(|(a, b)| a.iter().zip(b)).map(|(a, b)| (a - b).powi(2)).sum();
        self.s.tracking_weight * track + self.s.command_weight * reg
    }

    /// Levenberg-Marquardt from `u0`: the best commands found (clamped as applied) and the
    /// model's object pose after the first, or `None` when the initial rollout fails.
    fn solve(&mut self, start: &Start, hz: &Horizon, u0: Vec<Vec<f64>>) -> Option<(Vec<Vec<f64>>, Vec<f64>)> {
        let mut x = self.rollout(start, &u0)?;
        x.c = self.cost(hz, &x);
        self.stats.mean_initial_cost += x.c;
        let mut mu = 1e-3;
        let mut warm: Vec<Vec<f64>> = vec![Vec::new(); x.u.len()];
        let mut out = StepOutput::default();
        for _ in 0..self.s.iterations {
            self.stats.iterations += 1;
            let sens = match (&mut self.momentum, &x.roll) {
                (Some(m), Some(r)) => m.sensitivities(r).map(|s| (s.objects, Some(s.velocity))),
                _ => self.sensitivities(&x, &mut warm, &mut out).map(|s| (s, None)),
            };
            let Some((sens, vel)) = sens else { break };
            let (mut hess, mut g) = self.normal_equations(hz, &x, &sens);
            if let Some(vel) = vel {
                self.add_velocity_rows(hz, &x, &vel, &mut hess, &mut g);
            }
            self.hold_capped(&x, &mut hess, &mut g);
            if !self.damped_step(start, hz, &hess, &g, &mut x, &mut mu) {
                break;
            }
        }
        self.stats.mean_final_cost += x.c;
        let no = self.weights.goal.len();
        Some((x.u, x.states[1][..no].to_vec()))
    }

    /// `d x_obj,i / d U` (rows `n_u_obj`, columns `T n_a`, row-major) at every step's end of the
    /// rollout, forward through the smoothed steps' `A` and `B` (each Newton warm-started from
    /// `warm`, which it updates); `None` when a smoothed step fails.
    fn sensitivities(
        &mut self,
        x: &Iterate,
        warm: &mut [Vec<f64>],
        out: &mut StepOutput,
    ) -> Option<Vec<Vec<f64>>> {
        let model = self.sim.model();
        let (nq, na, no) = (model.n_q, model.n_a, model.n_u_obj);
        let t = x.u.len();
        let n = t * na;
        let req = StepRequest::smoothed(self.kappa, Gradients::AB);
        let mut sens = vec![0.0; nq * n];
        let mut obj = Vec::with_capacity(t);
        for k in 0..t {
            let from = Some(&warm[k][..]).filter(|w| !w.is_empty());
            self.sim.step_into_from(&x.states[k], &x.u[k], &req, from, out).ok()?;
            if !out.status().is_ok() {
                return None;
            }
            warm[k].clone_from(&out.v);
            let (a, b) = (out.a.as_ref()?, out.b.as_ref()?);
            let mut next = vec![0.0; nq * n];
            for i in 0..nq {
                let row = &mut next[i * n..(i + 1) * n];
                for (l, &v) in a.row(i).iter().enumerate().filter(|(_, v)| **v != 0.0) {
                    for (r, s) in row.iter_mut().zip(&sens[l * n..(l + 1) * n]).take(k * na) {
                        *r += v * s;
                    }
                }
                row[k * na..(k + 1) * na].copy_from_slice(b.row(i));
            }
            sens = next;
            obj.push(sens[..no * n].to_vec());
        }
        Some(obj)
    }

    /// The Gauss-Newton system `H = J'J + rho I`, `g = J'r + rho (U - Ubar)` (dense, `n = T n_a`;
    /// `J` the tracking residuals' `sqrt(w W_j) (E_i S_i)_j`, `E_i` the error's Jacobian).
    fn normal_equations(&self, hz: &Horizon, x: &Iterate, sens: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
        let (na, no) = (self.sim.model().n_a, self.sim.model().n_u_obj);
        let n = x.u.len() * na;
        let (w, rho) = (self.s.tracking_weight, self.s.command_weight);
        let mut hess = vec![0.0; n * n];
        let mut g = vec![0.0; n];
        let nv = self.weights.weights.len();
        let mut e = vec![0.0; nv];
        let mut row = vec![0.0; n];
        for (i, target) in hz.targets.iter().enumerate() {
            let end = &x.states[i + 1];
            Self::tracking_error(hz, i, end, &mut e);
            let ej = error_jacobian(&self.sim, target, end);
            for j in 0..nv {
                let sw = (w * target.weights[j]).sqrt();
                if sw == 0.0 {
                    continue;
                }
                row.iter_mut().for_each(|r| *r = 0.0);
                for (c, &d) in ej[j].iter().enumerate().take(no).filter(|(_, d)| **d != 0.0) {
                    for (r, s) in row.iter_mut().zip(&sens[i][c * n..(c + 1) * n]) {
                        *r += sw * d * s;
                    }
                }
                for a in 0..n {
                    g[a] += row[a] * sw * e[j];
                    for b in 0..=a {
                        hess[a * n + b] += row[a] * row[b];
                    }
                }
            }
        }
        for (k, (u, ub)) in x.u.iter().zip(&hz.ubar).enumerate() {
            for d in 0..na {
                let a = k * na + d;
                g[a] += rho * (u[d] - ub[d]);
                hess[a * n + a] += rho;
            }
        }
        (hess, g)
    }

    /// Adds the velocity residuals `sqrt(w_v W_j) h v_j` at the horizon's end (rows `vel` of
    /// `dv_obj/dU`) to the Gauss-Newton system.
    fn add_velocity_rows(&self, hz: &Horizon, x: &Iterate, vel: &[f64], hess: &mut [f64], g: &mut [f64]) {
        let vw = self.velocity_weights(hz);
        let Some(v) = x.roll.as_ref().and_then(|r| r.vels.last()) else { return };
        let n = g.len();
        for (j, w) in vw.iter().enumerate() {
            let row: Vec<f64> = vel[j * n..(j + 1) * n].iter().map(|d| w * d).collect();
            for a in 0..n {
                g[a] += row[a] * w * v[j];
                for b in 0..=a {
                    hess[a * n + b] += row[a] * row[b];
                }
            }
        }
    }

    /// Commands at their cap (`u_max` around the robot, or a joint limit) whose gradient pushes
    /// them further out leave the system (the rollout would clamp them).
    fn hold_capped(&self, x: &Iterate, hess: &mut [f64], g: &mut [f64]) {
        let (na, no) = (self.sim.model().n_a, self.sim.model().n_u_obj);
        let n = g.len();
        for k in 0..x.u.len() {
            for (d, l) in self.p.limits.iter().enumerate() {
                let a = k * na + d;
                let qa = x.states[k][no + d];
                let (lo, hi) = ((qa - self.p.u_max).max(l[0]), (qa + self.p.u_max).min(l[1]));
                let tol = 1e-9 * (1.0 + qa.abs());
                let u = x.u[k][d];
                if (u <= lo + tol && g[a] > 0.0) || (u >= hi - tol && g[a] < 0.0) {
                    for b in 0..n {
                        hess[a * n + b] = 0.0;
                        hess[b * n + a] = 0.0;
                    }
                    hess[a * n + a] = 1.0;
                    g[a] = 0.0;
                }
            }
        }
    }

    /// Damped steps (the damping `mu` adapted) until one lowers the cost, which replaces the
    /// iterate, or the damping gives up: whether the cost fell by more than `min_decrease`.
    fn damped_step(
        &mut self,
        start: &Start,
        hz: &Horizon,
        hess: &[f64],
        g: &[f64],
        x: &mut Iterate,
        mu: &mut f64,
    ) -> bool {
        let na = self.sim.model().n_a;
        let n = g.len();
        for _ in 0..8 {
            let mut l = hess.to_vec();
            for a in 0..n {
                l[a * n + a] += *mu * (1.0 + hess[a * n + a]);
            }
            if !cholesky_in_place(&mut l, n) {
                *mu *= 10.0;
                continue;
            }
            let mut step: Vec<f64> = g.iter().map(|v| -v).collect();
            cholesky_solve_in_place(&l, n, &mut step);
            let trial: Vec<Vec<f64>> =
                x.u.iter()
                    .enumerate()
                    .map(|(k, u)| u.iter().enumerate().map(|(d, v)| v + step[k * na + d]).collect())
                    .collect();
            if let Some(mut t) = self.rollout(start, &trial) {
                t.c = self.cost(hz, &t);
                if t.c < x.c {
                    let rel = (x.c - t.c) / x.c.max(1e-300);
                    *x = t;
                    *mu = (*mu / 3.0).max(1e-9);
                    return rel > self.s.min_decrease;
                }
            }
            *mu *= 4.0;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_validate_and_round_trip() {
        let s = MpcSettings::default();
        assert!(s.validate().is_ok());
        let back: MpcSettings = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        let partial: MpcSettings = serde_json::from_str(r#"{"horizon": 3}"#).unwrap();
        assert_eq!(partial, MpcSettings { horizon: 3, ..MpcSettings::default() });
        for (bad, field) in [
            (MpcSettings { horizon: 0, ..s.clone() }, "mpc.horizon"),
            (MpcSettings { iterations: 0, ..s.clone() }, "mpc.iterations"),
            (MpcSettings { tracking_weight: 0.0, ..s.clone() }, "mpc.tracking_weight"),
            (MpcSettings { command_weight: -1.0, ..s.clone() }, "mpc.command_weight"),
            (MpcSettings { kappa: Some(f64::NAN), ..s.clone() }, "mpc.kappa"),
            (MpcSettings { max_speed: Some(0.0), ..s.clone() }, "mpc.max_speed"),
            (MpcSettings { min_decrease: 1.0, ..s.clone() }, "mpc.min_decrease"),
            (MpcSettings { disturbance_gain: 1.5, ..s.clone() }, "mpc.disturbance_gain"),
        ] {
            assert_eq!(bad.validate().unwrap_err().field, field);
        }
    }
}
