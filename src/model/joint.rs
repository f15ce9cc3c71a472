//! Elementary joints.
//!
//! A body's motion relative to its parent is a chain of elementary joints applied in order after
//! the body's fixed `origin` offset. A planar joint is the chain prismatic(e1), prismatic(e2),
//! revolute(normal); a 3D free joint is prismatic(x), prismatic(y), prismatic(z), ball. A
//! prismatic or revolute joint owns one position coordinate (index into `q`) and one velocity
//! coordinate (index into `v`); a ball joint owns four position coordinates (a unit quaternion)
//! and three velocity coordinates (an angular velocity), so `n_q != n_v` for models with one.

/// Kind of an elementary joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Translation along a unit axis given in the frame before the joint.
    Prismatic {
        /// Unit axis (3D, in the frame before the joint).
        axis: [f64; 3],
    },
    /// Rotation about a unit axis through the origin of the frame before the joint.
    Revolute {
        /// Unit axis (3D, in the frame before the joint).
        axis: [f64; 3],
    },
    /// Free rotation about the origin of the frame before the joint: position coordinates the
    /// unit quaternion `[qw, qx, qy, qz]` of the body in that frame, velocity coordinates the
    /// angular velocity in that frame (for a free object: the world frame).
    Ball,
}

impl JointKind {
    /// Number of position coordinates (1, or 4 for a ball joint).
    pub fn nq(&self) -> usize {
        if matches!(self, JointKind::Ball) { 4 } else { 1 }
    }
    /// Number of velocity coordinates (1, or 3 for a ball joint).
    pub fn nv(&self) -> usize {
        if matches!(self, JointKind::Ball) { 3 } else { 1 }
    }
}

/// An elementary joint with its coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Coordinate name (e.g. `box_x`, `right_j1`), unique in the model. A ball joint's four
    /// coordinates are named `<name>w`, `<name>x`, `<name>y`, `<name>z` (e.g. `ball_qw`).
    pub name: String,
    /// Kind and axis.
    pub kind: JointKind,
    /// Index of the body the joint moves.
    pub body: usize,
    /// Index of its (first) position coordinate in `q`.
    pub q_index: usize,
    /// Index of its (first) velocity coordinate in `v`.
    pub v_index: usize,
    /// Position limits `[lower, upper]` (m or rad); `[-inf, inf]` when unlimited. A robot
    /// joint's are not part of the dynamics (samplers and planners respect them); an object
    /// joint's are constraints of the step near them (`contacts.limit_tolerance`).
    pub limits: [f64; 2],
    /// Stiffness of the position controller (N/m or N m/rad), robots only; `0` for objects.
    pub kp: f64,
    /// Effort limit of the actuator (N or N m), robots only, when the task or model file gives
    /// one; the second-order simulator clamps the joint's torque to it, and the planner's
    /// `dynamics.effort_rule` keeps the settled squeeze within it.
    pub effort: Option<f64>,
    /// Elastic joint (objects only): stiffness `k` (N/m or N m/rad, >= 0; 0: no spring). The
    /// step adds the spring implicitly: `h^2 k` to the joint's diagonal of `Q` and
    /// `-h k (q - rest)` to its `tau`.
    pub stiffness: f64,
    /// Rest position of the spring (m or rad); 0 unless given.
    pub rest: f64,
    /// Viscous damping `d` (N s/m or N m s/rad, >= 0), objects only: `h d` on the joint's
    /// diagonal of `Q`.
    pub damping: f64,
}

impl Joint {
    /// Names of its position coordinates.
    pub fn coordinate_names(&self) -> Vec<String> {
        match self.kind {
            JointKind::Ball => ["w", "x", "y", "z"].iter().map(|c| format!("{}{c}", self.name)).collect(),
            _ => vec![self.name.clone()],
        }
    }
}
