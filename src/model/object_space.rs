//! The object's configuration space and its tangent space (DESIGN.md section 7).
//!
//! Object poses are written in `q` coordinates (`n_u_obj` numbers: a unit quaternion
//! `[qw, qx, qy, qz]` per ball joint, one number per prismatic or revolute joint); differences
//! between poses, weights, command sensitivities and the reachability metric live in the tangent
//! space (`n_v_obj` numbers, in `v` order: a rotation vector per ball joint, one number per
//! scalar joint). For planar tasks both are the same `x, y, theta` and every map here is the
//! identity or a plain difference, computed exactly as before the tangent space existed.
//!
//! An [`ObjectLayout`] is the small description of the object coordinates these maps need; the
//! goal cost keeps a copy of it (it is evaluated in hot loops, without the model at hand).

use super::{FieldError, JointKind, Model, check_vec};
use crate::math::{Dual, Quat, Real, quat_conj, quat_exp, quat_from_rpy, quat_log, quat_mul, quat_normalize};

/// One block of object coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectBlock {
    /// A prismatic or revolute coordinate: `q[q]` and `v[v]` (m or rad).
    Scalar {
        /// Index in `q`.
        q: usize,
        /// Index in `v`.
        v: usize,
    },
    /// A ball joint: the unit quaternion `q[q..q + 4]` (w first) and the rotation vector
    /// `v[v..v + 3]` (rad, in the frame before the joint: the world frame for a free body).
    Ball {
        /// Index of `qw` in `q`.
        q: usize,
        /// Index of the first rotation-vector coordinate in `v`.
        v: usize,
    },
}

/// The layout of the object coordinates: which are quaternion blocks and where each block sits
/// in `q` (`n_q` = `n_u_obj` coordinates) and in the tangent space (`n_v` = `n_v_obj`).
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectLayout {
    /// Number of object position coordinates (`n_u_obj`).
    pub n_q: usize,
    /// Number of object tangent coordinates (`n_v_obj`).
    pub n_v: usize,
    /// The blocks, in `q` order.
    pub blocks: Vec<ObjectBlock>,
    /// Number of ball blocks (0 for planar tasks: every map is then coordinate-wise).
    pub balls: usize,
}

/// A quaternion with `|norm - 1|` above this is rejected as an input pose (a typo, not rounding).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

impl ObjectLayout {
    /// `n` scalar coordinates (what a planar object is).
    pub fn scalar(n: usize) -> ObjectLayout {
        ObjectLayout {
            n_q: n,
            n_v: n,
            blocks: (0..n).map(|i| ObjectBlock::Scalar { q: i, v: i }).collect(),
            balls: 0,
        }
    }

    /// The tangent-space error `e = target (-) x` (length `n_v`) of the pose `x` with respect to
    /// `target` (both `n_q` values in `q` coordinates; `x` may be longer, only its first `n_q`
    /// entries are read): `target - x` per scalar coordinate, and per ball block the rotation
    /// vector of `Q_target (x) Q_x^-1` (both normalized first; `Q` and `-Q` give the same error,
    /// angle in `[0, pi]`).
    #[inline]
    pub fn error(&self, target: &[f64], x: &[f64], out: &mut [f64]) {
        if self.balls == 0 {
            for i in 0..self.n_q {
                out[i] = target[i] - x[i];
            }
            return;
        }
        self.error_real(target, x, out);
    }

    /// [`ObjectLayout::error`] with `x` in any [`Real`] scalar (dual numbers give its exact
    /// derivatives with respect to `x`); `target` is a constant.
    pub fn error_real<T: Real>(&self, target: &[f64], x: &[T], out: &mut [T]) {
        for b in &self.blocks {
            match *b {
                ObjectBlock::Scalar { q, v } => out[v] = T::cst(target[q]) - x[q],
                ObjectBlock::Ball { q, v } => {
                    let t = [target[q], target[q + 1], target[q + 2], target[q + 3]];
                    let e = ball_error(&t, &[x[q], x[q + 1], x[q + 2], x[q + 3]]);
                    out[v..v + 3].copy_from_slice(&e);
                }
            }
        }
    }

    /// The weighted squared distance `sum_i w_i e_i^2` of `x` from `target` (`e` the
    /// [`ObjectLayout::error`], `weights` `n_v` values >= 0): `w_rot theta^2 + w_pos |dp|^2` for
    /// a free body with equal rotation and equal position weights.
    #[inline]
    pub fn distance(&self, target: &[f64], x: &[f64], weights: &[f64]) -> f64 {
        if self.balls == 0 {
            return target.iter().zip(weights).zip(x).map(|((g, w), x)| w * (g - x) * (g - x)).sum();
        }
        let mut e = [0.0; 3];
        let mut s = 0.0;
        for b in &self.blocks {
            match *b {
                ObjectBlock::Scalar { q, v } => {
                    let d = target[q] - x[q];
                    s += weights[v] * d * d;
                }
                ObjectBlock::Ball { q, v } => {
                    self.ball_block_error(target, x, q, &mut e);
                    for k in 0..3 {
                        s += weights[v + k] * e[k] * e[k];
                    }
                }
            }
        }
        s
    }

    fn ball_block_error(&self, target: &[f64], x: &[f64], q: usize, out: &mut [f64; 3]) {
        *out = ball_error(
            &[target[q], target[q + 1], target[q + 2], target[q + 3]],
            &[x[q], x[q + 1], x[q + 2], x[q + 3]],
        );
    }

    /// The gradient of [`ObjectLayout::distance`] with respect to `x` in `q` coordinates into
    /// `out` (length `n_q`): `-2 w_i (target_i - x_i)` per scalar coordinate, and per ball block
    /// the exact derivative (dual numbers) with respect to the four quaternion entries, the
    /// normalization included (so it has no component along `Q_x`).
    pub fn distance_gradient(&self, target: &[f64], x: &[f64], weights: &[f64], out: &mut [f64]) {
        if self.balls == 0 {
            for i in 0..self.n_q {
                out[i] = -2.0 * weights[i] * (target[i] - x[i]);
            }
            return;
        }
        for b in &self.blocks {
            match *b {
                ObjectBlock::Scalar { q, v } => out[q] = -2.0 * weights[v] * (target[q] - x[q]),
                ObjectBlock::Ball { q, v } => {
                    let t = [target[q], target[q + 1], target[q + 2], target[q + 3]];
                    let qx: [Dual<4>; 4] = std::array::from_fn(|k| Dual::var(x[q + k], k));
                    let e = ball_error(&t, &qx);
                    let mut s = Dual::<4>::default();
                    for k in 0..3 {
                        s += e[k] * e[k] * weights[v + k];
                    }
                    out[q..q + 4].copy_from_slice(&s.d);
                }
            }
        }
    }

    /// `x (+) delta` (`n_q` values into `out`): the pose reached from `x` by the tangent step
    /// `delta` (`n_v` values): `x + delta` per scalar coordinate, `exp(delta) (x) Q_x` per ball
    /// block (the update a world angular velocity `delta / h` makes in one step, to first order).
    pub fn retract(&self, x: &[f64], delta: &[f64], out: &mut [f64]) {
        for b in &self.blocks {
            match *b {
                ObjectBlock::Scalar { q, v } => out[q] = x[q] + delta[v],
                ObjectBlock::Ball { q, v } => {
                    let r = quat_mul(
                        &quat_exp(&[delta[v], delta[v + 1], delta[v + 2]]),
                        &quat_normalize(&quat4(x, q)),
                    );
                    out[q..q + 4].copy_from_slice(&r);
                }
            }
        }
    }

    /// The pose of sampling coordinates `s` (`n_v` values: roll, pitch, yaw (rad,
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)`) per ball block, the coordinate itself per scalar one)
    /// into `out` (`n_q` values). The object bounds of a task are boxes in these coordinates.
    pub fn from_sampling(&self, s: &[f64], out: &mut [f64]) {
        for b in &self.blocks {
            match *b {
                ObjectBlock::Scalar { q, v } => out[q] = s[v],
                ObjectBlock::Ball { q, v } => {
                    out[q..q + 4].copy_from_slice(&quat_from_rpy([s[v], s[v + 1], s[v + 2]]))
                }
            }
        }
    }

    /// Dimension of the KD-tree embedding ([`ObjectLayout::embed`]): `n_q`.
    pub fn embedding_dim(&self) -> usize {
        self.n_q
    }

    /// Number of sign variants a query needs ([`ObjectLayout::embed`]): `2^balls`.
    pub fn embedding_variants(&self) -> usize {
        1 << self.balls.min(16)
    }

    /// The KD-tree embedding `E(x)` (`n_q` values into `out`) with
    /// `|E_s(x) - E(c)|^2 <= |e(x, c)|^2` for the right sign variant `s`: scalar coordinates as
    /// they are, and a ball block as `2 Q` with `Q` normalized and its sign chosen: `variant`
    /// `None` canonicalizes (`w >= 0`; for stored points), `Some(bits)` flips ball block `k`'s
    /// canonical sign when bit `k` is set (queries try every variant). With `<Q_x, Q_c> >= 0`,
    /// `|2 Q_x - 2 Q_c|^2 = 8 (1 - cos(theta / 2)) = 16 sin^2(theta / 4) <= theta^2`.
    pub fn embed(&self, x: &[f64], variant: Option<usize>, out: &mut [f64]) {
        if self.balls == 0 {
            out[..self.n_q].copy_from_slice(&x[..self.n_q]);
            return;
        }
        let mut k = 0;
        for b in &self.blocks {
            match *b {
                ObjectBlock::Scalar { q, .. } => out[q] = x[q],
                ObjectBlock::Ball { q, .. } => {
                    let mut r = quat_normalize(&quat4(x, q));
                    let mut sign = if r[0] < 0.0 { -2.0 } else { 2.0 };
                    if variant.is_some_and(|bits| bits >> k & 1 == 1) {
                        sign = -sign;
                    }
                    r.iter_mut().for_each(|c| *c *= sign);
                    out[q..q + 4].copy_from_slice(&r);
                    k += 1;
                }
            }
        }
    }

    /// Checks an object pose in `q` coordinates: every quaternion block has a norm within
    /// [`QUATERNION_NORM_TOLERANCE`] of 1; the error names the block's first index and its norm.
    pub fn check_quaternions(&self, x: &[f64]) -> Result<(), (usize, f64)> {
        for b in &self.blocks {
            if let ObjectBlock::Ball { q, .. } = *b {
                let n = quat4(x, q).iter().map(|c| c * c).sum::<f64>().sqrt();
                if !(n.is_finite() && (n - 1.0).abs() <= QUATERNION_NORM_TOLERANCE) {
                    return Err((q, n));
                }
            }
        }
        Ok(())
    }

    /// Checks an object pose named `what`: `n_q` finite values whose quaternion blocks have a
    /// norm within [`QUATERNION_NORM_TOLERANCE`] of 1 (the error names the block, e.g.
    /// `goal[0..4]`, its values and its norm).
    pub fn check_pose(&self, what: &str, x: &[f64]) -> Result<(), FieldError> {
        check_vec(what, x, self.n_q)?;
        self.check_quaternions(x).map_err(|(q, n)| {
            FieldError::new(
                format!("{what}[{q}..{}]", q + 4),
                &x[q..q + 4],
                format!(
                    "a unit quaternion [w, x, y, z] is expected (norm within {QUATERNION_NORM_TOLERANCE} of 1), its norm is {n}"
                ),
            )
        })
    }

    /// Normalizes every quaternion block of `x` in place.
    pub fn normalize(&self, x: &mut [f64]) {
        for b in &self.blocks {
            if let ObjectBlock::Ball { q, .. } = *b {
                let n = quat4(x, q).iter().map(|c| c * c).sum::<f64>().sqrt();
                if n > 0.0 && n.is_finite() && n != 1.0 {
                    x[q..q + 4].iter_mut().for_each(|c| *c /= n);
                }
            }
        }
    }
}

fn quat4<T: Copy>(x: &[T], q: usize) -> Quat<T> {
    [x[q], x[q + 1], x[q + 2], x[q + 3]]
}

/// The rotation vector of `normalize(Q_t) (x) normalize(Q_x)^-1`.
#[inline]
fn ball_error<T: Real>(t: &Quat<f64>, x: &Quat<T>) -> [T; 3] {
    let t = quat_normalize(t);
    let t: Quat<T> = [T::cst(t[0]), T::cst(t[1]), T::cst(t[2]), T::cst(t[3])];
    quat_log(&quat_mul(&t, &quat_conj(&quat_normalize(x))))
}

impl Model {
    /// The layout of the object coordinates ([`ObjectLayout`]).
    pub fn object_layout(&self) -> ObjectLayout {
        let mut blocks = Vec::new();
        let mut balls = 0;
        for j in self.joints.iter().filter(|j| j.q_index < self.n_u_obj) {
            blocks.push(match j.kind {
                JointKind::Ball => {
                    balls += 1;
                    ObjectBlock::Ball { q: j.q_index, v: j.v_index }
                }
                _ => ObjectBlock::Scalar { q: j.q_index, v: j.v_index },
            });
        }
        blocks.sort_by_key(|b| match b {
            ObjectBlock::Scalar { q, .. } | ObjectBlock::Ball { q, .. } => *q,
        });
        ObjectLayout { n_q: self.n_u_obj, n_v: self.n_v_obj, blocks, balls }
    }

    /// The tangent-space object error `target (-) x` (`n_v_obj` values into `out`; see
    /// [`ObjectLayout::error`]).
    pub fn object_error(&self, target: &[f64], x: &[f64], out: &mut [f64]) {
        self.object_layout().error(target, x, out)
    }

    /// The weighted squared object distance `sum_i w_i e_i^2` (`weights`: `n_v_obj` values >= 0;
    /// see [`ObjectLayout::distance`]).
    pub fn object_distance(&self, target: &[f64], x: &[f64], weights: &[f64]) -> f64 {
        self.object_layout().distance(target, x, weights)
    }

    /// The object pose (`n_u_obj` values) of sampling coordinates `s` (`n_v_obj` values; see
    /// [`ObjectLayout::from_sampling`]).
    pub fn object_from_sampling(&self, s: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n_u_obj];
        self.object_layout().from_sampling(s, &mut out);
        out
    }

    /// The translational coordinates of each object body that has a ball joint or translates
    /// (the `q` indices of its prismatic joints, grouped by body); a free body gives its `x, y,
    /// z`, a planar one its two in-plane coordinates.
    pub fn object_origins(&self) -> Vec<Vec<usize>> {
        let mut out: Vec<(usize, Vec<usize>)> = Vec::new();
        for j in self.joints.iter().filter(|j| j.q_index < self.n_u_obj) {
            if let JointKind::Prismatic { .. } = j.kind {
                match out.iter_mut().find(|(b, _)| *b == j.body) {
                    Some((_, v)) => v.push(j.q_index),
                    None => out.push((j.body, vec![j.q_index])),
                }
            }
        }
        out.into_iter().map(|(_, v)| v).collect()
    }
}
