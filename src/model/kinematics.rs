//! Forward kinematics and point Jacobians, generic over the scalar so that the same code gives
//! values (`f64`) and exact derivatives with respect to `q` (dual numbers).

use super::{JointKind, Model};
use crate::math::{M3, Pose, Real, V3, quat_to_rot};

/// The identity rotation (rows).
pub(crate) const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// World frames of every body and joint at one configuration.
#[derive(Clone, Debug, Default)]
pub struct Frames<T> {
    /// World pose of each body.
    pub body: Vec<Pose<T>>,
    /// World direction of each joint axis.
    pub joint_axis: Vec<V3<T>>,
    /// A world point on each joint axis (the origin of the frame before the joint).
    pub joint_origin: Vec<V3<T>>,
    /// World orientation of the frame before each ball joint (the identity for other joints;
    /// empty when the model has no ball joint).
    pub joint_frame: Vec<M3<T>>,
}

impl Model {
    /// Computes the world frames at `q` (length `n_q`) into `out`, reusing its buffers.
    pub fn frames_into<T: Real>(&self, q: &[T], out: &mut Frames<T>) {
        out.body.clear();
        out.joint_axis.clear();
        out.joint_axis.resize(self.joints.len(), V3::zero());
        out.joint_origin.clear();
        out.joint_origin.resize(self.joints.len(), V3::zero());
        out.joint_frame.clear();
        if self.has_ball_joint() {
            out.joint_frame.resize(self.joints.len(), M3::identity());
        }
        for b in &self.bodies {
            let parent = match b.parent {
                Some(p) => out.body[p],
                None => Pose::identity(),
            };
            let rot =
                if b.origin_rot == IDENTITY { parent.rot } else { parent.rot.mul_m(&M3::cst(b.origin_rot)) };
            let mut pose = Pose { rot, pos: parent.apply(&V3::cst(b.origin)) };
            for &j in &b.joints {
                let joint = &self.joints[j];
                let qj = q[joint.q_index];
                match joint.kind {
                    JointKind::Prismatic { axis } => {
                        let aw = pose.rot.mul_v(&V3::cst(axis));
                        out.joint_axis[j] = aw;
                        out.joint_origin[j] = pose.pos;
                        pose.pos = pose.pos + aw.scale(qj);
                    }
                    JointKind::Revolute { axis } => {
                        out.joint_axis[j] = pose.rot.mul_v(&V3::cst(axis));
                        out.joint_origin[j] = pose.pos;
                        pose.rot = pose.rot.mul_m(&M3::rotation(axis, qj));
                    }
                    JointKind::Ball => {
                        let i = joint.q_index;
                        out.joint_frame[j] = pose.rot;
                        out.joint_origin[j] = pose.pos;
                        pose.rot = pose.rot.mul_m(&quat_to_rot(&[q[i], q[i + 1], q[i + 2], q[i + 3]]));
                    }
                }
            }
            out.body.push(pose);
        }
    }

    /// World pose of geometry `g`.
    #[inline]
    pub fn geometry_pose<T: Real>(&self, frames: &Frames<T>, g: usize) -> Pose<T> {
        let geom = &self.geometries[g];
        let local = Pose { rot: M3::cst(rot_rows(&geom.local)), pos: V3::cst(geom.local.pos.re()) };
        match geom.body {
            Some(b) => frames.body[b].compose(&local),
            None => local,
        }
    }

    /// Adds `sign * J(p)` to `cols` (one 3-vector per velocity coordinate), where `J(p)` is the
    /// translational Jacobian of the world point `p` moving with `body` (`None`: the world, zero).
    #[inline]
    pub fn add_point_jacobian<T: Real>(
        &self,
        frames: &Frames<T>,
        body: Option<usize>,
        p: &V3<T>,
        sign: f64,
        cols: &mut [V3<T>],
    ) {
        let Some(b) = body else { return };
        for &j in self.chain(b) {
            let joint = &self.joints[j];
            let axis = frames.joint_axis[j];
            let c = match joint.kind {
                JointKind::Prismatic { .. } => axis,
                JointKind::Revolute { .. } => axis.cross(&(*p - frames.joint_origin[j])),
                JointKind::Ball => {
                    // Angular velocity w in the frame before the joint: v_p = (R w) x r.
                    let (r, rot) = (*p - frames.joint_origin[j], &frames.joint_frame[j]);
                    for k in 0..3 {
                        let c = rot.col(k).cross(&r);
                        cols[joint.v_index + k] = cols[joint.v_index + k] + c * sign;
                    }
                    continue;
                }
            };
            cols[joint.v_index] = cols[joint.v_index] + c * sign;
        }
    }
}

fn rot_rows(p: &Pose<f64>) -> [[f64; 3]; 3] {
    [p.rot.r[0].re(), p.rot.r[1].re(), p.rot.r[2].re()]
}
