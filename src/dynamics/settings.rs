//! Settings of the quasi-dynamic step (the task file's `[dynamics]` section).

use crate::model::{FieldError, check_positive};
use serde::{Deserialize, Serialize};

/// Friction cone model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrictionCone {
    /// Polyhedral cone with `n_d` rays (in a plane: `+t`, `-t`).
    Pyramid,
    /// Second-order (Lorentz) cone; equals the 2-ray pyramid in a plane.
    Icecream,
}

/// Which solver computes the exact step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ExactSolver {
    /// The dense primal-dual interior-point methods for these small problems (unconstrained
    /// minimizer tried first): the QP for the pyramid, the SOCP for the icecream cone; falling
    /// back to Clarabel if they do not converge.
    Dense,
    /// Clarabel on every step.
    Clarabel,
}

/// `[dynamics]`: the time step, the friction model and the solver tolerances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicsSettings {
    /// Time step `h` (s), > 0.
    pub h: f64,
    /// Friction cone: `pyramid` or `icecream`.
    pub friction_cone: FrictionCone,
    /// Number of pyramid rays per contact: exactly 2 in planar tasks, >= 3 in 3D.
    pub n_d: usize,
    /// Default log-barrier weight `kappa` of the smoothed step (velocity units, see DESIGN.md
    /// section 1), > 0. Larger is closer to the exact step; smaller smooths more.
    pub kappa: f64,
    /// Newton stopping tolerance on half the squared Newton decrement (`lambda^2 / 2`), > 0.
    pub newton_tol: f64,
    /// Newton iteration limit, >= 1.
    pub newton_max_iterations: usize,
    /// Armijo sufficient-decrease constant of the line search, in (0, 0.5).
    pub armijo: f64,
    /// Backtracking factor of the line search, in (0, 1).
    pub backtrack: f64,
    /// Strict-feasibility margin of phase 1 (m): when the start penetrates, the smoothed step
    /// starts from a velocity whose next signed distances are at least this, > 0.
    pub phase1_margin: f64,
    /// Solver of the exact step: `dense` or `clarabel`.
    pub exact_solver: ExactSolver,
    /// Relative tolerance of the exact-step solvers (primal, dual residuals and gap), in (0, 1e-4].
    pub exact_tol: f64,
    /// Iteration limit of the exact-step solvers, >= 1.
    pub exact_max_iterations: usize,
    /// `[dynamics.second_order]`: the second-order simulator that executes plans
    /// (`contactplan execute`); the planner and the sampler use the quasi-dynamic step.
    pub second_order: super::SecondOrderSettings,
    /// `[dynamics.gap_rule]`: when given, the planner's extensions reject steps in which a
    /// contact pushes across a gap at the next state (see [`super::GapRule`]; the sampler and the
    /// refinement do not apply it); default none (off).
    pub gap_rule: Option<super::GapRule>,
    /// Whether the planner's extensions keep every robot joint's settled torque
    /// `Kp |u - q_a+|` within its effort limit (joints with an `effort`, from the model files or
    /// the TOML joints; see [`super::effort_violation`]). Default false.
    pub effort_rule: bool,
}

impl Default for DynamicsSettings {
    fn default() -> Self {
        DynamicsSettings {
            h: 0.1,
            friction_cone: FrictionCone::Pyramid,
            n_d: 2,
            kappa: 100.0,
            newton_tol: 1e-12,
            newton_max_iterations: 100,
            armijo: 0.01,
            backtrack: 0.5,
            phase1_margin: 1e-4,
            exact_solver: ExactSolver::Dense,
            exact_tol: 1e-12,
            exact_max_iterations: 100,
            second_order: super::SecondOrderSettings::default(),
            gap_rule: None,
            effort_rule: false,
        }
    }
}

impl DynamicsSettings {
    /// Checks every field's range; `planar` says whether the task is planar.
    pub fn validate(&self, planar: bool) -> Result<(), FieldError> {
        check_positive("dynamics.h", self.h)?;
        check_positive("dynamics.kappa", self.kappa)?;
        check_positive("dynamics.newton_tol", self.newton_tol)?;
        check_positive("dynamics.phase1_margin", self.phase1_margin)?;
        if planar && self.n_d != 2 {
            return Err(FieldError::new(
                "dynamics.n_d",
                self.n_d,
                "planar tasks use exactly 2 friction rays (+t, -t)",
            ));
        }
        if !planar && self.friction_cone == FrictionCone::Pyramid && self.n_d < 3 {
            return Err(FieldError::new("dynamics.n_d", self.n_d, "3D pyramids need at least 3 rays"));
        }
        if self.newton_max_iterations == 0 {
            return Err(FieldError::new("dynamics.newton_max_iterations", 0, "must be >= 1"));
        }
        if self.exact_max_iterations == 0 {
            return Err(FieldError::new("dynamics.exact_max_iterations", 0, "must be >= 1"));
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return Err(FieldError::new("dynamics.armijo", self.armijo, "must be in (0, 0.5)"));
        }
        if !(self.backtrack > 0.0 && self.backtrack < 1.0) {
            return Err(FieldError::new("dynamics.backtrack", self.backtrack, "must be in (0, 1)"));
        }
        if let Some(r) = &self.gap_rule {
            r.validate("dynamics.gap_rule")?;
        }
        if !(self.exact_tol > 0.0 && self.exact_tol <= 1e-4) {
            return Err(FieldError::new("dynamics.exact_tol", self.exact_tol, "must be in (0, 1e-4]"));
        }
        Ok(())
    }
}
