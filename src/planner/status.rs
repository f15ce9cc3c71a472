//! How a planning run ended: a status, not an error.

use serde::{Deserialize, Serialize};

/// The outcome of a planning run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// A node within the goal tolerance was found.
    Reached,
    /// The tree reached the node limit.
    NodeLimit,
    /// The iteration limit was reached.
    IterationLimit,
    /// The wall-time limit was reached.
    TimeLimit,
    /// Stopped from outside (Ctrl-C).
    Interrupted,
    /// The start configuration penetrates or is outside the joint limits.
    InvalidStart,
}

impl PlanStatus {
    /// The snake-case name used in JSON output.
    pub fn as_str(&self) -> &'static str {
        match self {
            PlanStatus::Reached => "reached",
            PlanStatus::NodeLimit => "node_limit",
            PlanStatus::IterationLimit => "iteration_limit",
            PlanStatus::TimeLimit => "time_limit",
            PlanStatus::Interrupted => "interrupted",
            PlanStatus::InvalidStart => "invalid_start",
        }
    }
}

impl std::fmt::Display for PlanStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
