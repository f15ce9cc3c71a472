//! Outcomes of a step: numerical results are statuses, not errors.

use serde::{Deserialize, Serialize};

/// How a step's solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepStatus {
    /// Converged to the requested tolerance.
    Solved,
    /// Converged to reduced accuracy (Clarabel's `AlmostSolved`); the result is usable.
    AlmostSolved,
    /// Hit the iteration limit; the result is the last iterate.
    IterationLimit,
    /// No (strictly) feasible velocity: the start penetrates in a way one step cannot resolve.
    Infeasible,
    /// A factorization or line search failed, or a value became non-finite.
    NumericalError,
}

impl StepStatus {
    /// Whether the result can be used (solved, possibly to reduced accuracy).
    pub fn is_ok(&self) -> bool {
        matches!(self, StepStatus::Solved | StepStatus::AlmostSolved)
    }
    /// The snake-case name used in JSON output.
    pub fn as_str(&self) -> &'static str {
        match self {
            StepStatus::Solved => "solved",
            StepStatus::AlmostSolved => "almost_solved",
            StepStatus::IterationLimit => "iteration_limit",
            StepStatus::Infeasible => "infeasible",
            StepStatus::NumericalError => "numerical_error",
        }
    }
}

impl std::fmt::Display for StepStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
