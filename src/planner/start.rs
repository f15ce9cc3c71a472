//! The check of a planning query's start configuration before the tree grows: length, object
//! pose within the object bounds, robot within its joint limits, no penetration. The planner and
//! the command line use the same check (the inputs and settings: [`super::PlanProblem::validate`]).

use crate::model::{FieldError, Model, ObjectBlock, check_vec};
use crate::sampler::{Admissible, Inadmissible};
use crate::text::num;

/// How far below zero (m) a signed distance may be and still count as touching in
/// [`check_start`]: the rounding error of geometry placed exactly in contact (a sphere on a box
/// corner comes out about 1e-17 m inside).
pub const TOUCHING_TOLERANCE: f64 = 1e-12;

/// Checks the start configuration `start` (the full `q`), named `what` in the error: `n_q`
/// finite values, unit quaternions, the object's scalar coordinates within `object_bounds` (one
/// per object tangent coordinate; a quaternion's roll-pitch-yaw bounds are a subgoal box and not
/// checked), the robot within its joint limits, and no pair penetrating by more than
/// `penetration` (m, the planner's `start_penetration`) plus `TOUCHING_TOLERANCE` (the error
/// names the deepest pair and its signed distance).
pub fn check_start(
    model: &Model,
    object_bounds: &[[f64; 2]],
    start: &[f64],
    penetration: f64,
    what: &str,
) -> Result<(), FieldError> {
    check_vec(what, start, model.n_q)?;
    let names = model.coordinate_names();
    let no = model.n_u_obj;
    let layout = model.object_layout();
    layout.check_pose(what, &start[..no])?;
    for (i, v) in layout.blocks.iter().filter_map(|b| match *b {
        ObjectBlock::Scalar { q, v } => Some((q, v)),
        ObjectBlock::Ball { .. } => None,
    }) {
        let (b, v) = (object_bounds[v], &start[i]);
        if *v < b[0] || *v > b[1] {
            return Err(FieldError::new(
                format!("{what}[{i}]"),
                v,
                format!(
                    "object coordinate {} is outside the object bounds [{}, {}]",
                    names[i],
                    num(b[0]),
                    num(b[1])
                ),
            ));
        }
    }
    // The robot part: the sampler's admissibility check (joint limits, then the deepest pair).
    // Exactly touching geometry may come out a rounding error below zero.
    let mut adm = Admissible::new(model, model.robot_limits(), -(penetration + TOUCHING_TOLERANCE));
    match adm.check(&start[..no], &start[no..]) {
        Ok(()) => {}
        Err(Inadmissible::OutOfBounds { coordinate: k, value, bounds: l }) => {
            return Err(FieldError::new(
                format!("{what}[{}]", no + k),
                value,
                format!(
                    "robot coordinate {} is outside its joint limits [{}, {}]",
                    names[no + k],
                    num(l[0]),
                    num(l[1])
                ),
            ));
        }
        Err(Inadmissible::Penetrating { pair, phi }) => {
            let p = &model.pairs[pair];
            return Err(FieldError::new(
                what,
                start,
                format!(
                    "the start penetrates: {} - {} at signed distance {} m (planner.start_penetration allows {} m)",
                    model.geometries[p.a].name,
                    model.geometries[p.b].name,
                    num(phi),
                    num(penetration)
                ),
            ));
        }
    }
    Ok(())
}
