//! # contactplan
//!
//! Planning contact-rich robot manipulation: quasi-dynamic contact dynamics with exact and
//! log-barrier-smoothed steps and their gradients, a goal-conditioned contact sampler, and a
//! global RRT planner in the style of Pang et al. (T-RO 2023).
//!
//! Layers, each importing only those below it: [`math`] -> [`model`] (bodies, joints, shapes) ->
//! [`geometry`] (signed distances) -> [`dynamics`] (steps, gradients) -> [`task`] (task files)
//! -> CLI.

#![warn(missing_docs)]
// Index loops read like the formulas they implement in the numerical kernels.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod dynamics;
pub mod geometry;
pub mod math;
pub mod model;
pub mod plot;
pub mod task;
