//! The global planner: an RRT over full states in the style of Pang et al. (T-RO 2023), whose
//! regrasps call the goal-conditioned contact sampler. Abstractions are kept apart from the
//! algorithm: nodes and their reachability metric, the nearest-node index, the regrasp
//! strategies, and the RRT loop, which returns a [`PlanStatus`] and feeds a [`PlanObserver`].

mod failure;
mod nearest;
mod node;
mod packing;
mod path;
mod problem;
mod regrasp;
mod rrt;
mod settings;
mod start;
mod status;

pub use failure::{PlanFailure, PlanFailures};
pub use nearest::NearestIndex;
pub use node::{Edge, Node, Reachability};
pub use packing::{PACKING_RADIUS, PACKING_SAMPLES, packing_metric, packing_ratio};
pub use path::collapse_regrasps;
pub use problem::PlanProblem;
pub use regrasp::Regrasper;
pub use rrt::{Iteration, NEAREST_TIMING_NODES, NearestTiming, PlanObserver, PlanResult, plan};
pub use settings::{NearestMetric, PlannerSettings, RegraspMode, RolloutMode};
pub use start::check_start;
pub use status::PlanStatus;
