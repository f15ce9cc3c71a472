//! `[query] goal_points` (and `--goal-points FILE.json`): a goal on points fixed on object
//! bodies, each with a target world position and a weight ([`crate::goal::points`]).

use crate::goal::GoalPoint;
use crate::model::{FieldError, Model, Role, check_vec};
use serde::{Deserialize, Serialize};

/// One goal point as a task file (or a `--goal-points` JSON file) gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalPointSpec {
    /// The object body (link) the point is fixed on, by name.
    pub body: String,
    /// The point in the body frame (m): 2 plane coordinates in a planar task, 3 in 3D; default
    /// the body origin.
    #[serde(default)]
    pub point: Option<Vec<f64>>,
    /// Its target world position (m), 2 or 3 values as `point`.
    pub target: Vec<f64>,
    /// Weight of its squared distance (dimensionless, finite, >= 0); default 1. The goal cost
    /// is `sum_i weight_i |p_i - target_i|^2` (m^2), the planner's goal test
    /// `sqrt(cost) <= [planner] tolerance`.
    #[serde(default)]
    pub weight: Option<f64>,
}

/// The points of `specs` on `model` (`field` names the list in errors: `query.goal_points`).
pub fn resolve_goal_points(
    model: &Model,
    field: &str,
    specs: &[GoalPointSpec],
) -> Result<Vec<GoalPoint>, FieldError> {
    if specs.is_empty() {
        return Err(FieldError::new(field, "[]", "give at least one goal point"));
    }
    let dim = model.plane.dim();
    let what = if dim == 2 { "2 plane coordinates (a planar task)" } else { "3 coordinates" };
    let mut points = Vec::with_capacity(specs.len());
    for (i, s) in specs.iter().enumerate() {
        let f = |k: &str| format!("{field}[{i}].{k}");
        let body = model.body_index(&s.body).ok_or_else(|| {
            let objects: Vec<&str> =
                model.bodies.iter().filter(|b| b.role == Role::Object).map(|b| b.name.as_str()).collect();
            FieldError::new(f("body"), &s.body, format!("no such body; the object bodies: {objects:?}"))
        })?;
        let moved_by_robot = model.chain(body).iter().any(|&j| model.joints[j].q_index >= model.n_u_obj);
        if model.bodies[body].role != Role::Object || moved_by_robot {
            return Err(FieldError::new(
                f("body"),
                &s.body,
                "not an object body: goal points are on objects",
            ));
        }
        let point = s.point.clone().unwrap_or_else(|| vec![0.0; dim]);
        check_vec(&f("point"), &point, dim)
            .map_err(|e| FieldError { reason: format!("{}: {what}", e.reason), ..e })?;
        check_vec(&f("target"), &s.target, dim)
            .map_err(|e| FieldError { reason: format!("{}: {what}", e.reason), ..e })?;
        let weight = s.weight.unwrap_or(1.0);
        if !weight.is_finite() || weight < 0.0 {
            return Err(FieldError::new(f("weight"), weight, "must be finite and >= 0"));
        }
        points.push(GoalPoint {
            body,
            point: model.plane.embed(&point),
            target: model.plane.embed(&s.target),
            weight,
        });
    }
    if points.iter().all(|p| p.weight == 0.0) {
        return Err(FieldError::new(format!("{field}[..].weight"), 0.0, "weights must not all be zero"));
    }
    Ok(points)
}

/// Reads a `--goal-points` file: a JSON array of goal points (`[{"body": "link_5", "point":
/// [0.0, 0.0], "target": [0.2, 0.1], "weight": 1.0}, ...]`, fields as in `[query]
/// goal_points`); the error names the file.
pub fn read_goal_points(path: &std::path::Path) -> Result<Vec<GoalPointSpec>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}: {e} (expected a JSON array of {{\"body\", \"point\", \"target\", \"weight\"}} objects)",
            path.display()
        )
    })
}
