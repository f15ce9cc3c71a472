//! The system model: bodies, joints, shapes and the contact pairs between them.
//!
//! A [`Model`] is built from a task file's system description ([`ModelSpec`]) by
//! [`Model::from_spec`], which validates every field. Coordinates are ordered objects first
//! (`q_u`, in the order the bodies are listed), then robots (`q_a`).

mod body;
mod build;
mod convert;
mod error;
mod joint;
mod kinematics;
mod mass;
mod model_entry;
mod model_file;
mod named;
mod object_space;
mod pairs;
mod planar_projection;
mod plane;
mod raw;
mod sdf;
mod shape;
mod spec;
mod support;
mod urdf;

use crate::math::{Real, quat_integrate};
pub use body::{Body, Role};
pub use error::{
    FieldError, MAX_MAGNITUDE, check_bounds, check_finite, check_identifier, check_nonnegative,
    check_positive, check_vec,
};
pub use joint::{Joint, JointKind};
pub use kinematics::Frames;
pub use model_entry::{JointDynamicsSpec, KpSpec, ModelFileSpec, WeldSpec};
pub use model_file::{LoadedModel, append_model_bodies};
pub use named::UnknownName;
pub(crate) use named::named_enum;
pub use object_space::{ObjectBlock, ObjectLayout, QUATERNION_NORM_TOLERANCE};
pub use pairs::ContactPair;
pub use plane::Plane;

pub use shape::{Geometry, SUPPORTED_PAIRS, Shape, pair_supported};
pub use spec::{
    BodySpec, ContactsSpec, InertiaSpec, JointSpec, JointType, ModelSpec, ShapeSpec, SupportSpec, SystemSpec,
    WorldSpec,
};
pub use support::{SupportFriction, SupportPoint};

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
    /// Detection tolerance of object joint limits (m or rad): a limit takes part in a step when
    /// its coordinate starts at most this far from it.
    pub limit_tolerance: f64,
    /// Number of position coordinates.
    pub n_q: usize,
    /// Number of velocity coordinates.
    pub n_v: usize,
    /// Number of object (unactuated) position coordinates; they come first in `q`.
    pub n_u_obj: usize,
    /// Number of object (unactuated) velocity coordinates; they come first in `v` (equal to
    /// `n_u_obj` unless an object has a quaternion joint).
    pub n_v_obj: usize,
    /// Number of robot (actuated) coordinates = length of the command `u`.
    pub n_a: usize,
    /// Robot stiffness, one per robot coordinate (`K_a` diagonal).
    pub kp: Vec<f64>,
    /// Pang et al.'s quasi-dynamic mass scaling `s` (`unactuated_mass_scale`): the object mass
    /// matrix in the cost becomes `eps M_u`, `eps = min(Kp) h^2 / max(diag M_u) / s`; `None` keeps
    /// the true mass matrix. Gravity always acts with the true mass.
    pub unactuated_mass_scale: Option<f64>,
    // Caches derived from the above by `from_spec`; read through the accessors.
    /// Object mass matrix `M_u` (n_u_obj x n_u_obj, row-major).
    mass_matrix: Vec<f64>,
    /// Generalized gravity force on the object coordinates (`tau_u_ext`).
    gravity_force: Vec<f64>,
    /// Whether `M_u` depends on `q`.
    mass_varies: bool,
    /// Whether the object forces (gravity, springs) depend on `q`.
    force_varies: bool,
    /// Whether the gravity force depends on `q`.
    gravity_varies: bool,
    /// World gravity acting on the objects (m/s^2, 3D).
    pub gravity: [f64; 3],
    /// Support friction of a top-down planar task (`[world] support`): the coefficient and the
    /// gravity normal to the plane (m/s^2); `None` without.
    pub support: Option<SupportFriction>,
    /// For each body, the joints that move it (its own and its ancestors').
    chains: Vec<Vec<usize>>,
    /// For each pair, the velocity coordinates its contact Jacobian can involve (sorted).
    pair_columns: Vec<Vec<usize>>,
}

impl Model {
    /// Builds and validates a model: every field, and that every contact pair is a shape pair
    /// with a signed-distance routine ([`pair_supported`]); the error names the field, the value
    /// and the reason (for unsupported pairs: all of them at once, each with its bodies, then
    /// [`SUPPORTED_PAIRS`] and the `[contacts] exclude` list that leaves them out).
    pub fn from_spec(spec: &ModelSpec) -> Result<Model, FieldError> {
        build::build(spec, &|i| format!("body \"{}\" (bodies[{i}])", spec.bodies[i].name))
    }

    /// [`Model::from_spec`] with `body(i)` saying where `spec.bodies[i]` comes from in the
    /// messages that name bodies (`link "l1" (models[0]: x.sdf)` for a body from a model file).
    pub(crate) fn from_spec_described(
        spec: &ModelSpec,
        body: &dyn Fn(usize) -> String,
    ) -> Result<Model, FieldError> {
        build::build(spec, body)
    }

    /// Index of the body with this name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Names of the coordinates, in `q` order.
    pub fn coordinate_names(&self) -> Vec<String> {
        self.joints.iter().flat_map(|j| j.coordinate_names()).collect()
    }

    /// The robot joints, in `q_a` order (one coordinate each).
    pub fn robot_joints(&self) -> &[Joint] {
        &self.joints[self.joints.len() - self.n_a..]
    }

    /// Joint limits of the robot coordinates (in `q_a` order).
    pub fn robot_limits(&self) -> Vec<[f64; 2]> {
        self.robot_joints().iter().map(|j| j.limits).collect()
    }

    /// Whether some joint is a ball (quaternion) joint, so that `n_q != n_v`.
    pub fn has_ball_joint(&self) -> bool {
        self.n_q != self.n_v
    }

    /// Integrates `q+ = q (+) h v`: `q + h v` for prismatic and revolute joints, and
    /// `normalize(Q + h/2 [0; w] (x) Q)` (with `Q` normalized first) for ball joints.
    pub fn integrate<T: Real>(&self, q: &[T], v: &[T], h: f64, out: &mut [T]) {
        for j in &self.joints {
            let (i, k) = (j.q_index, j.v_index);
            match j.kind {
                JointKind::Ball => {
                    let next =
                        quat_integrate(&[q[i], q[i + 1], q[i + 2], q[i + 3]], &[v[k], v[k + 1], v[k + 2]], h);
                    out[i..i + 4].copy_from_slice(&next);
                }
                _ => out[i] = q[i] + v[k] * h,
            }
        }
    }

    /// The directional derivative of [`Model::integrate`] at `(q, v)` along `(dq, dv)` into `out`
    /// (length `n_q`): `dq + h dv` for prismatic and revolute joints, the derivative of the
    /// normalized quaternion update (renormalization included) for ball joints.
    pub fn integrate_derivative(
        &self,
        q: &[f64],
        v: &[f64],
        dq: &[f64],
        dv: &[f64],
        h: f64,
        out: &mut [f64],
    ) {
        use crate::math::Dual;
        for j in &self.joints {
            let (i, k) = (j.q_index, j.v_index);
            match j.kind {
                JointKind::Ball => {
                    let d = |x: f64, dx: f64| Dual::<1> { v: x, d: [dx] };
                    let qd = [
                        d(q[i], dq[i]),
                        d(q[i + 1], dq[i + 1]),
                        d(q[i + 2], dq[i + 2]),
                        d(q[i + 3], dq[i + 3]),
                    ];
                    let w = [d(v[k], dv[k]), d(v[k + 1], dv[k + 1]), d(v[k + 2], dv[k + 2])];
                    let next = quat_integrate(&qd, &w, h);
                    for c in 0..4 {
                        out[i + c] = next[c].d[0];
                    }
                }
                _ => out[i] = dq[i] + h * dv[k],
            }
        }
    }

    /// `q` with every quaternion normalized (a zero quaternion becomes the identity).
    pub fn normalize_q(&self, q: &mut [f64]) {
        for j in self.joints.iter().filter(|j| j.kind == JointKind::Ball) {
            let i = j.q_index;
            let n = q[i..i + 4].iter().map(|x| x * x).sum::<f64>().sqrt();
            if n > 0.0 && n.is_finite() {
                q[i..i + 4].iter_mut().for_each(|x| *x /= n);
            } else {
                q[i..i + 4].copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
            }
        }
    }

    /// Body name of a geometry (`world` for world-fixed ones).
    pub fn geometry_body_name(&self, g: usize) -> &str {
        match self.geometries[g].body {
            Some(b) => &self.bodies[b].name,
            None => "world",
        }
    }

    /// Object mass matrix `M_u` (`n_v_obj` x `n_v_obj`, row-major; kg, kg m^2) at the identity
    /// orientation of every quaternion joint; see [`Model::mass_varies`].
    pub fn mass_matrix(&self) -> &[f64] {
        &self.mass_matrix
    }

    /// Generalized gravity force on the object coordinates (`tau_u_ext`; N, N m).
    pub fn gravity_force(&self) -> &[f64] {
        &self.gravity_force
    }

    /// Whether `M_u` depends on `q`: an object with a ball joint and an inertia that is not a
    /// multiple of the identity (`diag(R I R', m I)`). The dynamics then evaluate it per step.
    pub fn mass_varies(&self) -> bool {
        self.mass_varies
    }

    /// Whether the object forces `tau_u_ext` depend on `q` (gravity on an articulated object or
    /// an offset centre of mass, or an elastic joint); the dynamics then evaluate them per step
    /// ([`Model::object_force_at`]).
    pub fn object_force_varies(&self) -> bool {
        self.force_varies
    }

    /// Whether the gravity force depends on `q`.
    pub fn gravity_varies(&self) -> bool {
        self.gravity_varies
    }

    /// Whether some object joint (prismatic or revolute) has a finite limit: the step then
    /// constrains it ([`crate::dynamics::Constraints`]).
    pub fn has_object_limits(&self) -> bool {
        self.joints.iter().any(|j| {
            self.bodies[j.body].role == Role::Object
                && j.kind != JointKind::Ball
                && j.limits.iter().any(|x| x.is_finite())
        })
    }

    /// Whether some object body moves with another (a link of an articulated object).
    pub fn has_articulated_object(&self) -> bool {
        self.bodies.iter().any(|b| b.role == Role::Object && b.parent.is_some())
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
