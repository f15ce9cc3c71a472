//! The system model: bodies, joints, shapes and the contact pairs between them.
//!
//! A [`Model`] is built from a task file's system description ([`ModelSpec`]) by
//! [`Model::from_spec`], which validates every field. Coordinates are ordered objects first
//! (`q_u`, in the order the bodies are listed), then robots (`q_a`).

mod body;
mod build;
mod error;
mod joint;
mod kinematics;
mod mass;
mod named;
mod pairs;
mod plane;
mod shape;
mod spec;

pub use body::{Body, Role};
pub use error::{FieldError, check_bounds, check_finite, check_nonnegative, check_positive, check_vec};
pub use joint::{Joint, JointKind};
pub use kinematics::Frames;
pub use named::UnknownName;
pub(crate) use named::named_enum;
pub use pairs::ContactPair;
pub use plane::Plane;
pub use shape::{Geometry, Shape, pair_supported};
pub use spec::{
    BodySpec, ContactsSpec, InertiaSpec, JointSpec, JointType, ModelSpec, ShapeSpec, SystemSpec, WorldSpec,
};

/// A validated system.
#[derive(Clone, Debug)]
pub struct Model {
    /// Task name.
    pub name: String,
    /// Plane of motion, or 3D.
    pub plane: Plane,
    /// Bodies, parents before children.
    pub bodies: Vec<Body>,
    /// Elementary joints, in coordinate order (objects first).
    pub joints: Vec<Joint>,
    /// Collision geometries.
    pub geometries: Vec<Geometry>,
    /// Contact pairs considered by the dynamics.
    pub pairs: Vec<ContactPair>,
    /// Contact detection distance (m); `inf` when unlimited.
    pub max_distance: f64,
    /// Number of position coordinates.
    pub n_q: usize,
    /// Number of velocity coordinates.
    pub n_v: usize,
    /// Number of object (unactuated) coordinates; they come first.
    pub n_u_obj: usize,
    /// Number of robot (actuated) coordinates = length of the command `u`.
    pub n_a: usize,
    /// Robot stiffness, one per robot coordinate (`K_a` diagonal).
    pub kp: Vec<f64>,
    // Caches derived from the above by `from_spec`; read through the accessors.
    /// Object mass matrix `M_u` (n_u_obj x n_u_obj, row-major).
    mass_matrix: Vec<f64>,
    /// Generalized gravity force on the object coordinates (`tau_u_ext`).
    gravity_force: Vec<f64>,
    /// For each body, the joints that move it (its own and its ancestors').
    chains: Vec<Vec<usize>>,
    /// For each pair, the velocity coordinates its contact Jacobian can involve (sorted).
    pair_columns: Vec<Vec<usize>>,
}

impl Model {
    /// Builds and validates a model: every field, and that every contact pair is a shape pair
    /// with a signed-distance routine ([`pair_supported`]); the error names the field, the value
    /// and the reason.
    pub fn from_spec(spec: &ModelSpec) -> Result<Model, FieldError> {
        build::build(spec)
    }

    /// Index of the body with this name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Names of the coordinates, in `q` order.
    pub fn coordinate_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Joint limits of the robot coordinates (in `q_a` order).
    pub fn robot_limits(&self) -> Vec<[f64; 2]> {
        self.joints[self.n_u_obj..].iter().map(|j| j.limits).collect()
    }

    /// Integrates `q+ = q (+) h v` (for every joint kind present, `q + h v`).
    pub fn integrate(&self, q: &[f64], v: &[f64], h: f64, out: &mut [f64]) {
        for j in &self.joints {
            out[j.q_index] = q[j.q_index] + h * v[j.v_index];
        }
    }

    /// Body name of a geometry (`world` for world-fixed ones).
    pub fn geometry_body_name(&self, g: usize) -> &str {
        match self.geometries[g].body {
            Some(b) => &self.bodies[b].name,
            None => "world",
        }
    }

    /// Object mass matrix `M_u` (`n_u_obj` x `n_u_obj`, row-major; kg, kg m^2).
    pub fn mass_matrix(&self) -> &[f64] {
        &self.mass_matrix
    }

    /// Generalized gravity force on the object coordinates (`tau_u_ext`; N, N m).
    pub fn gravity_force(&self) -> &[f64] {
        &self.gravity_force
    }

    /// The joints that move body `b`: its own and its ancestors'.
    pub fn chain(&self, b: usize) -> &[usize] {
        &self.chains[b]
    }

    /// The velocity coordinates the contact Jacobian of pair `p` can involve (sorted).
    pub fn pair_columns(&self, p: usize) -> &[usize] {
        &self.pair_columns[p]
    }
}
