//! The second-order (fully dynamic) simulator that executes plans: velocities carried over, the
//! true object mass matrix, robots as joint PD controllers with effort limits, exact contact.
//!
//! One step of length `dt` from `(q, v0)` solves the same kind of convex program as the
//! quasi-dynamic exact step (the same contact pairs, signed distances, Jacobians, cone and
//! solvers), with the momentum balance of a semi-implicit Euler step as its cost:
//!
//! ```text
//! min_v  1/2 v' Q v - b' v   s.t.  J v + phi / dt in the friction cone (Anitescu)
//! Q = blkdiag(M_u(q), diag(m_j + dt Kd_j + dt^2 Kp_j))
//! b = [M_u v0_u + dt (tau_g - w x I_W w) ; m_j v0_j + dt (Kp_j (r_j - q_j) + Kd_j r'_j)]
//! q+ = q (+) dt v                                  (quaternions integrated and renormalized)
//! ```
//!
//! - `M_u(q)`: the object mass matrix with the true masses and inertias (no quasi-dynamic
//!   scaling), `w x I_W w` the gyroscopic term of free bodies, `tau_g` gravity.
//! - Robots: gravity-compensated, each joint a PD controller on the reference `r(t)` (the
//!   first-order hold of the plan's commands) with stiffness `Kp_j` (the task's) and damping
//!   `Kd_j = 2 zeta sqrt(Kp_j m_j)`, implicit in `v` (so stiff gains stay stable at any `dt`).
//!   The joint torque is `tau_j = Kp_j (r_j - q_j - dt v_j) + Kd_j (r'_j - v_j)`. Each joint moves
//!   a diagonal inertia `m_j` (a joint-space model: no coupling or Coriolis terms between robot
//!   joints; see docs/execution.md).
//! - Effort limits: a joint whose torque exceeds its limit is solved again with a constant torque
//!   `+-tau_max` (its PD leaves `Q`), until no unclamped joint exceeds its limit.
//! - Contact: the Anitescu relaxation at `dt`, so a sliding contact acts from at most about
//!   `mu dt |v_t|` (0.1 mm at 0.1 m/s and dt 1e-3); a penetrating contact is pushed out over
//!   `penetration_time` instead of one step.

mod settings;

pub use settings::SecondOrderSettings;

use super::problem::CostMatrix;
use super::settings::DynamicsSettings;
use super::status::StepStatus;
use super::step::{ContactReport, Simulator, StepInputError, StepOutput, check_inputs};
use crate::math::{M3, V3, cholesky_in_place};
use crate::model::{Frames, JointKind, Model, Role};

/// One second-order step's result (buffers reused by [`SecondOrder::step_into`]).
#[derive(Clone, Debug, Default)]
pub struct SecondOrderOutput {
    /// Next configuration (`n_q`).
    pub q_next: Vec<f64>,
    /// Next velocity (`n_v`).
    pub v_next: Vec<f64>,
    /// Each robot joint's torque over the step (N m or N), clamped where it hit its limit.
    pub torque: Vec<f64>,
    /// How many robot joints were clamped at their effort limit.
    pub saturated: usize,
    /// How the contact program's solve ended.
    pub status: Option<StepStatus>,
    /// The contacts in range at the step's start, with their forces.
    pub contacts: Vec<ContactReport>,
}

impl SecondOrderOutput {
    /// The status (a finished step always has one).
    pub fn status(&self) -> StepStatus {
        self.status.unwrap_or(StepStatus::NumericalError)
    }
    /// The deepest penetration at the step's start (m, >= 0; 0 without penetration).
    pub fn penetration(&self) -> f64 {
        self.contacts.iter().map(|c| -c.phi).fold(0.0, f64::max)
    }
}

/// Steps one model in second-order dynamics; owns its buffers. One per thread.
#[derive(Clone, Debug)]
pub struct SecondOrder<'m> {
    model: &'m Model,
    settings: SecondOrderSettings,
    /// The contact program's solver, with `h = dt`.
    sim: Simulator<'m>,
    /// Each robot joint's inertia `m_j` and damping `Kd_j`.
    m_a: Vec<f64>,
    kd: Vec<f64>,
    /// Each robot joint's effort limit (infinite where none or when limits are off).
    effort: Vec<f64>,
    cost: CostMatrix,
    mass: Vec<f64>,
    frames: Frames<f64>,
    b: Vec<f64>,
    bias: Vec<f64>,
    /// The object force `tau_u_ext(q)` (gravity, springs) at the step's start.
    force: Vec<f64>,
    clamp: Vec<Option<f64>>,
    out: StepOutput,
}

impl<'m> SecondOrder<'m> {
    /// A simulator for `model` with the validated quasi-dynamic `dynamics` (its friction cone,
    /// rays and solver tolerances) and `settings`.
    pub fn new(model: &'m Model, dynamics: &DynamicsSettings, settings: SecondOrderSettings) -> Self {
        let sim = Simulator::new(model, DynamicsSettings { h: settings.dt, ..dynamics.clone() });
        let robot = model.robot_joints();
        let m_a: Vec<f64> = robot
            .iter()
            .map(|j| match j.kind {
                JointKind::Prismatic { .. } => settings.joint_mass,
                _ => settings.joint_inertia,
            })
            .collect();
        let kd = match &settings.damping {
            Some(d) => d.clone(),
            None => m_a
                .iter()
                .zip(&model.kp)
                .map(|(m, kp)| 2.0 * settings.damping_ratio * (kp * m).sqrt())
                .collect(),
        };
        let effort = robot
            .iter()
            .map(|j| j.effort.filter(|_| settings.effort_limits).unwrap_or(f64::INFINITY))
            .collect();
        let n = model.n_v;
        SecondOrder {
            model,
            settings,
            sim,
            m_a,
            kd,
            effort,
            cost: CostMatrix { n_v: n, q: vec![0.0; n * n], q_chol: vec![0.0; n * n] },
            mass: Vec::new(),
            frames: Frames::default(),
            b: vec![0.0; n],
            bias: vec![0.0; model.n_v_obj],
            force: model.gravity_force().to_vec(),
            clamp: vec![None; model.n_a],
            out: StepOutput::default(),
        }
    }

    /// The model.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// The settings.
    pub fn settings(&self) -> &SecondOrderSettings {
        &self.settings
    }

    /// Each robot joint's damping `Kd_j` (N m s/rad or N s/m).
    pub fn damping(&self) -> &[f64] {
        &self.kd
    }

    /// One step of `dt` from `(q, v)` towards the robot reference `r` (joint positions at the
    /// step's end) moving at `r_dot` (its slope; ignored without velocity feed-forward).
    pub fn step_into(
        &mut self,
        q: &[f64],
        v: &[f64],
        r: &[f64],
        r_dot: &[f64],
        out: &mut SecondOrderOutput,
    ) -> Result<(), StepInputError> {
        check_inputs(self.model, q, r)?;
        check_velocity(self.model, v, r_dot)?;
        self.object_terms(q, v);
        self.clamp.iter_mut().for_each(|c| *c = None);
        out.saturated = 0;
        loop {
            self.solve(q, v, r, r_dot);
            let newly = self.torques(q, r, r_dot, &mut out.torque);
            if newly == 0 || !self.out.status().is_ok() {
                break;
            }
            out.saturated += newly;
        }
        out.status = self.out.status;
        out.v_next.clone_from(&self.out.v);
        out.contacts.clone_from(&self.out.contacts);
        out.q_next.clear();
        out.q_next.resize(self.model.n_q, 0.0);
        self.model.integrate(q, &self.out.v, self.settings.dt, &mut out.q_next);
        if !(out.q_next.iter().chain(&out.v_next).all(|x| x.is_finite())) {
            out.status = Some(StepStatus::NumericalError);
            out.q_next.copy_from_slice(q);
        }
        Ok(())
    }

    /// The object's mass matrix at `q` and the generalized gyroscopic force `J_w'(w x I_W w)`
    /// of its free bodies at `v`.
    fn object_terms(&mut self, q: &[f64], v: &[f64]) {
        let m = self.model;
        m.object_mass_matrix_at(q, &mut self.frames, &mut self.mass);
        if m.object_force_varies() {
            m.object_force_at(q, &self.frames, &mut self.force);
        }
        self.bias.iter_mut().for_each(|x| *x = 0.0);
        for (k, body) in m.bodies.iter().enumerate() {
            if body.role != Role::Object {
                continue;
            }
            let mut jw: Vec<(usize, V3<f64>)> = Vec::new();
            for &j in m.chain(k) {
                let joint = &m.joints[j];
                match joint.kind {
                    JointKind::Revolute { .. } => jw.push((joint.v_index, self.frames.joint_axis[j])),
                    JointKind::Ball => {
                        jw.extend((0..3).map(|c| (joint.v_index + c, self.frames.joint_frame[j].col(c))));
                    }
                    JointKind::Prismatic { .. } => {}
                }
            }
            let w = jw.iter().fold(V3::zero(), |acc, (i, a)| acc + *a * v[*i]);
            let rot = self.frames.body[k].rot;
            let iw = rot.mul_v(&M3::cst(body.inertia).mul_v(&rot.tr_mul_v(&w)));
            let gyro = w.cross(&iw);
            for (i, a) in &jw {
                self.bias[*i] += a.dot(&gyro);
            }
        }
    }

    /// Builds `Q` and `b` with the current clamps and solves the contact program.
    fn solve(&mut self, q: &[f64], v: &[f64], r: &[f64], r_dot: &[f64]) {
        let m = self.model;
        let (n, nu, dt) = (m.n_v, m.n_v_obj, self.settings.dt);
        self.cost.q.iter_mut().for_each(|x| *x = 0.0);
        let g = &self.force;
        for i in 0..nu {
            let row = &self.mass[i * nu..(i + 1) * nu];
            self.cost.q[i * n..i * n + nu].copy_from_slice(row);
            self.b[i] = crate::math::dot(row, &v[..nu]) + dt * (g[i] - self.bias[i]);
        }
        // Springs and dampers of elastic object joints, implicit in v.
        for (i, extra) in crate::dynamics::problem::elastic_diagonal(m, dt) {
            self.cost.q[i * n + i] += extra;
        }
        for k in 0..m.n_a {
            let (i, mj) = (nu + k, self.m_a[k]);
            // The PD torque at `v_k = 0` goes into `b`; its terms in `v_k` (`-(dt Kp + Kd) v_k`)
            // into `Q`.
            let (qd, push) = match self.clamp[k] {
                Some(tau) => (mj, dt * tau),
                None => (mj + dt * self.kd[k] + dt * dt * m.kp[k], dt * self.pd_torque(k, q, r, r_dot, 0.0)),
            };
            self.cost.q[i * n + i] = qd;
            self.b[i] = mj * v[i] + push;
        }
        self.cost.q_chol.copy_from_slice(&self.cost.q);
        if !cholesky_in_place(&mut self.cost.q_chol, n) {
            self.out.status = Some(StepStatus::NumericalError);
            return;
        }
        let recovery = dt / self.settings.penetration_time.max(dt);
        self.sim.exact_with_cost(q, &mut self.cost, &self.b, true, recovery, &mut self.out);
    }

    /// Robot joint `k`'s PD torque over the step at its end velocity `v_k`:
    /// `Kp (r - q - dt v_k) + Kd (r' - v_k)` (`r'` only with velocity feed-forward).
    fn pd_torque(&self, k: usize, q: &[f64], r: &[f64], r_dot: &[f64], v_k: f64) -> f64 {
        let m = self.model;
        let ff = if self.settings.velocity_feedforward { r_dot[k] } else { 0.0 };
        m.kp[k] * (r[k] - q[m.n_u_obj + k] - self.settings.dt * v_k) + self.kd[k] * (ff - v_k)
    }

    /// Each robot joint's torque at the solution into `torque`; clamps the joints that exceed
    /// their limits for the first time and returns how many.
    fn torques(&mut self, q: &[f64], r: &[f64], r_dot: &[f64], torque: &mut Vec<f64>) -> usize {
        let m = self.model;
        torque.clear();
        let mut newly = 0;
        for k in 0..m.n_a {
            let vk = self.out.v.get(m.n_v_obj + k).copied().unwrap_or(0.0);
            let tau = match self.clamp[k] {
                Some(t) => t,
                None => self.pd_torque(k, q, r, r_dot, vk),
            };
            let lim = self.effort[k];
            if self.clamp[k].is_none() && tau.abs() > lim {
                self.clamp[k] = Some(lim.copysign(tau));
                newly += 1;
            }
            torque.push(self.clamp[k].unwrap_or(tau));
        }
        newly
    }
}

/// Checks that `v` has `n_v` and `r_dot` `n_a` finite values.
fn check_velocity(model: &Model, v: &[f64], r_dot: &[f64]) -> Result<(), StepInputError> {
    let bad = |field: &str, value: &[f64], reason: String| StepInputError {
        field: field.into(),
        value: format!("{value:?}"),
        reason,
    };
    if v.len() != model.n_v {
        return Err(bad("v", v, format!("expected {} values (one per velocity coordinate)", model.n_v)));
    }
    if r_dot.len() != model.n_a {
        return Err(bad("r_dot", r_dot, format!("expected {} values (one per robot coordinate)", model.n_a)));
    }
    if !v.iter().chain(r_dot).all(|x| x.is_finite()) {
        return Err(bad("v", v, "every value must be finite".into()));
    }
    Ok(())
}
