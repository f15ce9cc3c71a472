//! The task file's description of a system (the `[task]`, `[[bodies]]`, `[world]` and
//! `[contacts]` sections), as plain serde types. [`crate::model::Model::from_spec`] validates it.
//!
//! Vectors are given in task coordinates: 2 values (plane coordinates) for planar tasks, 3 for
//! 3D tasks.

use super::{Plane, Role};
use serde::{Deserialize, Serialize};

/// `[task]`: what the system is and where it lives.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// Task name, used for log file names (ASCII letters, digits, `_`, `-`).
    pub name: String,
    /// Free-text description.
    #[serde(default)]
    pub description: String,
    /// The plane of motion (`xy`, `yz`, `xz`) or `3d`.
    pub plane: Plane,
    /// Gravity acting on objects (m/s^2, task coordinates); robots are gravity compensated.
    #[serde(default)]
    pub gravity: Option<Vec<f64>>,
    /// Pang et al.'s quasi-dynamic mass scaling `s` > 0: the object mass matrix in the step's cost
    /// becomes `eps M_u` with `eps = min(Kp) h^2 / max(diag M_u) / s` (gravity keeps the true
    /// mass). Omitted: the true mass matrix.
    #[serde(default)]
    pub unactuated_mass_scale: Option<f64>,
}

/// One `[[bodies]]` entry.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Unique body name.
    pub name: String,
    /// `object` (unactuated) or `robot` (position-controlled joints).
    pub role: Role,
    /// Parent body name, or `world` (default).
    #[serde(default)]
    pub parent: Option<String>,
    /// Position of the joint frame (the body frame at zero joint coordinates) in the parent
    /// frame, or in the world frame without a parent (m, task coordinates: 2 values for planar
    /// tasks, 3 in 3D; each finite, |value| <= 1e12); default zero. Shapes use the same word for
    /// their offset in the body frame.
    #[serde(default)]
    pub origin: Option<Vec<f64>>,
    /// Orientation of the joint frame in the parent frame as roll, pitch, yaw (rad,
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)`); 3D tasks only; default none.
    #[serde(default)]
    pub rpy: Option<Vec<f64>>,
    /// Orientation of the joint frame in the parent frame: a rotation about the plane normal
    /// (rad, positive from the plane's first axis towards its second); planar tasks only;
    /// default none.
    #[serde(default)]
    pub angle: Option<f64>,
    /// Joint shorthand: `planar` (x, y, theta in the task plane; coordinates `<name>_x`,
    /// `<name>_y`, `<name>_theta` with the plane's axis names), or `free` in 3D (a unit
    /// quaternion and a position in the world frame: coordinates `<name>_qw`, `<name>_qx`,
    /// `<name>_qy`, `<name>_qz`, `<name>_x`, `<name>_y`, `<name>_z`; velocities the world
    /// angular velocity and the origin's velocity). Excludes `joints`.
    #[serde(default)]
    pub joint: Option<String>,
    /// Elementary joints applied in order after `origin`.
    #[serde(default)]
    pub joints: Vec<JointSpec>,
    /// Mass (kg), > 0; objects only.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Rotational inertia about the centre of mass (kg m^2): a number (about the plane normal)
    /// for planar tasks; in 3D `[Ixx, Iyy, Izz]` (principal, body axes) or the full symmetric
    /// positive definite 3x3 matrix (rows, body axes); objects only.
    #[serde(default)]
    pub inertia: Option<InertiaSpec>,
    /// Centre of mass in the body frame (m, task coordinates: 2 values for planar tasks, 3 in
    /// 3D); objects only; default zero (the body origin, as for a free body). The links of an
    /// articulated object, whose frames sit at their joints, give it.
    #[serde(default)]
    pub com: Option<Vec<f64>>,
    /// Coulomb friction coefficient of the body's surfaces, >= 0 (pairs use the harmonic mean).
    pub friction: f64,
    /// Collision shapes fixed to the body.
    #[serde(default)]
    pub shapes: Vec<ShapeSpec>,
}

/// Rotational inertia: a scalar (planar) or principal moments (3D).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InertiaSpec {
    /// About the plane normal (kg m^2).
    Scalar(f64),
    /// Principal moments about the body axes (kg m^2).
    Principal(Vec<f64>),
    /// The full matrix in the body frame (rows; kg m^2).
    Matrix(Vec<Vec<f64>>),
}

/// One elementary joint.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Coordinate name, unique in the task.
    pub name: String,
    /// `prismatic` or `revolute`.
    #[serde(rename = "type")]
    pub kind: JointType,
    /// Axis in the frame before the joint (task coordinates, normalized on load). Required for
    /// prismatic joints and for revolute joints in 3D; planar revolute joints turn about the
    /// plane normal and take no axis.
    #[serde(default)]
    pub axis: Option<Vec<f64>>,
    /// Position limits `[lower, upper]` (m or rad), lower < upper; robots must give them.
    #[serde(default)]
    pub limits: Option<[f64; 2]>,
    /// Position-controller stiffness (N/m or N m/rad), > 0; robots only, required there.
    #[serde(default)]
    pub kp: Option<f64>,
    /// Effort limit of the joint's actuator (N for prismatic, N m for revolute joints), > 0;
    /// robots only, optional (none: unlimited). The second-order simulator clamps the joint's
    /// torque to it (`dynamics.second_order.effort_limits`); `dynamics.effort_rule` keeps the
    /// planner's settled squeeze within it.
    #[serde(default)]
    pub effort: Option<f64>,
    /// Elastic joint: spring stiffness (N/m or N m/rad), >= 0; objects only (ropes, sprung
    /// hinges); default 0 (no spring). Added implicitly to the step, so it stays convex.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Rest position of the spring (m or rad), finite; objects only; default 0.
    #[serde(default)]
    pub rest: Option<f64>,
    /// Viscous damping (N s/m or N m s/rad), >= 0; objects only; default 0.
    #[serde(default)]
    pub damping: Option<f64>,
}

/// Elementary joint types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointType {
    /// Translation along the axis.
    Prismatic,
    /// Rotation about the axis.
    Revolute,
}

/// A collision shape fixed to a body.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A sphere (a disk in planar tasks).
    Sphere {
        /// Optional name (default: the body name for a body's only shape, else `<body>/<index>`).
        #[serde(default)]
        name: Option<String>,
        /// Radius (m), > 0.
        radius: f64,
        /// Offset of the shape's centre (the origin of its frame) in the body frame (m, task
        /// coordinates: 2 values for planar tasks, 3 in 3D; each finite, |value| <= 1e12);
        /// default zero. The same word as a body's `origin`; `position` is accepted as another
        /// name (not both).
        #[serde(default, alias = "position")]
        origin: Option<Vec<f64>>,
    },
    /// A box (a rectangle in planar tasks).
    Box {
        /// Optional name (default: the body name for a body's only shape, else `<body>/<index>`).
        #[serde(default)]
        name: Option<String>,
        /// Side lengths (m, task coordinates: 2 values for planar tasks, 3 in 3D), > 0.
        size: Vec<f64>,
        /// Offset of the shape's centre (the origin of its frame) in the body frame (m, task
        /// coordinates: 2 values for planar tasks, 3 in 3D; each finite, |value| <= 1e12);
        /// default zero. The same word as a body's `origin`; `position` is accepted as another
        /// name (not both).
        #[serde(default, alias = "position")]
        origin: Option<Vec<f64>>,
        /// Rotation in the body frame (rad, about the plane normal); planar tasks only.
        #[serde(default)]
        angle: Option<f64>,
        /// Orientation in the body frame as roll, pitch, yaw (rad); 3D tasks only.
        #[serde(default)]
        rpy: Option<Vec<f64>>,
    },
    /// A capsule (a stadium in planar tasks) along its frame's first axis.
    Capsule {
        /// Optional name (default: the body name for a body's only shape, else `<body>/<index>`).
        #[serde(default)]
        name: Option<String>,
        /// Radius (m), > 0.
        radius: f64,
        /// Length of the core segment (m), > 0.
        length: f64,
        /// Offset of the shape's centre (the origin of its frame) in the body frame (m, task
        /// coordinates: 2 values for planar tasks, 3 in 3D; each finite, |value| <= 1e12);
        /// default zero. The same word as a body's `origin`; `position` is accepted as another
        /// name (not both).
        #[serde(default, alias = "position")]
        origin: Option<Vec<f64>>,
        /// Rotation in the body frame (rad, about the plane normal); planar tasks only.
        #[serde(default)]
        angle: Option<f64>,
        /// Orientation in the body frame as roll, pitch, yaw (rad; the segment runs along the
        /// rotated first axis); 3D tasks only.
        #[serde(default)]
        rpy: Option<Vec<f64>>,
    },
}

/// `[world]`: geometry fixed to the world.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// World-fixed collision shapes.
    #[serde(default)]
    pub shapes: Vec<ShapeSpec>,
    /// Coulomb friction of the objects with the plane a top-down planar task lies on (a table
    /// under the plane of the task): planar tasks only.
    #[serde(default)]
    pub support: Option<SupportSpec>,
}

/// `[world] support`: each object body presses on the supporting plane with its weight `m g`,
/// shared equally by its support points (capsule end centres, sphere centres, box corners; the
/// centre of mass without geometry), and the table's friction opposes each point's in-plane
/// velocity with at most `friction` times its load (N). What keeps a released rope in its shape.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupportSpec {
    /// Coefficient of friction with the table (dimensionless, finite, >= 0).
    pub friction: f64,
    /// Gravity normal to the plane that loads the table (m/s^2, finite, > 0); default 9.81.
    #[serde(default)]
    pub gravity: Option<f64>,
}

/// `[contacts]`: which geometry pairs are considered.
///
/// Every object geometry pairs with every geometry of another body and of the world. Robot-robot
/// and robot-world pairs count (when `robot_robot` is true) unless the two bodies are the same or
/// joined by a joint (parent and child; the world is the parent of bodies without one). Pairs of
/// geometries that cannot move (world-fixed, or on bodies without joints) are left out.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactsSpec {
    /// Consider robot-robot (and robot-world) pairs.
    #[serde(default = "yes")]
    pub robot_robot: bool,
    /// Pairs to leave out, each `[name, name]` of bodies or geometries (`world` for the world).
    #[serde(default)]
    pub exclude: Vec<[String; 2]>,
    /// Pairs to add that the rules above leave out, each `[name, name]` of bodies or geometries
    /// (every geometry pair between the two named sets is added).
    #[serde(default)]
    pub include: Vec<[String; 2]>,
    /// Leave out robot-robot pairs of bodies where one is an ancestor of the other (two links
    /// of one finger, the palm and a finger), not only parent and child.
    #[serde(default)]
    pub exclude_ancestors: bool,
    /// Contact detection tolerance (m), > 0: a pair takes part in a step (exact and smoothed)
    /// only when its signed distance at the start of the step is at most this. Omitted:
    /// unlimited (every pair always counts; the smoothed force acts at any distance).
    #[serde(default)]
    pub max_distance: Option<f64>,
    /// Detection tolerance of object joint limits (m or rad), > 0: a limit takes part in a step
    /// (a constraint of the exact step, a barrier of the smoothed one) only when the coordinate
    /// is at most this far from it at the step's start. Default 0.2.
    #[serde(default)]
    pub limit_tolerance: Option<f64>,
}

fn yes() -> bool {
    true
}

impl Default for ContactsSpec {
    fn default() -> Self {
        ContactsSpec {
            robot_robot: true,
            exclude: Vec::new(),
            include: Vec::new(),
            exclude_ancestors: false,
            max_distance: None,
            limit_tolerance: None,
        }
    }
}

/// The system part of a task file.
#[derive(Clone, Debug)]
pub struct ModelSpec {
    /// `[task]`.
    pub system: SystemSpec,
    /// `[[bodies]]`.
    pub bodies: Vec<BodySpec>,
    /// `[world]`.
    pub world: WorldSpec,
    /// `[contacts]`.
    pub contacts: ContactsSpec,
}
