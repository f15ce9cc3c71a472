//! The validity rule against force across a gap: a step whose contact pushes while its signed
//! distance at the step's next state is open is not physical. The Anitescu relaxation lets a
//! sliding contact act from a distance of about `mu h |v_t|` (large at the planner's `h`), and
//! the smoothed step acts at a distance by design; executed in second-order dynamics, such a push
//! does not happen and the object falls behind the plan (docs/execution.md).

use super::constraints::fallback_normal;
use super::step::StepOutput;
use crate::geometry::signed_distance;
use crate::model::{FieldError, Frames, Model, check_positive};
use serde::{Deserialize, Serialize};

/// `[dynamics.gap_rule]`: a step is invalid when a contact pushes with a normal force above
/// `force` while its signed distance at the next state exceeds `gap`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GapRule {
    /// Largest signed distance at the next state at which a contact may push (m), > 0.
    pub gap: f64,
    /// Normal force below which a contact counts as not pushing (N), > 0.
    pub force: f64,
}

impl Default for GapRule {
    fn default() -> Self {
        GapRule { gap: 0.002, force: 1.0 }
    }
}

impl GapRule {
    /// Checks the fields (named under `field`).
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        check_positive(&format!("{field}.gap"), self.gap)?;
        check_positive(&format!("{field}.force"), self.force)
    }
}

/// A contact that pushes across a gap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GapViolation {
    /// Index of the pair in `Model::pairs`.
    pub pair: usize,
    /// Its normal force (N).
    pub force: f64,
    /// Its signed distance at the next state (m).
    pub gap: f64,
}

/// The normal force of a reported contact (N): its force along its normal.
fn normal_force(c: &super::ContactReport) -> f64 {
    (0..3).map(|i| c.force[i] * c.normal[i]).sum()
}

/// The contact of step `out` (with its contact report) that pushes hardest across a gap wider
/// than the rule's at `out.q_next`, if any; `frames` is a buffer.
pub fn gap_violation(
    model: &Model,
    out: &StepOutput,
    rule: &GapRule,
    frames: &mut Frames<f64>,
) -> Option<GapViolation> {
    let mut worst: Option<GapViolation> = None;
    let mut posed = false;
    for c in &out.contacts {
        let force = normal_force(c);
        if force <= rule.force {
            continue;
        }
        if !posed {
            model.frames_into(&out.q_next, frames);
            posed = true;
        }
        let pair = &model.pairs[c.pair];
        let (ga, gb) = (&model.geometries[pair.a], &model.geometries[pair.b]);
        let (pa, pb) = (model.geometry_pose(frames, pair.a), model.geometry_pose(frames, pair.b));
        let gap = signed_distance(&ga.shape, &pa, &gb.shape, &pb, fallback_normal(model)).phi;
        if gap > rule.gap && worst.is_none_or(|w| force > w.force) {
            worst = Some(GapViolation { pair: c.pair, force, gap });
        }
    }
    worst
}

/// The robot joint that squeezes hardest beyond its effort limit at the step's next state, and
/// its torque (N m or N): the position controller's torque `Kp_j |u_j - q_a+,j|` once the step
/// has settled (the force the quasi-dynamic step balances the contacts with) above the joint's
/// `effort`, the hardest relative to its limit; `None` when every joint with a limit is within
/// it (joints without one are not checked).
pub fn effort_violation(model: &Model, u: &[f64], q_next: &[f64]) -> Option<(usize, f64)> {
    let no = model.n_u_obj;
    let mut worst: Option<(usize, f64, f64)> = None;
    for (k, j) in model.robot_joints().iter().enumerate() {
        let Some(limit) = j.effort else { continue };
        let tau = model.kp[k] * (u[k] - q_next[no + k]).abs();
        let ratio = tau / limit;
        if ratio > 1.0 + 1e-9 && worst.is_none_or(|(_, _, w)| ratio > w) {
            worst = Some((k, tau, ratio));
        }
    }
    worst.map(|(k, tau, _)| (k, tau))
}
