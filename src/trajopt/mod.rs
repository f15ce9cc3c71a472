//! The one-step trajectory optimization: linearize the smoothed dynamics at the nominal command
//! (`u_r = 0`), find the capped relative command `u_r*` that brings the object closest to a goal
//! (a small least-squares QP solved with Clarabel), and evaluate the cost that command reaches on
//! the smoothed and on the exact dynamics. The n-best metric of a set of configurations is the mean
//! of its `N` lowest smoothed such costs (report Sec. VII, item 1), and its exact counterpart the
//! mean exact cost of the same `N` configurations ([`NBest`]).

mod box_qp;
mod capped;
mod one_step;
mod settings;

pub use box_qp::solve_box_qp;
pub use capped::{CappedCommand, capped_command, capped_command_clarabel};
pub use one_step::{Linearization, NBest, OneStep, evaluate, evaluate_all, linearize, metric, n_best};
pub use settings::TrajoptSettings;
