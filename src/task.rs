//! Task files: the TOML that describes a system, its dynamics settings and its default query.
//!
//! This is the configuration boundary: it parses, validates (naming file, field and value on
//! every error) and hands typed pieces to the layers below.

mod goal_points;
mod items;

pub use goal_points::{GoalPointSpec, read_goal_points, resolve_goal_points};

use crate::dynamics::DynamicsSettings;
use crate::model::{
    BodySpec, ContactsSpec, FieldError, LoadedModel, Model, ModelFileSpec, ModelSpec, SystemSpec, WorldSpec,
    append_model_bodies, check_bounds, check_vec,
};
use crate::planner::PlannerSettings;
use crate::sampler::SamplerSettings;
use crate::trajectory::refine::RefineSettings;
use crate::trajopt::TrajoptSettings;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The built-in default task (planar pushing), identical to `planners/planar_pushing.toml`.
pub const PLANAR_PUSHING: &str = include_str!("../planners/planar_pushing.toml");
/// The built-in planar hand task, identical to `planners/planar_hand.toml`.
pub const PLANAR_HAND: &str = include_str!("../planners/planar_hand.toml");

/// `[query]`: the default start, goal and bounds of the task.
///
/// Object poses are in `q` coordinates (a unit quaternion `[qw, qx, qy, qz]` per free body,
/// normalized on load; a norm further than [`crate::model::QUATERNION_NORM_TOLERANCE`] from 1 is
/// an error); weights and bounds are per object tangent coordinate (`n_v_obj` values: for a free
/// body rotation then position).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuerySpec {
    /// Start configuration, the full `q` (objects then robots).
    pub start: Vec<f64>,
    /// Goal object pose `q_u` (`n_u_obj` values); or `goal_points` instead.
    #[serde(default)]
    pub goal: Option<Vec<f64>>,
    /// A goal on points of object bodies instead of a pose (`[[query.goal_points]]`: `body`,
    /// `point`, `target`, `weight`; [`GoalPointSpec`]): what a rope needs, its shape.
    #[serde(default)]
    pub goal_points: Option<Vec<GoalPointSpec>>,
    /// Bounds `[lower, upper]` of each object sampling coordinate, one per object tangent
    /// coordinate: the coordinate itself for a scalar one (m, rad), roll, pitch, yaw (rad,
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)`) for a quaternion block. Subgoals are drawn uniformly in
    /// this box; the goal's and the start's scalar coordinates must lie in it (orientations are
    /// not checked: the box is where subgoals are drawn).
    pub object_bounds: Vec<[f64; 2]>,
    /// Diagonal of the weight `W` of the object distance `e' W e` (`e` the tangent-space error
    /// `x_g (-) x`), each >= 0, one per object tangent coordinate; default all 1. With
    /// `goal_points`, the weights of the distance to subgoals (the planner's exploration).
    #[serde(default)]
    pub goal_weights: Option<Vec<f64>>,
}

/// The whole task file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    /// `[task]`.
    pub task: SystemSpec,
    /// `[dynamics]`.
    #[serde(default)]
    pub dynamics: DynamicsSettings,
    /// `[[bodies]]` (may be empty when `[[models]]` gives the bodies).
    #[serde(default)]
    pub bodies: Vec<BodySpec>,
    /// `[[models]]`: robots and objects from SDF or URDF files (paths relative to the task
    /// file's directory), appended after `[[bodies]]`.
    #[serde(default)]
    pub models: Vec<ModelFileSpec>,
    /// `[world]`.
    #[serde(default)]
    pub world: WorldSpec,
    /// `[contacts]`.
    #[serde(default)]
    pub contacts: ContactsSpec,
    /// `[query]`.
    pub query: QuerySpec,
    /// `[sampler]`.
    #[serde(default)]
    pub sampler: SamplerSettings,
    /// `[trajopt]`.
    #[serde(default)]
    pub trajopt: TrajoptSettings,
    /// `[planner]`.
    #[serde(default)]
    pub planner: PlannerSettings,
    /// `[refine]`: trajectory refinement (`contactplan refine`, `plan --refine`).
    #[serde(default)]
    pub refine: RefineSettings,
}

/// A validated default query.
#[derive(Clone, Debug, PartialEq)]
pub struct Query {
    /// Start configuration.
    pub start: Vec<f64>,
    /// Goal object pose; with goal points, a pose that meets them (solved from the start's,
    /// [`crate::goal::PointGoal::solve_pose`]).
    pub goal: Vec<f64>,
    /// Goal points (empty: the goal is the pose).
    pub goal_points: Vec<crate::goal::GoalPoint>,
    /// Object coordinate bounds.
    pub object_bounds: Vec<[f64; 2]>,
    /// Diagonal of `W`.
    pub goal_weights: Vec<f64>,
}

/// A loaded, validated task.
#[derive(Clone, Debug)]
pub struct Task {
    /// Where it came from (a path, or `built-in:<name>`).
    pub origin: String,
    /// The TOML text as read.
    pub source: String,
    /// The system.
    pub model: Model,
    /// Dynamics settings.
    pub dynamics: DynamicsSettings,
    /// Default query.
    pub query: Query,
    /// Contact sampler settings.
    pub sampler: SamplerSettings,
    /// One-step trajectory optimization settings.
    pub trajopt: TrajoptSettings,
    /// Planner settings.
    pub planner: PlannerSettings,
    /// Trajectory refinement settings.
    pub refine: RefineSettings,
    /// The collision geometry of `[[models]]` files left out by `skip_unsupported_geometry`.
    skipped_geometry: Vec<String>,
}

/// A task file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// The file could not be read.
    #[error("{origin}: cannot read: {source}")]
    Io {
        /// File.
        origin: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Malformed TOML, unknown keys or wrong types.
    #[error("{origin}: {message}")]
    Parse {
        /// File.
        origin: String,
        /// The parser's message (line, column, key).
        message: String,
    },
    /// A field with an invalid value.
    #[error("{origin}: {error}")]
    Field {
        /// File.
        origin: String,
        /// Field, value and reason.
        error: FieldError,
    },
}

impl Task {
    /// Loads a task file.
    pub fn load(path: &Path) -> Result<Task, TaskError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| TaskError::Io { origin: origin.clone(), source })?;
        let base = path.parent().unwrap_or(Path::new(""));
        Task::parse_in(&text, &origin, Some(base))
    }

    /// The names of the built-in tasks, in the order [`Task::builtin`] knows them.
    pub const BUILTIN_NAMES: [&'static str; 2] = ["planar_pushing", "planar_hand"];

    /// The built-in task with this name (one of [`Task::BUILTIN_NAMES`]).
    pub fn builtin(name: &str) -> Option<Task> {
        let texts = [PLANAR_PUSHING, PLANAR_HAND];
        let k = Task::BUILTIN_NAMES.iter().position(|&n| n == name)?;
        Some(Task::parse(texts[k], &format!("built-in:{name}")).expect("built-in tasks are valid"))
    }

    /// Parses and validates task text; `origin` names it in errors. `[[models]]` paths are
    /// relative to the directory of `origin` when it names a file, else to the current
    /// directory; built-in tasks (`built-in:<name>`) cannot have `[[models]]`.
    pub fn parse(text: &str, origin: &str) -> Result<Task, TaskError> {
        let base = if origin.starts_with("built-in:") {
            None
        } else if Path::new(origin).is_file() {
            Some(Path::new(origin).parent().unwrap_or(Path::new("")))
        } else {
            Some(Path::new(""))
        };
        Task::parse_in(text, origin, base)
    }

    /// [`Task::parse`] with `[[models]]` paths relative to `base` (`None`: a built-in task,
    /// which cannot have `[[models]]`).
    fn parse_in(text: &str, origin: &str, base: Option<&Path>) -> Result<Task, TaskError> {
        let mut file: TaskFile = toml::from_str(text).map_err(|e| TaskError::Parse {
            origin: origin.into(),
            message: items::located_message(text, &e).trim_end().to_string(),
        })?;
        let field = |error: FieldError| TaskError::Field { origin: origin.into(), error };
        // The typed parse succeeded, so the text is valid TOML.
        if let Ok(value) = toml::from_str::<toml::Value>(text) {
            check_magnitudes("", &value).map_err(field)?;
        }
        let mut sources = BodySources::new(&file.bodies);
        match base {
            Some(base) => {
                let loaded = append_model_bodies(&file.models, base, file.task.plane, &mut file.bodies)
                    .map_err(field)?;
                sources.add_models(&loaded);
            }
            None if !file.models.is_empty() => {
                return Err(field(FieldError::new(
                    "models",
                    &file.models[0].file,
                    "built-in tasks cannot take model files (they are planar TOML only)",
                )));
            }
            None => {}
        }
        let spec =
            ModelSpec { system: file.task, bodies: file.bodies, world: file.world, contacts: file.contacts };
        let model = Model::from_spec_described(&spec, &|i| sources.describe(&spec.bodies, i))
            .map_err(|e| field(sources.name_body(&spec.bodies, e)))?;
        let planar = model.plane.normal().is_some();
        file.dynamics.validate(planar).map_err(field)?;
        file.dynamics.second_order.validate(file.dynamics.h, &model).map_err(field)?;
        if crate::dynamics::CostMatrix::try_new(&model, file.dynamics.h).is_none() {
            return Err(field(FieldError::new(
                "dynamics.h",
                file.dynamics.h,
                "the step's cost matrix Q = blkdiag(eps M_u, h^2 K_a) is not positive definite in floating \
                 point at this time step (h^2 kp or the scaled object mass underflows to zero or overflows); \
                 use a time step nearer 0.1 s or joint stiffnesses and masses nearer 1",
            )));
        }
        if file.dynamics.friction_cone == crate::dynamics::FrictionCone::Icecream
            && let Some(p) = model.pairs.iter().find(|p| p.mu <= 0.0)
        {
            return Err(field(FieldError::new(
                "dynamics.friction_cone",
                "icecream",
                format!(
                    "the cone needs friction > 0 on every pair ({} - {} has 0)",
                    model.geometries[p.a].name, model.geometries[p.b].name
                ),
            )));
        }
        let query = validate_query(&model, &file.query).map_err(field)?;
        file.sampler.validate_for(&model).map_err(field)?;
        file.trajopt.validate().map_err(field)?;
        file.planner.validate_for(model.n_v_obj).map_err(field)?;
        file.refine.validate().map_err(field)?;
        Ok(Task {
            origin: origin.into(),
            source: text.into(),
            model,
            dynamics: file.dynamics,
            query,
            sampler: file.sampler,
            trajopt: file.trajopt,
            planner: file.planner,
            refine: file.refine,
            skipped_geometry: sources.skipped_geometry,
        })
    }

    /// The collision geometry of the task's `[[models]]` files that `skip_unsupported_geometry
    /// = true` left out, one line each for a person: the model file, the link (as the task names
    /// it), the collision and its geometry type (`models/x.sdf: link finger1, collision 'c1':
    /// cylinder`). Empty when nothing was skipped.
    pub fn skipped_geometry(&self) -> &[String] {
        &self.skipped_geometry
    }

    /// The path of the task file, when it came from one.
    pub fn path(&self) -> Option<PathBuf> {
        if self.origin.starts_with("built-in:") { None } else { Some(PathBuf::from(&self.origin)) }
    }
}

pub use crate::model::MAX_MAGNITUDE;

/// Where each body of a task comes from: its `[[bodies]]` entries first, then the links of each
/// `[[models]]` entry (in the order `append_model_bodies` appends them), for messages.
struct BodySources {
    /// Number of `[[bodies]]` entries.
    toml: usize,
    /// Per `[[models]]` entry: its number of bodies and the model file as resolved.
    models: Vec<(usize, String)>,
    /// See [`Task::skipped_geometry`].
    skipped_geometry: Vec<String>,
}

impl BodySources {
    fn new(bodies: &[BodySpec]) -> BodySources {
        BodySources { toml: bodies.len(), models: Vec::new(), skipped_geometry: Vec::new() }
    }

    fn add_models(&mut self, loaded: &[LoadedModel]) {
        for l in loaded {
            self.models.push((l.bodies.len(), l.path.display().to_string()));
            self.skipped_geometry.extend(l.skipped_geometry.iter().cloned());
        }
    }

    /// `body "box" (bodies[0])`, or `link "l1" (models[0]: x.sdf)` for a body from a model file.
    fn describe(&self, bodies: &[BodySpec], i: usize) -> String {
        let name = &bodies[i].name;
        let mut first = self.toml;
        if i < first {
            return format!("body \"{name}\" (bodies[{i}])");
        }
        for (m, (n, path)) in self.models.iter().enumerate() {
            if i < first + n {
                return format!("link \"{name}\" (models[{m}]: {path})");
            }
            first += n;
        }
        format!("body \"{name}\"")
    }

    /// `e` with the body it is about named at the end of its reason, when its field is one of
    /// a body's (`bodies[3].joints[0].kp`: `(in body "arm" (bodies[3]), joint "arm_j0")`).
    fn name_body(&self, bodies: &[BodySpec], mut e: FieldError) -> FieldError {
        let index = |text: &str, key: &str| -> Option<usize> {
            text.strip_prefix(key)?.strip_prefix('[')?.split(']').next()?.parse().ok()
        };
        let Some(i) = index(&e.field, "bodies").filter(|&i| i < bodies.len()) else { return e };
        let rest = e.field.split_once("].").map_or("", |(_, r)| r);
        let joint = index(rest, "joints").and_then(|j| bodies[i].joints.get(j)).map(|j| &j.name);
        e.reason = match joint {
            Some(j) => format!("{} (in {}, joint \"{j}\")", e.reason, self.describe(bodies, i)),
            None => format!("{} (in {})", e.reason, self.describe(bodies, i)),
        };
        e
    }
}

/// Checks every floating-point number of a task file's TOML against [`MAX_MAGNITUDE`]; `path`
/// is the dotted path of `v` (`bodies[0].mass`). Integers (counts, seeds) are not checked.
fn check_magnitudes(path: &str, v: &toml::Value) -> Result<(), FieldError> {
    match v {
        toml::Value::Float(x) if x.is_finite() && x.abs() > MAX_MAGNITUDE => Err(FieldError::new(
            path,
            *x,
            format!("|value| > {MAX_MAGNITUDE:e}: beyond the range of the solvers (SI units)"),
        )),
        toml::Value::Array(a) => {
            a.iter().enumerate().try_for_each(|(i, x)| check_magnitudes(&format!("{path}[{i}]"), x))
        }
        toml::Value::Table(t) => t.iter().try_for_each(|(k, x)| {
            check_magnitudes(&if path.is_empty() { k.clone() } else { format!("{path}.{k}") }, x)
        }),
        _ => Ok(()),
    }
}

fn validate_query(model: &Model, q: &QuerySpec) -> Result<Query, FieldError> {
    let layout = model.object_layout();
    check_vec("query.start", &q.start, model.n_q)?;
    layout.check_pose("query.start", &q.start[..model.n_u_obj])?;
    check_bounds(
        "query.object_bounds",
        &q.object_bounds,
        model.n_v_obj,
        "one per object tangent coordinate; roll, pitch, yaw for a quaternion",
    )?;
    let weights = match &q.goal_weights {
        Some(w) => {
            check_vec("query.goal_weights", w, model.n_v_obj)?;
            if w.iter().any(|x| *x < 0.0) || w.iter().all(|x| *x == 0.0) {
                return Err(FieldError::new("query.goal_weights", w, "weights must be >= 0, not all zero"));
            }
            w.clone()
        }
        None => vec![1.0; model.n_v_obj],
    };
    let mut start = q.start.clone();
    layout.normalize(&mut start[..model.n_u_obj]);
    let (goal, goal_points) = match (&q.goal, &q.goal_points) {
        (Some(_), Some(_)) => {
            return Err(FieldError::new(
                "query.goal_points",
                "given",
                "give either query.goal or query.goal_points, not both",
            ));
        }
        (None, None) => {
            return Err(FieldError::missing(
                "query.goal",
                format!("the goal object pose ({} values), or query.goal_points", model.n_u_obj),
            ));
        }
        (Some(goal), None) => {
            layout.check_pose("query.goal", goal)?;
            check_scalar_bounds(&layout, goal, &q.object_bounds, |q, v, g, b| {
                FieldError::new(
                    format!("query.goal[{q}]"),
                    g,
                    format!("outside query.object_bounds[{v}] = {b:?}"),
                )
            })?;
            let mut goal = goal.clone();
            layout.normalize(&mut goal);
            (goal, Vec::new())
        }
        (None, Some(specs)) => {
            let points = resolve_goal_points(model, "query.goal_points", specs)?;
            (pose_meeting(model, &points, &start, &q.object_bounds), points)
        }
    };
    Ok(Query { start, goal, goal_points, object_bounds: q.object_bounds.clone(), goal_weights: weights })
}

/// A pose meeting goal points `points`, solved from the object pose of `start` within `bounds`.
fn pose_meeting(
    model: &Model,
    points: &[crate::goal::GoalPoint],
    start: &[f64],
    bounds: &[[f64; 2]],
) -> Vec<f64> {
    let goal = crate::goal::PointGoal::new(std::sync::Arc::new(model.clone()), points.to_vec())
        .expect("resolve_goal_points checked the points");
    goal.solve_pose(&model.object_layout(), &start[..model.n_u_obj], bounds)
}

/// Checks the scalar coordinates of the object pose `x` against `bounds` (indexed by tangent
/// coordinate); quaternion blocks are not checked (their bounds are a roll-pitch-yaw sampling
/// box). `err(q_index, bound_index, value, bounds)` makes the error.
fn check_scalar_bounds(
    layout: &crate::model::ObjectLayout,
    x: &[f64],
    bounds: &[[f64; 2]],
    err: impl Fn(usize, usize, f64, [f64; 2]) -> FieldError,
) -> Result<(), FieldError> {
    for b in &layout.blocks {
        if let crate::model::ObjectBlock::Scalar { q, v } = *b {
            let (x, bv) = (x[q], bounds[v]);
            if x < bv[0] || x > bv[1] {
                return Err(err(q, v, x, bv));
            }
        }
    }
    Ok(())
}

impl Task {
    /// The goal cost for an object goal pose (`n_u_obj` values; the task's weights).
    ///
    /// With goal points (`[query] goal_points`) the cost is theirs and `goal` a pose that meets
    /// them (the query's `goal`).
    pub fn goal_cost(&self, goal: &[f64]) -> crate::goal::GoalCost {
        let (layout, weights) = (self.model.object_layout(), self.query.goal_weights.clone());
        if self.query.goal_points.is_empty() {
            return crate::goal::GoalCost::new(layout, goal.to_vec(), weights);
        }
        let points = crate::goal::PointGoal::new(
            std::sync::Arc::new(self.model.clone()),
            self.query.goal_points.clone(),
        )
        .expect("the task checked its goal points");
        crate::goal::GoalCost::on_points(layout, goal.to_vec(), weights, points)
    }

    /// Replaces the goal by goal points (`--goal-points`; `field` names them in errors): the
    /// query's `goal` becomes a pose that meets them.
    pub fn set_goal_points(&mut self, field: &str, specs: &[GoalPointSpec]) -> Result<(), FieldError> {
        let points = resolve_goal_points(&self.model, field, specs)?;
        self.query.goal = pose_meeting(&self.model, &points, &self.query.start, &self.query.object_bounds);
        self.query.goal_points = points;
        Ok(())
    }

    /// The refinement problem towards `goal` (the task's joint limits, sampler, one-step
    /// optimization and planner settings, and the command cap from `[refine] max_speed`).
    pub fn refine_problem<'a>(
        &'a self,
        goal: &'a crate::goal::GoalCost,
    ) -> crate::trajectory::refine::RefineProblem<'a> {
        crate::trajectory::refine::RefineProblem {
            goal,
            limits: self.model.robot_limits(),
            sampler: &self.sampler,
            trajopt: &self.trajopt,
            u_max: self.refine.max_speed.map_or(self.trajopt.u_max, |v| v * self.dynamics.h),
            planner: &self.planner,
        }
    }

    /// The planning problem of the task's query (its start, object bounds and settings) towards
    /// `goal`, every regrasp checked for a transition motion (with `[planner]
    /// check_transitions`) with the settings of the refinement's stall regrasps
    /// ([`crate::trajectory::TransitionSettings::of_task`]); override fields with struct update
    /// syntax (`PlanProblem { settings: &s, ..p }`).
    pub fn plan_problem<'a>(&'a self, goal: &'a crate::goal::GoalCost) -> crate::planner::PlanProblem<'a> {
        crate::planner::PlanProblem {
            model: &self.model,
            dynamics: &self.dynamics,
            trajopt: &self.trajopt,
            sampler: &self.sampler,
            settings: &self.planner,
            start: &self.query.start,
            goal,
            object_bounds: &self.query.object_bounds,
            transition: self
                .planner
                .check_transitions
                .then(|| crate::trajectory::TransitionSettings::of_task(self)),
        }
    }

    /// Checks an object pose (`n_u_obj` values in `q` coordinates) against the object bounds
    /// (scalar coordinates only) and its quaternions for unit norm; `what` names it in the
    /// error.
    pub fn check_object_pose(&self, what: &str, x: &[f64]) -> Result<(), FieldError> {
        let layout = self.model.object_layout();
        layout.check_pose(what, x)?;
        check_scalar_bounds(&layout, x, &self.query.object_bounds, |q, v, x, b| {
            FieldError::new(
                format!("{what}[{q}]"),
                x,
                format!("outside the object bounds {b:?} (query.object_bounds[{v}] of the task)"),
            )
        })
    }
}
