//! Rigid bodies: objects (unactuated) and robot links (actuated, position-controlled).

use serde::{Deserialize, Serialize};

/// What a body is in the quasi-dynamic model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// An unactuated object: its coordinates are `q_u`, it has mass and inertia.
    Object,
    /// A robot link: its joints are position-controlled springs, coordinates `q_a`.
    Robot,
}

/// A rigid body.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Name, unique in the model.
    pub name: String,
    /// Object or robot.
    pub role: Role,
    /// Parent body, `None` for the world.
    pub parent: Option<usize>,
    /// Position of the joint frame in the parent frame (m, 3D).
    pub origin: [f64; 3],
    /// Orientation of the joint frame in the parent frame (rotation matrix rows); the identity
    /// unless the task or model file gives one.
    pub origin_rot: [[f64; 3]; 3],
    /// Elementary joints (indices into `Model::joints`), applied in order after `origin`.
    pub joints: Vec<usize>,
    /// Mass (kg); objects only.
    pub mass: f64,
    /// Centre of mass in the body frame (m); zero unless the task or model file places it
    /// elsewhere (the links of articulated objects, whose frames sit at their joints).
    pub com: [f64; 3],
    /// Rotational inertia about the centre of mass, body axes (kg m^2, 3x3 rows); objects only.
    pub inertia: [[f64; 3]; 3],
    /// Coulomb friction coefficient of the body's surfaces, >= 0; pairs combine by harmonic mean.
    pub friction: f64,
    /// Geometries attached to the body (indices into `Model::geometries`).
    pub geometries: Vec<usize>,
}
