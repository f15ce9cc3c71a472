//! The goal-conditioned contact sampler (the report's Alg. 1): where should the robot touch the
//! object so that the next command moves it towards the goal? Rejection-sample admissible robot
//! configurations, run gradient descent on each in parallel with a randomized (zeroth-order) or
//! analytic (first-order) gradient estimator, and keep the lowest-cost results.

mod admissible;
mod estimator;
mod optimizer;
mod run;
mod settings;

pub use admissible::{Admissible, Inadmissible};
pub use estimator::{Analytic, Estimate, GradientEstimator, Randomized};
pub use optimizer::Descent;
pub use run::{SampleTrace, SamplerError, SamplerProblem, SamplerRun, run, sample_rng};
pub use settings::{Aggregation, Command, Method, Optimizer, SamplerSettings, Schedule};
