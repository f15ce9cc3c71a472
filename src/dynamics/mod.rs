//! Quasi-dynamic contact dynamics (CQDC, Anitescu relaxation): the exact step (a QP or SOCP), the
//! log-barrier smoothed step (damped Newton), contact forces, and the gradients `A = dq+/dq`,
//! `B = dq+/du` by the implicit function theorem; rollouts and batched evaluation; and the
//! second-order simulator that executes plans ([`second_order`]).

mod batch;
mod constraints;
mod dense_qp;
mod dense_socp;
mod exact_clarabel;
pub mod friction;
mod gap;
mod gradient_a;
mod model_report;
mod problem;
mod rollout;
pub mod second_order;
mod settings;
mod smoothed;
mod status;
mod step;
pub mod support;

pub use batch::batch_steps;
pub use constraints::{Constraints, Contact};
pub use friction::{Cone, Friction};
pub use gap::{GapRule, GapViolation, effort_violation, gap_violation};
pub use model_report::{BodyReport, CoordinateReport, ModelReport, PairReport, model_report};
pub use problem::CostMatrix;
pub use rollout::{RolloutOutcome, command_over, rollout};
pub use second_order::{SecondOrder, SecondOrderOutput, SecondOrderSettings};
pub use settings::{DynamicsSettings, ExactSolver, FrictionCone};
pub use status::StepStatus;
pub use step::{
    ContactReport, Gradients, Mode, Simulator, StepInputError, StepOutput, StepRequest, VelocityGradients,
    check_inputs,
};
