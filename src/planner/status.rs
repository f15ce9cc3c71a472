//! How a planning run ended: a status, not an error.

use crate::model::named_enum;

named_enum! {
    /// The outcome of a planning run.
    pub enum PlanStatus ("plan status") {
        /// A node within the goal tolerance was found.
        Reached = "reached",
        /// The tree reached the node limit.
        NodeLimit = "node_limit",
        /// The iteration limit was reached.
        IterationLimit = "iteration_limit",
        /// The wall-time limit was reached.
        TimeLimit = "time_limit",
        /// Stopped from outside (Ctrl-C).
        Interrupted = "interrupted",
        /// The start configuration penetrates, or is outside the joint limits or the object bounds
        /// ([`super::check_start`]).
        InvalidStart = "invalid_start",
    }
}
