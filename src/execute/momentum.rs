//! The MPC's velocity-aware model ([`super::MpcModel::Momentum`]): the quasi-dynamic step with the
//! object's momentum carried in and its true mass, over `substeps` sub-steps of `h / substeps`
//! along the first-order hold of the commands, with exact derivatives of the rollout.
//!
//! One sub-step of length `dt = h / n` from `(q, v)` with the reference `r`:
//!
//! ```text
//! min_w 1/2 w' Q w - (tau + [M_u v ; 0])' w   s.t. the contact constraints at q for dt
//! Q = blkdiag(M_u, dt^2 K_a),  tau = [dt tau_u_ext ; dt K_a (r - q_a)]
//! q+ = q (+) dt w,  v+ = w_u
//! ```
//!
//! which is the semi-implicit Euler step of the object at `dt` (its true mass matrix, no
//! `unactuated_mass_scale`) with the robot quasi-static: each joint sits where its spring, pulled
//! towards the reference, balances the contact forces. That is the second-order plant
//! ([`crate::dynamics::SecondOrder`]) without the joints' inertia and damping (the fingers settle
//! within about 1.4 ms at the tasks' gains). The reference over trajectory step `k` goes from
//! the previous command (at the horizon's first step: the plant's reference) to `u_k` as the
//! plant's does. Measured on the Allegro ball (`docs/execution.md`), one step of this model with
//! 10 sub-steps predicts the plant's step from the measured state to 0.006 rad at the median,
//! against 0.13 rad for the quasi-dynamic step.
//!
//! Derivatives: along the exact rollout, every sub-step's smoothed step (`kappa`) gives
//! `dw/dq`, `dw/dr` and `dw/dp` ([`crate::dynamics::Simulator::velocity_gradients`]); the
//! configuration and velocity sensitivities to all commands of the horizon are carried forward
//! through `q+ = q (+) dt w` (its exact derivative) and `v+ = w_u`, with `dp = M_u dv` (the
//! variation of `M_u` with the orientation of a non-isotropic body left out).

use crate::dynamics::{Gradients, Simulator, StepOutput, StepRequest, VelocityGradients};
use crate::math::DenseMat;
use crate::model::{Frames, Model};
use crate::trajectory::refine::{RefineProblem, Rollout};

/// The MPC's sub-steps: the fast exact step ([`StepRequest::fast`]).
pub(super) const FAST: StepRequest = StepRequest {
    mode: crate::dynamics::Mode::Exact,
    gradients: Gradients::None,
    contacts: false,
    fast: true,
};

/// The velocity-aware model of one execution (see the module documentation).
pub(super) struct MomentumModel<'a> {
    sim: Simulator<'a>,
    substeps: usize,
    kappa: f64,
    frames: Frames<f64>,
    mass: Vec<f64>,
    out: StepOutput,
}

/// What a rollout of the model has beside its states and commands: the object velocities at the
/// trajectory steps' ends (the start first) and every sub-step's starting state and reference.
pub(super) struct MomentumRollout {
    /// Object velocities at the step boundaries (`T + 1`, `n_v_obj` each).
    pub vels: Vec<Vec<f64>>,
    /// `(q, v_obj, r)` at the start of every sub-step (`T n`).
    subs: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

/// What [`MomentumModel::sensitivities`] gives: at every step's end the object rows of
/// `dq/dU` (`n_u_obj x T n_a`, row-major), and at the horizon's end `dv_obj/dU`.
pub(super) struct MomentumSensitivities {
    /// Per step, the object configuration rows.
    pub objects: Vec<Vec<f64>>,
    /// The object velocity rows at the last step's end (`n_v_obj x T n_a`, row-major).
    pub velocity: Vec<f64>,
}

impl<'a> MomentumModel<'a> {
    /// The model of `true_mass` (the task's model without `unactuated_mass_scale`) with the
    /// task's dynamics settings `dynamics` (their `h` the trajectory's), `substeps` >= 1 per step
    /// and the barrier weight `kappa` of its derivatives.
    pub fn new(
        true_mass: &'a Model,
        dynamics: &crate::dynamics::DynamicsSettings,
        substeps: usize,
        kappa: f64,
    ) -> Self {
        let settings =
            crate::dynamics::DynamicsSettings { h: dynamics.h / substeps as f64, ..dynamics.clone() };
        MomentumModel {
            sim: Simulator::new(true_mass, settings),
            substeps,
            kappa,
            frames: Frames::default(),
            mass: Vec::new(),
            out: StepOutput::default(),
        }
    }

    /// Sets the simulator's momentum to `M_u(q) v` (the object's true mass matrix at `q`).
    fn carry(&mut self, q: &[f64], v: &[f64]) {
        let m = self.sim.model();
        let n = m.n_v_obj;
        m.object_mass_matrix_at(q, &mut self.frames, &mut self.mass);
        let p: Vec<f64> = (0..n).map(|i| crate::math::dot(&self.mass[i * n..(i + 1) * n], v)).collect();
        self.sim.set_momentum(Some(&p));
    }

    /// Rolls `commands` out from `(q0, v0)` with the reference `r0` at the start: each command
    /// clamped as the refinement's rollouts clamp it ([`RefineProblem::clamp`]), the sub-steps
    /// those of `req` (the MPC's: [`FAST`]; the tests': smoothed): the states at the step
    /// boundaries (the start first) and the commands applied, as the refinement's rollouts give
    /// them, with the velocities and sub-steps; `None` when a sub-step fails.
    pub fn rollout(
        &mut self,
        p: &RefineProblem<'_>,
        q0: &[f64],
        v0: &[f64],
        r0: &[f64],
        commands: &[Vec<f64>],
        req: &StepRequest,
    ) -> Option<(Rollout, MomentumRollout)> {
        let (no, nvo) = (self.sim.model().n_u_obj, self.sim.model().n_v_obj);
        let n = self.substeps;
        let mut states = vec![q0.to_vec()];
        let mut applied = Vec::with_capacity(commands.len());
        let mut x =
            MomentumRollout { vels: vec![v0[..nvo].to_vec()], subs: Vec::with_capacity(commands.len() * n) };
        let (mut q, mut v, mut r_prev) = (q0.to_vec(), v0[..nvo].to_vec(), r0.to_vec());
        for u in commands {
            let u = p.clamp(u, &q[no..]);
            for s in 1..=n {
                let f = s as f64 / n as f64;
                let r: Vec<f64> = r_prev.iter().zip(&u).map(|(a, b)| a + f * (b - a)).collect();
                self.carry(&q, &v);
                self.sim.step_into(&q, &r, req, &mut self.out).ok()?;
                if !self.out.status().is_ok() || self.out.q_next.iter().any(|x| !x.is_finite()) {
                    return None;
                }
                x.subs.push((q.clone(), v.clone(), r));
                q.clone_from(&self.out.q_next);
                v.copy_from_slice(&self.out.v[..nvo]);
            }
            states.push(q.clone());
            x.vels.push(v.clone());
            r_prev.clone_from(&u);
            applied.push(u);
        }
        Some(((states, applied), x))
    }

    /// The rollout's sensitivities to its commands (see [`MomentumSensitivities`]); `None` when a
    /// smoothed sub-step fails.
    pub fn sensitivities(&mut self, x: &MomentumRollout) -> Option<MomentumSensitivities> {
        let m = self.sim.model();
        let (nq, nv, nvo, na, no) = (m.n_q, m.n_v, m.n_v_obj, m.n_a, m.n_u_obj);
        let n = self.substeps;
        let t = x.subs.len() / n;
        let cols = t * na;
        let dt = self.sim.settings().h;
        let req = StepRequest::smoothed(self.kappa, Gradients::B);
        let mut sq = DenseMat::zeros(nq, cols);
        let mut sv = DenseMat::zeros(nvo, cols);
        let mut objects = Vec::with_capacity(t);
        let (mut dq, mut dw, mut col) = (vec![0.0; nq], vec![0.0; nv], vec![0.0; nq]);
        for (i, (q, v, r)) in x.subs.iter().enumerate() {
            let (k, s) = (i / n, i % n + 1);
            self.carry(q, v);
            self.sim.step_into(q, r, &req, &mut self.out).ok()?;
            if !self.out.status().is_ok() {
                return None;
            }
            let w = self.out.v.clone();
            let g = self.sim.velocity_gradients(q, r, self.kappa);
            let dv = self.velocity_change(&g, &sq, &sv, k, s as f64 / n as f64, cols);
            let mut next = DenseMat::zeros(nq, cols);
            for c in 0..cols {
                for (d, row) in dq.iter_mut().zip(0..nq) {
                    *d = sq.at(row, c);
                }
                for (d, row) in dw.iter_mut().zip(0..nv) {
                    *d = dv.at(row, c);
                }
                self.sim.model().integrate_derivative(q, &w, &dq, &dw, dt, &mut col);
                for (row, d) in col.iter().enumerate() {
                    *next.at_mut(row, c) = *d;
                }
                for row in 0..nvo {
                    *sv.at_mut(row, c) = dv.at(row, c);
                }
            }
            sq = next;
            if s == n {
                objects.push(sq.data[..no * cols].to_vec());
            }
        }
        Some(MomentumSensitivities { objects, velocity: sv.data })
    }

    /// `dw/dU = dw/dq S_q + dw/dp M_u S_v + dw/dr dr/dU` at sub-step `s / n = f` of trajectory step
    /// `k` (the reference there is `(1 - f) u_{k-1} + f u_k`, with `u_{-1}` the fixed reference).
    fn velocity_change(
        &self,
        g: &VelocityGradients,
        sq: &DenseMat,
        sv: &DenseMat,
        k: usize,
        f: f64,
        cols: usize,
    ) -> DenseMat {
        let m = self.sim.model();
        let (nv, nvo, na) = (m.n_v, m.n_v_obj, m.n_a);
        let mut msv = DenseMat::zeros(nvo, cols);
        for i in 0..nvo {
            for l in 0..nvo {
                let mil = self.mass[i * nvo + l];
                if mil != 0.0 {
                    for c in 0..cols {
                        *msv.at_mut(i, c) += mil * sv.at(l, c);
                    }
                }
            }
        }
        let mut out = DenseMat::zeros(nv, cols);
        for i in 0..nv {
            let row = &mut out.data[i * cols..(i + 1) * cols];
            for (l, &a) in g.dq.row(i).iter().enumerate().filter(|(_, a)| **a != 0.0) {
                for (o, s) in row.iter_mut().zip(sq.row(l)) {
                    *o += a * s;
                }
            }
            for (l, &a) in g.dp.row(i).iter().enumerate().filter(|(_, a)| **a != 0.0) {
                for (o, s) in row.iter_mut().zip(msv.row(l)) {
                    *o += a * s;
                }
            }
            for d in 0..na {
                let a = g.du.at(i, d);
                row[k * na + d] += f * a;
                if k > 0 {
                    row[(k - 1) * na + d] += (1.0 - f) * a;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::Task;

    /// The sensitivities against central differences of smoothed rollouts (the same `kappa`), on
    /// the Allegro ball from its start grasp moving with a velocity.
    #[test]
    fn sensitivities_match_finite_differences() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/allegro_hand_ball.toml");
        let task = Task::load(&path).unwrap();
        let mut true_mass = task.model.clone();
        true_mass.unactuated_mass_scale = None;
        let goal = task.goal_cost(&task.query.goal.clone());
        let problem = task.refine_problem(&goal);
        let kappa = 100.0;
        let mut m = MomentumModel::new(&true_mass, &task.dynamics, 3, kappa);
        let (no, na) = (true_mass.n_u_obj, true_mass.n_a);
        let q0 = task.query.start.clone();
        let v0 = [0.1, -0.2, 0.05, 0.01, 0.02, -0.01];
        let r0: Vec<f64> = q0[no..].iter().map(|x| x + 0.01).collect();
        let u: Vec<Vec<f64>> = (0..2)
            .map(|k| {
                q0[no..].iter().enumerate().map(|(d, x)| x + 0.03 * ((d + k) % 3) as f64 - 0.02).collect()
            })
            .collect();
        let req = StepRequest::smoothed(kappa, Gradients::None);
        let ((_, applied), x) = m.rollout(&problem, &q0, &v0, &r0, &u, &req).unwrap();
        let sens = m.sensitivities(&x).unwrap();
        let cols = u.len() * na;
        let eps = 1e-6;
        let mut worst: f64 = 0.0;
        for c in [0, 5, na + 3, 2 * na - 1] {
            let (k, d) = (c / na, c % na);
            let mut up = applied.clone();
            let mut um = applied.clone();
            up[k][d] += eps;
            um[k][d] -= eps;
            let ((sp, _), xp) = m.rollout(&problem, &q0, &v0, &r0, &up, &req).unwrap();
            let ((sm, _), xm) = m.rollout(&problem, &q0, &v0, &r0, &um, &req).unwrap();
            for step in 0..u.len() {
                for i in 0..no {
                    let fd = (sp[step + 1][i] - sm[step + 1][i]) / (2.0 * eps);
                    let an = sens.objects[step][i * cols + c];
                    worst = worst.max((fd - an).abs() / (1.0 + fd.abs()));
                }
            }
            for i in 0..true_mass.n_v_obj {
                let fd = (xp.vels[u.len()][i] - xm.vels[u.len()][i]) / (2.0 * eps);
                let an = sens.velocity[i * cols + c];
                worst = worst.max((fd - an).abs() / (1.0 + fd.abs()));
            }
        }
        assert!(sens.velocity.iter().any(|d| d.abs() > 0.1), "the commands move the ball");
        assert!(worst < 1e-4, "worst relative error {worst}");
    }
}
