//! Settings of the one-step trajectory optimization (the task file's `[trajopt]` section).

use crate::model::{FieldError, check_nonnegative, check_positive};
use serde::{Deserialize, Serialize};

/// `[trajopt]`: the command cap and the smoothing used for the linearization.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajoptSettings {
    /// Cap on each relative command coordinate `|u_r,k| <= u_max` (m or rad per step), > 0.
    pub u_max: f64,
    /// Barrier weight of the smoothed dynamics that are linearized (velocity units), > 0.
    pub kappa: f64,
    /// Tikhonov weight on `|u_r|^2` that keeps the QP strictly convex when `B` is rank deficient
    /// (cost units per squared command), >= 0.
    pub regularization: f64,
}

impl Default for TrajoptSettings {
    fn default() -> Self {
        TrajoptSettings { u_max: 0.3, kappa: 100.0, regularization: 1e-8 }
    }
}

impl TrajoptSettings {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), FieldError> {
        check_positive("trajopt.u_max", self.u_max)?;
        check_positive("trajopt.kappa", self.kappa)?;
        check_nonnegative("trajopt.regularization", self.regularization)?;
        Ok(())
    }
}
