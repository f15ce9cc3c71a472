//! The intermediate description of a model file that both parsers fill (`sdf`, `urdf`) and
//! `convert` turns into [`super::BodySpec`]s, with the small 3D helpers they share.

use crate::math::{M3, Pose, V3, rot_from_rpy};

/// A model as read from a file, before conversion to [`super::BodySpec`]s.
#[derive(Clone, Debug, Default)]
pub(super) struct RawModel {
    /// Links in file order.
    pub links: Vec<RawLink>,
    /// Joints in file order.
    pub joints: Vec<RawJoint>,
}

/// A link.
#[derive(Clone, Debug)]
pub(super) struct RawLink {
    /// Name.
    pub name: String,
    /// Where it is, for errors (`line 12: link "x"`).
    pub at: String,
    /// Mass properties, if the file gives them.
    pub inertial: Option<RawInertial>,
    /// Collision geometry.
    pub collisions: Vec<RawCollision>,
}

/// Mass properties of a link.
#[derive(Clone, Debug)]
pub(super) struct RawInertial {
    /// Where it is, for errors.
    pub at: String,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the link's axes (kg m^2).
    pub inertia: [[f64; 3]; 3],
}

/// A collision element.
#[derive(Clone, Debug)]
pub(super) struct RawCollision {
    /// Name within its link.
    pub name: String,
    /// Where it is, for errors (`line 40: link "x" collision "y"`).
    pub at: String,
    /// Pose of the geometry frame in the link frame.
    pub pose: Pose<f64>,
    /// Shape.
    pub geometry: RawGeometry,
    /// Friction coefficient, if the file gives one.
    pub friction: Option<f64>,
}

/// A collision shape as written.
#[derive(Clone, Debug)]
pub(super) enum RawGeometry {
    /// Sphere of this radius (m).
    Sphere(f64),
    /// Box with these side lengths (m).
    Box([f64; 3]),
    /// Capsule: radius and core length (m), along the geometry frame's z axis.
    Capsule(f64, f64),
    /// Anything else (the element name).
    Unsupported(String),
}

/// Joint types.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum RawJointKind {
    /// Revolute.
    Revolute,
    /// Prismatic.
    Prismatic,
    /// Fixed.
    Fixed,
    /// Continuous (revolute without limits).
    Continuous,
    /// Anything else (the type as written).
    Other(String),
}

/// A joint.
#[derive(Clone, Debug)]
pub(super) struct RawJoint {
    /// Name.
    pub name: String,
    /// Where it is, for errors.
    pub at: String,
    /// Type.
    pub kind: RawJointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Pose of the child link frame (= the joint frame) in the parent link frame at `q = 0`.
    pub parent_to_child: Pose<f64>,
    /// Axis in the child link frame at `q = 0` (not normalized).
    pub axis: [f64; 3],
    /// Limits `[lower, upper]` if the file gives them.
    pub limits: Option<[f64; 2]>,
    /// Effort limit (N m or N) if the file gives a positive one (SDF `<limit><effort>`, URDF
    /// `<limit effort>`; SDF's -1 and URDF's 0 mean none).
    pub effort: Option<f64>,
    /// Spring stiffness (N m/rad or N/m), spring reference (rad or m) and damping (N m s/rad or
    /// N s/m) as the file gives them (SDF `<axis><dynamics>` `spring_stiffness`,
    /// `spring_reference`, `damping`; URDF `<dynamics damping>`).
    pub dynamics: [Option<f64>; 3],
}

// ---------------------------------------------------------------------------------------------
// Small 3D helpers.

/// The inverse of a rigid transform.
pub(super) fn pose_inverse(p: &Pose<f64>) -> Pose<f64> {
    let rt = transpose(&p.rot);
    Pose { rot: rt, pos: -rt.mul_v(&p.pos) }
}

/// The transpose of a matrix.
pub(super) fn transpose(m: &M3<f64>) -> M3<f64> {
    M3 { r: [m.col(0), m.col(1), m.col(2)] }
}

/// The pose of `xyz` and roll-pitch-yaw angles (rad).
pub(super) fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose<f64> {
    Pose { rot: M3::cst(rot_from_rpy(rpy)), pos: V3::cst(xyz) }
}

/// Roll, pitch, yaw (rad) of a rotation, `R = Rz(yaw) Ry(pitch) Rx(roll)`, pitch in
/// `[-pi/2, pi/2]` (yaw 0 at gimbal lock).
pub(super) fn rpy_from_rot(m: &M3<f64>) -> [f64; 3] {
    let r = |i: usize, j: usize| m.r[i].get(j);
    let c = (r(0, 0) * r(0, 0) + r(1, 0) * r(1, 0)).sqrt();
    let pitch = (-r(2, 0)).atan2(c);
    if c > 1e-10 {
        [r(2, 1).atan2(r(2, 2)), pitch, r(1, 0).atan2(r(0, 0))]
    } else {
        // cos(pitch) = 0: only roll - yaw (pitch > 0) or roll + yaw (pitch < 0) is defined.
        [(-r(1, 2)).atan2(r(1, 1)), pitch, 0.0]
    }
}

/// `R I R'`.
fn rotate_inertia(rot: &M3<f64>, i: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let ri = rot.mul_m(&M3::cst(*i));
    let out = ri.mul_m(&transpose(rot));
    [out.r[0].re(), out.r[1].re(), out.r[2].re()]
}

/// The inertia matrix of the six components.
pub(super) fn inertia_matrix(ixx: f64, ixy: f64, ixz: f64, iyy: f64, iyz: f64, izz: f64) -> [[f64; 3]; 3] {
    [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
}

/// The inertia about the centre of mass in the link's axes from one given in a frame rotated by
/// `rot` relative to the link.
pub(super) fn inertia_in_link(rot: &M3<f64>, i: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    rotate_inertia(rot, i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_round_trip() {
        for rpy in [
            [0.1, -0.2, 0.3],
            [3.1, -1.48353, 1.57],
            [0.3, std::f64::consts::FRAC_PI_2, 0.0],
            [-0.7, -std::f64::consts::FRAC_PI_2, 0.0],
        ] {
            let m = M3::<f64>::cst(rot_from_rpy(rpy));
            let back = M3::<f64>::cst(rot_from_rpy(rpy_from_rot(&m)));
            for i in 0..3 {
                for j in 0..3 {
                    assert!((m.r[i].get(j) - back.r[i].get(j)).abs() < 1e-12, "{rpy:?}");
                }
            }
        }
    }
}
