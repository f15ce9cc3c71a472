//! # contactplan
//!
//! Planning contact-rich robot manipulation: quasi-dynamic contact dynamics with exact and
//! log-barrier-smoothed steps and their gradients, a goal-conditioned contact sampler, and a
//! global RRT planner in the style of Pang et al. (T-RO 2023).
//!
//! Layers, each importing only those below it: [`math`] -> [`model`] (bodies, joints, shapes) ->
//! [`geometry`] (signed distances) -> [`dynamics`] (steps, gradients) -> [`sampler`] (contact
//! sampling) and [`trajopt`] (the one-step capped command, the n-best metric) -> [`planner`]
//! (the RRT) -> [`trajectory`] (robot-ready export of paths) -> [`task`] (task files) ->
//! [`execute`] (plans run in second-order dynamics) -> CLI. [`log`] (MCAP for Foxglove) and
//! [`plot`] (PNG pictures) are sinks the upper layers feed; the math never depends on them.

#![warn(missing_docs)]
// Index loops read like the formulas they implement in the numerical kernels.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod dynamics;
pub mod execute;
pub mod experiment;
pub mod figures;
pub mod geometry;
pub mod goal;
pub mod landscape;
pub mod log;
pub mod math;
pub mod model;
pub mod planner;
pub mod plot;
pub mod sampler;
pub mod task;
pub mod text;
pub mod trajectory;
pub mod trajopt;
pub mod viz;
