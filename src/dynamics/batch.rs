//! Batched steps over many `(q, u)` in parallel (rayon), one [`Simulator`] per worker.

use super::settings::DynamicsSettings;
use super::step::{Simulator, StepInputError, StepOutput, StepRequest};
use crate::model::Model;
use rayon::prelude::*;

/// Steps every `(qs[i], us[i])` with `req`; results in input order, identical whatever the thread
/// count (each step is independent and deterministic).
pub fn batch_steps(
    model: &Model,
    settings: &DynamicsSettings,
    qs: &[Vec<f64>],
    us: &[Vec<f64>],
    req: &StepRequest,
) -> Result<Vec<StepOutput>, StepInputError> {
    if qs.len() != us.len() {
        return Err(StepInputError {
            field: "us".into(),
            value: us.len().to_string(),
            reason: format!("expected one command per configuration ({})", qs.len()),
        });
    }
    qs.par_iter()
        .zip(us.par_iter())
        .map_init(|| Simulator::new(model, settings.clone()), |sim, (q, u)| sim.step(q, u, req))
        .collect()
}
