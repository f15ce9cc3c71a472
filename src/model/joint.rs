//! Elementary one-degree-of-freedom joints.
//!
//! A body's motion relative to its parent is a chain of elementary joints applied in order after
//! the body's fixed `origin` offset. A planar joint is the chain prismatic(e1), prismatic(e2),
//! revolute(normal). Each joint owns one position coordinate (index into `q`) and one velocity
//! coordinate (index into `v`); the two are kept apart so that joints with `n_q != n_v`
//! (quaternion free joints) fit the same model.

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
}

/// An elementary joint with its coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Coordinate name (e.g. `box_x`, `right_j1`), unique in the model.
    pub name: String,
    /// Kind and axis.
    pub kind: JointKind,
    /// Index of the body the joint moves.
    pub body: usize,
    /// Index of its position coordinate in `q`.
    pub q_index: usize,
    /// Index of its velocity coordinate in `v`.
    pub v_index: usize,
    /// Position limits `[lower, upper]` (m or rad); `[-inf, inf]` when unlimited. Limits are
    /// not part of the dynamics; samplers and planners respect them.
    pub limits: [f64; 2],
    /// Stiffness of the position controller (N/m or N m/rad), robots only; `0` for objects.
    pub kp: f64,
}
