//! One quasi-dynamic step, exact or smoothed, with contact forces and the gradients `A`, `B`.

use super::constraints::Constraints;
use super::dense_qp::{self, QpWorkspace};
use super::dense_socp::{self, SocpWorkspace};
use super::exact_clarabel;
use super::friction::Cone;
use super::gradient_a::{self, DualWorkspace, Solved};
use super::problem::{CostMatrix, fill_tau};
use super::settings::{DynamicsSettings, ExactSolver};
use super::smoothed::{self, BarrierData, NewtonWorkspace};
use super::status::StepStatus;
use crate::math::{DenseMat, LANES, cholesky_solve_in_place, dot};
use crate::model::Model;

/// Which problem a step solves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// The exact (non-smooth) contact step.
    Exact,
    /// The log-barrier smoothed step with weight `kappa` (> 0).
    Smoothed {
        /// Barrier weight (velocity units).
        kappa: f64,
    },
}

/// Which gradients a smoothed step computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Gradients {
    /// None.
    None,
    /// `B = dq+/du` only (one back-substitution per robot coordinate).
    B,
    /// `A = dq+/dq` and `B`.
    AB,
    /// `B` and the robot columns of `A` only (`dq+/dq_a`, an `n_q x n_a` matrix in
    /// [`StepOutput::a`]): what the analytic contact sampler needs, at a fraction of the cost.
    ActuatedAB,
}

/// What to compute.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRequest {
    /// Exact or smoothed.
    pub mode: Mode,
    /// Gradients (smoothed steps only).
    pub gradients: Gradients,
    /// Whether to fill [`StepOutput::contacts`].
    pub contacts: bool,
    /// Exact steps only: a faster solve of the same problem, for searches that replay what they
    /// keep without it. Pyramid rows are solved by constraint generation, on the contacts that
    /// the solution needs (as the cone step always is), and every solve stops at the relative
    /// tolerance `dynamics.exact_tol.max(FAST_TOL)` (`FAST_TOL` = 1e-9). The next state agrees
    /// with the exact step's to about that tolerance, not bit for bit; with many pairs in range
    /// (the planar hand: 51 contacts, 1 to 3 of them active) it is several times faster. Off by
    /// default (the planner's steps); the refinement's optimization turns it on.
    pub fast: bool,
}

impl StepRequest {
    /// A smoothed step with the given gradients and no contact report.
    pub fn smoothed(kappa: f64, gradients: Gradients) -> Self {
        StepRequest { mode: Mode::Smoothed { kappa }, gradients, contacts: false, fast: false }
    }
    /// An exact step without contact report.
    pub fn exact() -> Self {
        StepRequest { mode: Mode::Exact, gradients: Gradients::None, contacts: false, fast: false }
    }
}

/// One contact of a step's report.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactReport {
    /// Index of the pair in `Model::pairs`.
    pub pair: usize,
    /// Signed distance at the start of the step (m).
    pub phi: f64,
    /// Unit normal from B to A (world).
    pub normal: [f64; 3],
    /// Contact force on A from B (N, world; impulse / h).
    pub force: [f64; 3],
    /// Witness point on A (world).
    pub p_a: [f64; 3],
    /// Witness point on B (world).
    pub p_b: [f64; 3],
}

/// The derivatives of a smoothed step's velocity solution `v*` ([`Simulator::velocity_gradients`]).
#[derive(Clone, Debug)]
pub struct VelocityGradients {
    /// `dv*/dq` (`n_v x n_q`).
    pub dq: DenseMat,
    /// `dv*/du` (`n_v x n_a`).
    pub du: DenseMat,
    /// `dv*/dp` (`n_v x n_v_obj`), the momentum carried in.
    pub dp: DenseMat,
}

/// Result of a step (buffers reused by [`Simulator::step_into`]).
#[derive(Clone, Debug, Default)]
pub struct StepOutput {
    /// Next configuration (length `n_q`).
    pub q_next: Vec<f64>,
    /// Velocity solution (length `n_v`).
    pub v: Vec<f64>,
    /// How the solve ended.
    pub status: Option<StepStatus>,
    /// Newton or interior-point iterations (phase 1 not included).
    pub iterations: usize,
    /// Contacts (when requested).
    pub contacts: Vec<ContactReport>,
    /// `A = dq+/dq` (`n_q x n_q`), or its robot columns (`n_q x n_a`) for
    /// [`Gradients::ActuatedAB`], when requested.
    pub a: Option<DenseMat>,
    /// `B = dq+/du` (`n_q x n_a`), when requested.
    pub b: Option<DenseMat>,
}

impl StepOutput {
    /// The status (a finished step always has one).
    pub fn status(&self) -> StepStatus {
        self.status.unwrap_or(StepStatus::NumericalError)
    }
}

/// Bad arguments to a step (wrong lengths, non-finite values, unsupported requests).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {reason}")]
pub struct StepInputError {
    /// Argument name (`q`, `u`, `kappa`, ...).
    pub field: String,
    /// Its value.
    pub value: String,
    /// What is wrong.
    pub reason: String,
}

fn input_error(field: &str, value: impl std::fmt::Debug, reason: impl Into<String>) -> StepInputError {
    StepInputError { field: field.into(), value: format!("{value:?}"), reason: reason.into() }
}

/// Checks that `q`, `u` have the model's lengths and finite values.
pub fn check_inputs(model: &Model, q: &[f64], u: &[f64]) -> Result<(), StepInputError> {
    if q.len() != model.n_q {
        return Err(input_error(
            "q",
            q,
            format!(
                "expected {} values ({}), got {}",
                model.n_q,
                model.coordinate_names().join(", "),
                q.len()
            ),
        ));
    }
    if u.len() != model.n_a {
        return Err(input_error(
            "u",
            u,
            format!("expected {} values (one per robot coordinate), got {}", model.n_a, u.len()),
        ));
    }
    if !q.iter().all(|x| x.is_finite()) {
        return Err(input_error("q", q, "every value must be finite"));
    }
    if !u.iter().all(|x| x.is_finite()) {
        return Err(input_error("u", u, "every value must be finite"));
    }
    Ok(())
}

/// Steps one model; owns all the buffers so repeated steps do not allocate. One per thread.
#[derive(Clone, Debug)]
pub struct Simulator<'m> {
    model: &'m Model,
    settings: DynamicsSettings,
    cost: CostMatrix,
    cons: Constraints<f64>,
    dual2: DualWorkspace<2>,
    dual4: DualWorkspace<4>,
    dual8: DualWorkspace<8>,
    bar: BarrierData,
    newton: NewtonWorkspace,
    qp: QpWorkspace,
    socp: SocpWorkspace,
    tau: Vec<f64>,
    lambda: Vec<f64>,
    s: Vec<f64>,
    col: Vec<f64>,
    /// The object mass matrix at the step's `q` and its frames (models whose mass matrix
    /// turns with the object only).
    mass: Vec<f64>,
    mass_frames: crate::model::Frames<f64>,
    /// The object force at the step's `q` (models whose object forces vary).
    force: Vec<f64>,
    /// Phase-1 rows of the pyramids inscribed in the cones.
    p1_g: DenseMat,
    p1_c: Vec<f64>,
    p1_pattern: super::problem::RowPattern,
    /// The rows of the contacts in the current constraint-generation round.
    sub: SubRows,
    /// The object's generalized momentum carried into every step (`n_v_obj`; empty: none, the
    /// quasi-dynamic step).
    momentum: Vec<f64>,
}

/// The solver tolerance of a [`StepRequest::fast`] exact step (relative; the settings' tighter
/// `exact_tol` otherwise).
pub const FAST_TOL: f64 = 1e-9;

/// Constraint-generation rounds of phase 1 before it takes every contact at once.
const PHASE1_ROUNDS: usize = 3;

/// Constraint-generation rounds of the exact cone step before it solves the whole problem.
const SUBSET_ROUNDS: usize = 4;

/// Rows of a subset of the contacts (phase 1, the exact cone step).
#[derive(Clone, Debug, Default)]
struct SubRows {
    g: DenseMat,
    c: Vec<f64>,
    pattern: super::problem::RowPattern,
}

/// The rows (`per` per contact) and offsets of the contacts marked `active` into `out`, with the
/// pattern from each contact's columns.
fn gather_rows<'a>(
    g: &DenseMat,
    c: &[f64],
    per: usize,
    active: &[bool],
    cols: impl Iterator<Item = &'a [usize]>,
    out: &mut SubRows,
) {
    out.g.reset(0, g.cols);
    out.c.clear();
    for (k, _) in active.iter().enumerate().filter(|(_, a)| **a) {
        for r in k * per..(k + 1) * per {
            out.g.data.extend_from_slice(g.row(r));
            out.g.rows += 1;
            out.c.push(c[r]);
        }
    }
    out.pattern.rebuild(cols.zip(active).filter(|(_, a)| **a).map(|(c, _)| c), per);
}

impl<'m> Simulator<'m> {
    /// A simulator for `model` with validated `settings`.
    pub fn new(model: &'m Model, settings: DynamicsSettings) -> Self {
        let cost = CostMatrix::new(model, settings.h);
        Simulator {
            model,
            settings,
            cost,
            cons: Constraints::default(),
            dual2: DualWorkspace::default(),
            dual4: DualWorkspace::default(),
            dual8: DualWorkspace::default(),
            bar: BarrierData::default(),
            newton: NewtonWorkspace::default(),
            qp: QpWorkspace::default(),
            socp: SocpWorkspace::default(),
            tau: Vec::new(),
            lambda: Vec::new(),
            s: Vec::new(),
            col: Vec::new(),
            mass: Vec::new(),
            mass_frames: Default::default(),
            force: Vec::new(),
            p1_g: DenseMat::zeros(0, 0),
            p1_c: Vec::new(),
            p1_pattern: Default::default(),
            sub: SubRows::default(),
            momentum: Vec::new(),
        }
    }

    /// Carries the object's generalized momentum `p = M_u v0` (`n_v_obj` values: kg m/s, kg m^2/s
    /// in the object's velocity coordinates) into the following steps: the cost's linear term
    /// becomes `tau_u + p`, so a step with the true object mass (no `unactuated_mass_scale`) is
    /// the semi-implicit Euler step of the object at `dt = h` with the robot quasi-static (its
    /// joints the task's springs). `None` clears it (the quasi-dynamic step). `A` and `B` are the
    /// derivatives at fixed `p`; [`Simulator::velocity_gradients`] gives `dv*/dp`.
    pub fn set_momentum(&mut self, p: Option<&[f64]>) {
        self.momentum.clear();
        if let Some(p) = p {
            assert_eq!(p.len(), self.model.n_v_obj, "momentum has n_v_obj entries");
            self.momentum.extend_from_slice(p);
        }
    }

    /// The model.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// The settings.
    pub fn settings(&self) -> &DynamicsSettings {
        &self.settings
    }

    /// One step from `q` under command `u`.
    pub fn step(&mut self, q: &[f64], u: &[f64], req: &StepRequest) -> Result<StepOutput, StepInputError> {
        let mut out = StepOutput::default();
        self.step_into(q, u, req, &mut out)?;
        Ok(out)
    }

    /// One step into `out`, reusing its buffers.
    pub fn step_into(
        &mut self,
        q: &[f64],
        u: &[f64],
        req: &StepRequest,
        out: &mut StepOutput,
    ) -> Result<(), StepInputError> {
        self.step_into_from(q, u, req, None, out)
    }

    /// One step into `out`; a smoothed step starts Newton from `warm` (typically the previous
    /// solution of a nearby state) when it is strictly feasible, else from zero or phase 1. The
    /// result is the same solution to the Newton tolerance, in fewer iterations.
    pub fn step_into_from(
        &mut self,
        q: &[f64],
        u: &[f64],
        req: &StepRequest,
        warm: Option<&[f64]>,
        out: &mut StepOutput,
    ) -> Result<(), StepInputError> {
        check_inputs(self.model, q, u)?;
        if let Mode::Smoothed { kappa } = req.mode {
            if !(kappa.is_finite() && kappa > 0.0) {
                return Err(input_error("kappa", kappa, "must be finite and > 0"));
            }
        } else if req.gradients != Gradients::None {
            return Err(input_error(
                "gradients",
                req.gradients,
                "A and B are computed for the smoothed step (mode smoothed)",
            ));
        }
        if self.model.mass_varies() {
            self.model.object_mass_matrix_at(q, &mut self.mass_frames, &mut self.mass);
            self.cost.set_mass(self.model, &self.mass, self.settings.h);
        }
        fill_tau(self.model, self.settings.h, q, u, &mut self.tau);
        if self.model.object_force_varies() {
            self.object_force(q);
        }
        for (t, p) in self.tau.iter_mut().zip(&self.momentum) {
            *t += p;
        }
        self.build_rows(q);
        out.a = None;
        out.b = None;
        out.contacts.clear();
        let (status, iterations) = match req.mode {
            Mode::Exact => self.exact(req.fast),
            Mode::Smoothed { kappa } => self.smoothed(kappa, warm),
        };
        out.status = Some(status);
        out.iterations = iterations;
        out.v.clear();
        out.v.extend_from_slice(match req.mode {
            Mode::Exact => &self.qp.v,
            Mode::Smoothed { .. } => &self.newton.v,
        });
        out.q_next.clear();
        out.q_next.resize(self.model.n_q, 0.0);
        self.model.integrate(q, &out.v, self.settings.h, &mut out.q_next);
        if !out.q_next.iter().all(|x| x.is_finite()) {
            out.status = Some(StepStatus::NumericalError);
            out.q_next.copy_from_slice(q);
        }
        if let Mode::Smoothed { kappa } = req.mode {
            if status.is_ok() && (req.gradients != Gradients::None || req.contacts) {
                self.barrier_impulses(kappa);
            }
            if status.is_ok() && req.gradients != Gradients::None {
                if !smoothed::hessian_factor(&self.cost, &self.tau, kappa, &self.bar, &mut self.newton) {
                    out.status = Some(StepStatus::NumericalError);
                } else {
                    out.b = Some(self.gradient_b(q, kappa));
                    let m = self.model;
                    match req.gradients {
                        Gradients::AB => out.a = Some(self.gradient_a(q, u, kappa, 0..m.n_q)),
                        Gradients::ActuatedAB => out.a = Some(self.gradient_a(q, u, kappa, m.n_u_obj..m.n_q)),
                        _ => {}
                    }
                }
            }
        }
        if req.contacts {
            self.report_contacts(out);
        }
        Ok(())
    }

    /// Replaces the object part of `tau` by `h tau_u_ext(q)` (gravity at `q`, springs).
    fn object_force(&mut self, q: &[f64]) {
        let m = self.model;
        if !m.mass_varies() {
            m.frames_into(q, &mut self.mass_frames);
        }
        m.object_force_at(q, &self.mass_frames, &mut self.force);
        for (t, f) in self.tau.iter_mut().zip(&self.force) {
            *t = self.settings.h * f;
        }
    }

    /// The contact constraints at `q` for the time step `settings.h`, as the solvers' rows.
    fn build_rows(&mut self, q: &[f64]) {
        let s = &self.settings;
        self.cons.build(self.model, s.friction_cone, s.n_d, s.h, q);
        self.bar.g.reset(0, self.model.n_v);
        self.bar.g.data.extend_from_slice(&self.cons.rows);
        self.bar.g.rows = self.cons.n_rows();
        self.bar.c.clear();
        self.bar.c.extend_from_slice(&self.cons.offsets);
        self.bar.cone = self.cons.friction.constraint_cone();
        let model = self.model;
        let cons = &self.cons;
        self.bar
            .pattern
            .rebuild((0..cons.n_blocks()).map(|k| cons.block_columns(model, k)), cons.rows_per_contact());
        if model.support.is_some() {
            let sup = &mut self.bar.support;
            super::support::build(model, self.cons.frames(), s.h, &mut sup.rows.data, &mut sup.a);
            sup.rows.rows = 2 * sup.a.len();
            sup.rows.cols = model.n_v;
        }
    }

    /// The exact contact step of a caller's cost: `min 1/2 v'Qv - tau'v` with `cost` (`Q` and its
    /// factor) and `tau` given, under the contact constraints at `q` for the time step
    /// `settings.h` (the second-order simulator's `dt`). Fills `out.v`, `out.status`,
    /// `out.iterations` and, with `contacts`, `out.contacts` (forces = impulses / `settings.h`);
    /// `out.q_next` and the gradients are left to the caller. `cost` is borrowed for the solve
    /// and handed back unchanged. The offsets of penetrating contacts are scaled by `recovery`
    /// (in (0, 1]: 1 pushes a penetration out within one step).
    pub(crate) fn exact_with_cost(
        &mut self,
        q: &[f64],
        cost: &mut CostMatrix,
        tau: &[f64],
        contacts: bool,
        recovery: f64,
        out: &mut StepOutput,
    ) {
        self.build_rows(q);
        let per = self.cons.rows_per_contact();
        for k in 0..self.cons.n_blocks() {
            if self.cons.block_violated(k) {
                self.bar.c[k * per..(k + 1) * per].iter_mut().for_each(|x| *x *= recovery);
            }
        }
        std::mem::swap(&mut self.cost, cost);
        self.tau.clear();
        self.tau.extend_from_slice(tau);
        let (status, iterations) = self.exact(false);
        std::mem::swap(&mut self.cost, cost);
        out.status = Some(status);
        out.iterations = iterations;
        out.v.clear();
        out.v.extend_from_slice(&self.qp.v);
        out.a = None;
        out.b = None;
        out.contacts.clear();
        if contacts {
            self.report_contacts(out);
        }
    }

    fn exact(&mut self, fast: bool) -> (StepStatus, usize) {
        let dense = self.settings.exact_solver == ExactSolver::Dense;
        let tol = if fast { self.settings.exact_tol.max(FAST_TOL) } else { self.settings.exact_tol };
        if !self.bar.support.is_empty() {
            // Support friction: the epigraph variables need a solver for a semidefinite cost.
            let o = exact_clarabel::solve_with_support(
                &self.cost,
                &self.tau,
                &self.bar,
                tol,
                self.settings.exact_max_iterations,
            );
            self.qp.v = o.v;
            self.lambda = o.z;
            return (o.status, o.iterations);
        }
        let subsets = match self.bar.cone {
            Cone::Lorentz { dim } => dim <= dense_socp::MAX_DIM,
            Cone::Nonnegative => fast,
        };
        if dense
            && subsets
            && let Some(done) = self.exact_subset(tol)
        {
            return done;
        }
        let s = &self.settings;
        let use_dense = dense && self.bar.cone == Cone::Nonnegative;
        if use_dense || self.bar.g.rows == 0 {
            let o = dense_qp::solve(
                &self.cost,
                &self.tau,
                &self.bar.g,
                &self.bar.pattern,
                &self.bar.c,
                tol,
                s.exact_max_iterations,
                &mut self.qp,
            );
            if o.status.is_ok() {
                self.lambda.clear();
                self.lambda.extend_from_slice(&self.qp.lambda);
                return (o.status, o.iterations);
            }
        } else if let Cone::Lorentz { dim } = self.bar.cone
            && s.exact_solver == ExactSolver::Dense
            && dim <= dense_socp::MAX_DIM
        {
            let o = dense_socp::solve(
                &self.cost,
                &self.tau,
                &self.bar.g,
                &self.bar.pattern,
                &self.bar.c,
                dim,
                tol,
                s.exact_max_iterations,
                &mut self.socp,
            );
            if o.status.is_ok() {
                self.qp.v.clear();
                self.qp.v.extend_from_slice(&self.socp.v);
                self.lambda.clear();
                self.lambda.extend_from_slice(&self.socp.z);
                return (o.status, o.iterations);
            }
        }
        let o = exact_clarabel::solve(
            &self.cost,
            &self.tau,
            &self.bar.g,
            &self.bar.c,
            self.bar.cone,
            tol,
            s.exact_max_iterations,
        );
        self.qp.v = o.v;
        self.lambda = o.z;
        (o.status, o.iterations)
    }

    /// The exact step by constraint generation: the dense SOCP (or QP, for pyramid rows) on
    /// the contacts outside their cones at the unconstrained minimizer `Q^-1 tau`, adding the
    /// contacts its solution leaves outside (beyond the tolerance), at most [`SUBSET_ROUNDS`]
    /// rounds. A solution of a subset that every other contact admits is the solution of the
    /// whole problem (the objective is strictly convex); the other contacts' impulses are zero.
    /// `None`: the subsets did not settle (or a solve failed), solve the whole problem.
    fn exact_subset(&mut self, tol: f64) -> Option<(StepStatus, usize)> {
        let n_contacts = self.cons.n_blocks();
        let n = self.model.n_v;
        let cone = self.bar.cone;
        let per = self.cons.rows_per_contact();
        let (g, c) = (&self.bar.g, &self.bar.c);
        let row = |v: &[f64], r: usize| dot(g.row(r), v) + c[r];
        // How far inside its cone (or its pyramid's rows) contact `k` is at `v`.
        let slack = |v: &[f64], k: usize| match cone {
            Cone::Lorentz { .. } => {
                let t2: f64 = (1..per).map(|i| row(v, k * per + i).powi(2)).sum();
                row(v, k * per) - t2.sqrt()
            }
            Cone::Nonnegative => (0..per).map(|i| row(v, k * per + i)).fold(f64::INFINITY, f64::min),
        };
        let tol_abs = tol * (1.0 + dense_qp::inf_norm(c));
        let mut free = self.tau.clone();
        cholesky_solve_in_place(&self.cost.q_chol, n, &mut free);
        let mut active: Vec<bool> = (0..n_contacts).map(|k| slack(&free, k) <= 0.0).collect();
        let mut iterations = 0;
        for _ in 0..SUBSET_ROUNDS {
            let count = active.iter().filter(|a| **a).count();
            if count == n_contacts {
                return None;
            }
            let (model, cons) = (self.model, &self.cons);
            let cols = (0..n_contacts).map(|k| cons.block_columns(model, k));
            gather_rows(g, c, per, &active, cols, &mut self.sub);
            let s = &self.settings;
            let sub = &self.sub;
            let (status, its, v, z) = match cone {
                Cone::Lorentz { dim } => {
                    let o = dense_socp::solve(
                        &self.cost,
                        &self.tau,
                        &sub.g,
                        &sub.pattern,
                        &sub.c,
                        dim,
                        tol,
                        s.exact_max_iterations,
                        &mut self.socp,
                    );
                    (o.status, o.iterations, &self.socp.v, &self.socp.z)
                }
                Cone::Nonnegative => {
                    let o = dense_qp::solve(
                        &self.cost,
                        &self.tau,
                        &sub.g,
                        &sub.pattern,
                        &sub.c,
                        tol,
                        s.exact_max_iterations,
                        &mut self.qp,
                    );
                    (o.status, o.iterations, &self.qp.v, &self.qp.lambda)
                }
            };
            iterations += its;
            if !status.is_ok() {
                return None;
            }
            let mut added = false;
            for (k, a) in active.iter_mut().enumerate() {
                if !*a && slack(v, k) < -tol_abs {
                    *a = true;
                    added = true;
                }
            }
            if !added {
                // The QP left its solution in `self.qp.v` already.
                if let Cone::Lorentz { .. } = cone {
                    self.qp.v.clone_from(&self.socp.v);
                }
                self.lambda.clear();
                self.lambda.resize(g.rows, 0.0);
                let mut z = z.chunks_exact(per);
                for (k, _) in active.iter().enumerate().filter(|(_, a)| **a) {
                    let zk = z.next().expect("one block per active contact");
                    self.lambda[k * per..(k + 1) * per].copy_from_slice(zk);
                }
                return Some((status, iterations));
            }
        }
        None
    }

    fn smoothed(&mut self, kappa: f64, warm: Option<&[f64]>) -> (StepStatus, usize) {
        let n = self.model.n_v;
        let warm_ok = match warm {
            Some(w) if w.len() == n && w.iter().all(|x| x.is_finite()) => {
                smoothed::strictly_feasible(&self.bar, w, &mut self.newton.s)
            }
            _ => false,
        };
        self.newton.v.clear();
        let mut from_zero = false;
        match (warm_ok, warm) {
            (true, Some(w)) => self.newton.v.extend_from_slice(w),
            _ => {
                self.newton.v.resize(n, 0.0);
                from_zero = smoothed::strictly_feasible(&self.bar, &self.newton.v, &mut self.newton.s);
                if !from_zero && !self.phase1() {
                    return (StepStatus::Infeasible, 0);
                }
            }
        }
        let o = smoothed::newton(&self.cost, &self.tau, kappa, &self.bar, &self.settings, &mut self.newton);
        // `v = 0` can be feasible by a hair (a body resting on another at a gap of 1e-15 m: the
        // barrier's Hessian is then too ill-conditioned to factor). Start again from phase 1,
        // which keeps every contact in by the phase-1 margin.
        if from_zero && o.status == StepStatus::NumericalError && self.phase1() {
            let again =
                smoothed::newton(&self.cost, &self.tau, kappa, &self.bar, &self.settings, &mut self.newton);
            return (again.status, o.iterations + again.iterations);
        }
        (o.status, o.iterations)
    }

    /// Finds a strictly feasible start: the exact problem with every next signed distance pushed
    /// in by the phase-1 margin (tried at 1x, 1e-2x, 1e-4x the margin).
    ///
    /// Two economies, since any point strictly inside will do: the interior-point solve stops at
    /// its first iterate inside every row by a tenth of the margin, and it starts on the
    /// contacts that are not inside by the margin at `v = 0` (usually a few penetrating ones),
    /// adding the contacts its solution leaves outside (at most [`PHASE1_ROUNDS`] rounds; then
    /// all contacts at once).
    fn phase1(&mut self) -> bool {
        // For the cone, the dense QP over the inscribed pyramid `w0 >= +-w1 +- w2` (its feasible
        // points are strictly inside the cone once w0 is pushed in by the margin): our own dense
        // solver, with Clarabel on the cone itself only as a fallback.
        let pyramid = matches!(self.bar.cone, Cone::Lorentz { .. });
        if pyramid {
            self.inscribed_pyramid();
        }
        for shrink in [1.0, 1e-2, 1e-4] {
            let margin = self.settings.phase1_margin * shrink / self.settings.h;
            if self.phase1_dense(margin, pyramid) || (pyramid && self.phase1_cone(margin)) {
                return true;
            }
        }
        false
    }

    /// Phase 1 at `margin` (m/s) by the dense QP (over the inscribed pyramid when `pyramid`) on
    /// a growing set of contacts; `true` with a strictly feasible start in `self.newton.v`.
    fn phase1_dense(&mut self, margin: f64, pyramid: bool) -> bool {
        let friction = self.cons.friction;
        let n_contacts = self.cons.n_blocks();
        let s = &self.settings;
        // The rows (the inscribed pyramid's for the cone) and the margin of each.
        let (g, _, c0) = if pyramid {
            (&self.p1_g, &self.p1_pattern, &self.p1_c)
        } else {
            (&self.bar.g, &self.bar.pattern, &self.bar.c)
        };
        let per = g.rows.checked_div(n_contacts).unwrap_or(1);
        let row_margin: Vec<f64> = (0..g.rows)
            .map(|r| {
                let mu = self.cons.block_mu(r / per);
                margin * friction.phi_weight(mu, if pyramid { 0 } else { r % per })
            })
            .collect();
        let shifted: Vec<f64> = c0.iter().zip(&row_margin).map(|(c, m)| c - m).collect();
        let outside = |v: &[f64], k: usize, frac: f64| {
            (k * per..(k + 1) * per).any(|r| dot(g.row(r), v) + c0[r] < frac * row_margin[r])
        };
        let interior = |v: &[f64]| (0..n_contacts).all(|k| !outside(v, k, 0.1));
        // Start with the contacts outside at `v = 0` or at the unconstrained minimizer
        // `Q^-1 tau` (where the interior-point solve starts).
        let zero = vec![0.0; self.model.n_v];
        let mut free = self.tau.clone();
        cholesky_solve_in_place(&self.cost.q_chol, self.model.n_v, &mut free);
        let mut active: Vec<bool> =
            (0..n_contacts).map(|k| outside(&zero, k, 1.0) || outside(&free, k, 1.0)).collect();
        let mut found = false;
        for round in 0..=PHASE1_ROUNDS {
            if round == PHASE1_ROUNDS {
                active.iter_mut().for_each(|a| *a = true);
            }
            let (model, cons) = (self.model, &self.cons);
            let cols = (0..n_contacts).map(|k| cons.block_columns(model, k));
            gather_rows(g, &shifted, per, &active, cols, &mut self.sub);
            let sub = &self.sub;
            let o = dense_qp::solve_until(
                &self.cost,
                &self.tau,
                &sub.g,
                &sub.pattern,
                &sub.c,
                s.exact_tol.max(1e-8),
                s.exact_max_iterations,
                &mut self.qp,
                interior,
            );
            // Any strictly feasible point will do: the last iterate even when the solve
            // stopped short.
            let usable = o.status.is_ok()
                || o.status == StepStatus::NumericalError
                || o.status == StepStatus::IterationLimit;
            if !usable || !self.qp.v.iter().all(|x| x.is_finite()) {
                break;
            }
            if interior(&self.qp.v) {
                found = true;
                break;
            }
            let mut added = false;
            for (k, a) in active.iter_mut().enumerate() {
                if !*a && outside(&self.qp.v, k, 1.0) {
                    *a = true;
                    added = true;
                }
            }
            if !added && active.iter().all(|a| *a) {
                break;
            }
        }
        if found
            && self.qp.v.len() == self.model.n_v
            && smoothed::strictly_feasible(&self.bar, &self.qp.v, &mut self.newton.s)
        {
            self.newton.v.clone_from(&self.qp.v);
            return true;
        }
        false
    }

    /// Phase 1 at `margin` (m/s) by Clarabel on the cone itself (the fallback when the pyramid's
    /// dense QP found no start); `true` with a strictly feasible start in `self.newton.v`.
    fn phase1_cone(&mut self, margin: f64) -> bool {
        let friction = self.cons.friction;
        let rpc = friction.rows_per_contact();
        let s = &self.settings;
        let mut c = self.bar.c.clone();
        for k in 0..self.cons.n_blocks() {
            for r in 0..rpc {
                c[k * rpc + r] -= margin * friction.phi_weight(self.cons.block_mu(k), r);
            }
        }
        let o = exact_clarabel::solve(
            &self.cost,
            &self.tau,
            &self.bar.g,
            &c,
            self.bar.cone,
            s.exact_tol,
            s.exact_max_iterations,
        );
        if o.status.is_ok() && smoothed::strictly_feasible(&self.bar, &o.v, &mut self.newton.s) {
            self.newton.v = o.v;
            return true;
        }
        false
    }

    /// The rows `w0 + s1 w1 + s2 w2 >= 0` (every sign combination) of the pyramid inscribed in
    /// each contact's Lorentz cone, into `p1_g`, `p1_c`, `p1_pattern`.
    fn inscribed_pyramid(&mut self) {
        let rpc = self.cons.friction.rows_per_contact();
        let per = 1usize << (rpc - 1);
        let n = self.model.n_v;
        self.p1_g.reset(0, n);
        self.p1_c.clear();
        for k in 0..self.cons.n_blocks() {
            for signs in 0..per {
                let sign = |r: usize| if (signs >> (r - 1)) & 1 == 1 { -1.0 } else { 1.0 };
                let base = k * rpc;
                let mut off = self.bar.c[base];
                for r in 1..rpc {
                    off += sign(r) * self.bar.c[base + r];
                }
                self.p1_c.push(off);
                let start = self.p1_g.data.len();
                self.p1_g.data.extend_from_slice(self.bar.g.row(base));
                for r in 1..rpc {
                    let (sr, row) = (sign(r), self.bar.g.row(base + r));
                    for (x, y) in self.p1_g.data[start..].iter_mut().zip(row) {
                        *x += sr * y;
                    }
                }
                self.p1_g.rows += 1;
            }
        }
        let (model, cons) = (self.model, &self.cons);
        self.p1_pattern.rebuild((0..cons.n_blocks()).map(|k| cons.block_columns(model, k)), per);
    }

    /// Impulses per row of the smoothed solution (the barrier's, [`Cone::impulses`]).
    fn barrier_impulses(&mut self, kappa: f64) {
        self.s.clear();
        self.s.extend((0..self.bar.g.rows).map(|r| dot(self.bar.g.row(r), &self.newton.v) + self.bar.c[r]));
        self.bar.cone.impulses(&self.s, kappa, &mut self.lambda);
    }

    fn report_contacts(&self, out: &mut StepOutput) {
        let h = self.settings.h;
        let friction = &self.cons.friction;
        let rpc = friction.rows_per_contact();
        for (k, c) in self.cons.contacts.iter().enumerate() {
            let f = match self.lambda.get(k * rpc..(k + 1) * rpc) {
                Some(lam) => friction.force(&c.normal, &c.tangents, c.mu, lam, h),
                None => [0.0; 3],
            };
            out.contacts.push(ContactReport {
                pair: c.pair,
                phi: c.phi,
                normal: c.normal.re(),
                force: f,
                p_a: c.p_a.re(),
                p_b: c.p_b.re(),
            });
        }
    }

    /// `B = dq+/du`: `dv/du = kappa h H^-1[:, robot] K_a` (with `H` factored in the Newton
    /// workspace), mapped through the integration (`h dv/du = kappa h^2 H^-1 K_a` for scalar
    /// joints, and the quaternion update's derivative with its renormalization for ball joints).
    fn gradient_b(&mut self, q: &[f64], kappa: f64) -> DenseMat {
        let m = self.model;
        let (n, nu, h) = (m.n_v, m.n_v_obj, self.settings.h);
        let mut b = DenseMat::zeros(m.n_q, m.n_a);
        let zero = vec![0.0; m.n_q];
        let mut dq = vec![0.0; m.n_q];
        for k in 0..m.n_a {
            self.col.clear();
            self.col.resize(n, 0.0);
            self.col[nu + k] = 1.0;
            cholesky_solve_in_place(&self.newton.h, n, &mut self.col);
            if m.has_ball_joint() {
                // dv/du = kappa h H^-1[:, robot] K_a; dq+ = h dv for scalar joints.
                let scale = kappa * h * m.kp[k];
                self.col.iter_mut().for_each(|x| *x *= scale);
                m.integrate_derivative(q, &self.newton.v, &zero, &self.col, h, &mut dq);
                for (i, d) in dq.iter().enumerate() {
                    *b.at_mut(i, k) = *d;
                }
            } else {
                for i in 0..n {
                    *b.at_mut(i, k) = kappa * h * h * m.kp[k] * self.col[i];
                }
            }
        }
        b
    }

    /// The object rows of `h dv/du` (`n_v_obj x n_a`): how a command change moves the object in
    /// its tangent space (rotation vector and translation for a free body), from the last
    /// smoothed step's factored Hessian.
    pub fn object_velocity_gradient(&mut self, kappa: f64) -> DenseMat {
        let m = self.model;
        let (n, nu, h) = (m.n_v, m.n_v_obj, self.settings.h);
        let mut b = DenseMat::zeros(nu, m.n_a);
        for k in 0..m.n_a {
            self.col.clear();
            self.col.resize(n, 0.0);
            self.col[nu + k] = 1.0;
            cholesky_solve_in_place(&self.newton.h, n, &mut self.col);
            for i in 0..nu {
                *b.at_mut(i, k) = kappa * h * h * m.kp[k] * self.col[i];
            }
        }
        b
    }

    /// The derivatives of the last smoothed step's velocity solution `v*` (call after a smoothed
    /// step with gradients, at the same `q`, `u` and `kappa`): with respect to the configuration,
    /// the command and the momentum carried in ([`Simulator::set_momentum`]), at fixed momentum.
    pub fn velocity_gradients(&mut self, q: &[f64], u: &[f64], kappa: f64) -> VelocityGradients {
        let m = self.model;
        let (n, nu, h) = (m.n_v, m.n_v_obj, self.settings.h);
        let dq = self.gradient_columns(q, u, kappa, 0..m.n_q, true);
        let mut du = DenseMat::zeros(n, m.n_a);
        let mut dp = DenseMat::zeros(n, nu);
        for k in 0..nu + m.n_a {
            self.col.clear();
            self.col.resize(n, 0.0);
            self.col[k] = 1.0;
            cholesky_solve_in_place(&self.newton.h, n, &mut self.col);
            // d grad F / du_k = -kappa h Kp_k e_{robot k}; d grad F / dp_k = -kappa e_k.
            let (target, col, scale) =
                if k < nu { (&mut dp, k, kappa) } else { (&mut du, k - nu, kappa * h * m.kp[k - nu]) };
            for i in 0..n {
                *target.at_mut(i, col) = scale * self.col[i];
            }
        }
        VelocityGradients { dq, du, dp }
    }

    /// Columns `cols` of `A` (an `n_q x cols.len()` matrix), in passes of 2, 4 or 8 lanes.
    fn gradient_a(&mut self, q: &[f64], u: &[f64], kappa: f64, cols: std::ops::Range<usize>) -> DenseMat {
        self.gradient_columns(q, u, kappa, cols, false)
    }

    /// Columns `cols` of `A`, or with `velocity` of `dv*/dq` (`n_v` rows), in passes of 2, 4 or
    /// 8 lanes.
    fn gradient_columns(
        &mut self,
        q: &[f64],
        u: &[f64],
        kappa: f64,
        cols: std::ops::Range<usize>,
        velocity: bool,
    ) -> DenseMat {
        let m = self.model;
        let mut a = DenseMat::zeros(if velocity { m.n_v } else { m.n_q }, cols.len());
        let v = self.newton.v.clone();
        let p = Solved {
            model: m,
            settings: &self.settings,
            cost: &self.cost,
            h_factor: &self.newton.h,
            v: &v,
            q,
            u,
            kappa,
        };
        let mut start = cols.start;
        while start < cols.end {
            let left = cols.end - start;
            let lanes = left.min(LANES);
            match lanes {
                1 | 2 => gradient_a::columns(&p, &mut self.dual2, start, lanes, &mut a, cols.start, velocity),
                3 | 4 => gradient_a::columns(&p, &mut self.dual4, start, lanes, &mut a, cols.start, velocity),
                _ => gradient_a::columns(&p, &mut self.dual8, start, lanes, &mut a, cols.start, velocity),
            }
            start += lanes;
        }
        a
    }
}
