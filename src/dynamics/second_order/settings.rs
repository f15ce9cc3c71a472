//! Settings of the second-order simulator (the task file's `[dynamics.second_order]` section).

use crate::model::{FieldError, Model, check_nonnegative, check_positive};
use serde::{Deserialize, Serialize};

/// `[dynamics.second_order]`: the second-order (fully dynamic) simulator that executes plans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SecondOrderSettings {
    /// Time step `dt` (s), in (0, `dynamics.h`]; `dynamics.h` must be a whole multiple of it
    /// (to 1e-9 relative) when a trajectory is executed. Default 1e-3.
    pub dt: f64,
    /// Reflected inertia of each revolute robot joint (kg m^2), > 0: the diagonal robot mass
    /// matrix of the joint-space model (see docs/execution.md). Default 1e-4 (an Allegro finger
    /// link: tens of grams at a few centimetres).
    pub joint_inertia: f64,
    /// Mass moved by each prismatic robot joint (kg), > 0. Default 0.1.
    pub joint_mass: f64,
    /// Damping ratio `zeta` of each joint's PD controller, >= 0: `Kd = 2 zeta sqrt(Kp m_jj)`
    /// (`m_jj` the joint's inertia or mass). Default 1: critical damping, Pang et al.'s
    /// `2 sqrt(Kp m_jj)`.
    pub damping_ratio: f64,
    /// Explicit damping of each robot joint (N m s/rad or N s/m), one value >= 0 per robot
    /// coordinate in `u` order; overrides `damping_ratio`. Default none.
    pub damping: Option<Vec<f64>>,
    /// Clamp each robot joint's torque to its effort limit where the model gives one (the model
    /// files' `<limit><effort>`, a TOML joint's `effort`). Default true.
    pub effort_limits: bool,
    /// The PD's damping acts on `v - v_ref`, `v_ref` the slope of the first-order hold of the
    /// commands (true), or on `v` alone (false). Default true.
    pub velocity_feedforward: bool,
    /// Time over which a penetrating contact is pushed out (s), > 0: its constraint asks for
    /// `phi + max(dt, penetration_time) J v >= 0` instead of `phi + dt J v >= 0`, so a
    /// penetration left by a plan is resolved without an impulsive kick. Default 0.01.
    pub penetration_time: f64,
}

impl Default for SecondOrderSettings {
    fn default() -> Self {
        SecondOrderSettings {
            dt: 1e-3,
            joint_inertia: 1e-4,
            joint_mass: 0.1,
            damping_ratio: 1.0,
            damping: None,
            effort_limits: true,
            velocity_feedforward: true,
            penetration_time: 0.01,
        }
    }
}

impl SecondOrderSettings {
    /// Checks every field's range against the quasi-dynamic step `h` (s) and the model.
    pub fn validate(&self, h: f64, model: &Model) -> Result<(), FieldError> {
        let f = |k: &str| format!("dynamics.second_order.{k}");
        check_positive(&f("dt"), self.dt)?;
        if self.dt > h {
            return Err(FieldError::new(f("dt"), self.dt, format!("must be at most dynamics.h = {h} s")));
        }
        check_positive(&f("joint_inertia"), self.joint_inertia)?;
        check_positive(&f("joint_mass"), self.joint_mass)?;
        check_nonnegative(&f("damping_ratio"), self.damping_ratio)?;
        check_positive(&f("penetration_time"), self.penetration_time)?;
        if let Some(d) = &self.damping {
            if d.len() != model.n_a {
                return Err(FieldError::new(
                    f("damping"),
                    d,
                    format!("expected {} values (one per robot coordinate), got {}", model.n_a, d.len()),
                ));
            }
            for (k, x) in d.iter().enumerate() {
                check_nonnegative(&format!("{}[{k}]", f("damping")), *x)?;
            }
        }
        Ok(())
    }

    /// The number of second-order steps in one quasi-dynamic step `h`, or why `h` is not a whole
    /// multiple of `dt`.
    pub fn substeps(&self, h: f64) -> Result<usize, String> {
        let n = (h / self.dt).round();
        if n < 1.0 || ((n * self.dt - h) / h).abs() > 1e-9 {
            return Err(format!(
                "dynamics.second_order.dt = {}: the trajectory's h = {h} s is not a whole multiple of it",
                self.dt
            ));
        }
        Ok(n as usize)
    }
}
