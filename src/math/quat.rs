//! Unit quaternions `[w, x, y, z]` (w first, Hamilton convention), generic over [`Real`] so that
//! the free-body kinematics and integration carry exact derivatives with dual numbers.
//!
//! Written here rather than taken from nalgebra because nalgebra's `UnitQuaternion` is not generic
//! over our dual-number scalar; the visualization layer uses nalgebra's for plain `f64`.

use super::{M3, Real, V3};

/// A quaternion `[w, x, y, z]`.
pub type Quat<T> = [T; 4];

/// `q / |q|`; the caller guarantees `q != 0`.
#[inline]
pub fn quat_normalize<T: Real>(q: &Quat<T>) -> Quat<T> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let inv = T::one() / n;
    [q[0] * inv, q[1] * inv, q[2] * inv, q[3] * inv]
}

/// The Hamilton product `a (x) b`.
#[inline]
pub fn quat_mul<T: Real>(a: &Quat<T>, b: &Quat<T>) -> Quat<T> {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// The conjugate (the inverse of a unit quaternion).
#[inline]
pub fn quat_conj<T: Real>(q: &Quat<T>) -> Quat<T> {
    [q[0], -q[1], -q[2], -q[3]]
}

/// The rotation matrix of the unit quaternion `q` (normalized first).
#[inline]
pub fn quat_to_rot<T: Real>(q: &Quat<T>) -> M3<T> {
    let [w, x, y, z] = quat_normalize(q);
    let two = 2.0;
    M3 {
        r: [
            V3::new(T::one() - (y * y + z * z) * two, (x * y - w * z) * two, (x * z + w * y) * two),
            V3::new((x * y + w * z) * two, T::one() - (x * x + z * z) * two, (y * z - w * x) * two),
            V3::new((x * z - w * y) * two, (y * z + w * x) * two, T::one() - (x * x + y * y) * two),
        ],
    }
}

/// One step of a body rotating at angular velocity `w` (in the frame the quaternion is expressed
/// in) for time `h`: `normalize(q + h/2 [0; w] (x) q)`, with `q` normalized first.
#[inline]
pub fn quat_integrate<T: Real>(q: &Quat<T>, w: &[T; 3], h: f64) -> Quat<T> {
    let q = quat_normalize(q);
    let dq = quat_mul(&[T::zero(), w[0], w[1], w[2]], &q);
    let half = 0.5 * h;
    quat_normalize(&[q[0] + dq[0] * half, q[1] + dq[1] * half, q[2] + dq[2] * half, q[3] + dq[3] * half])
}

/// The rotation vector (axis times angle, angle in `[0, pi]`) of a unit quaternion; `q` and `-q`
/// give the same vector.
#[inline]
pub fn quat_log<T: Real>(q: &Quat<T>) -> [T; 3] {
    let q = if q[0].re() < 0.0 { [-q[0], -q[1], -q[2], -q[3]] } else { *q };
    let s2 = q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if s2.re() < 1e-24 {
        // theta = 2 atan2(s, w) ~ 2 s / w: the vector is 2 (x, y, z) / w to first order.
        let k = T::cst(2.0) / q[0];
        return [q[1] * k, q[2] * k, q[3] * k];
    }
    let s = s2.sqrt();
    let theta = s.atan2(q[0]) * 2.0;
    let k = theta / s;
    [q[1] * k, q[2] * k, q[3] * k]
}

/// The unit quaternion of the rotation vector `r` (inverse of [`quat_log`]).
pub fn quat_exp(r: &[f64; 3]) -> Quat<f64> {
    let theta = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if theta < 1e-12 {
        return quat_normalize(&[1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]]);
    }
    let k = (0.5 * theta).sin() / theta;
    [(0.5 * theta).cos(), r[0] * k, r[1] * k, r[2] * k]
}

/// The quaternion of roll-pitch-yaw angles (rad), `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn quat_from_rpy(rpy: [f64; 3]) -> Quat<f64> {
    let (sr, cr) = (0.5 * rpy[0]).sin_cos();
    let (sp, cp) = (0.5 * rpy[1]).sin_cos();
    let (sy, cy) = (0.5 * rpy[2]).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// The rotation matrix of roll-pitch-yaw angles (rad), `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rot_from_rpy(rpy: [f64; 3]) -> [[f64; 3]; 3] {
    let m = quat_to_rot(&quat_from_rpy(rpy));
    [m.r[0].re(), m.r[1].re(), m.r[2].re()]
}

/// The rotation angle between two orientations, `2 acos |<a, b>|` (rad, in `[0, pi]`; `q` and
/// `-q` are the same orientation). Both are normalized first.
pub fn quat_angle(a: &Quat<f64>, b: &Quat<f64>) -> f64 {
    let (a, b) = (quat_normalize(a), quat_normalize(b));
    let c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]).abs().min(1.0);
    2.0 * c.acos()
}
