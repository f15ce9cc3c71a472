//! Capsule-capsule signed distance (closest points between the core segments).

use super::{SignedDistance, sphere_sphere};
use crate::math::{Pose, Real, V3};

/// Closest points between segments `p1 + s d1`, `p2 + t d2` (`s, t` in `[0, 1]`), following
/// Ericson, Real-Time Collision Detection, sec. 5.1.9. Clamped parameters are constants.
fn closest_params<T: Real>(p1: V3<T>, d1: V3<T>, p2: V3<T>, d2: V3<T>) -> (T, T) {
    let r = p1 - p2;
    let a = d1.norm2();
    let e = d2.norm2();
    let f = d2.dot(&r);
    let c = d1.dot(&r);
    let b = d1.dot(&d2);
    let denom = a * e - b * b;
    let clamp01 = |x: T| -> T {
        if x.re() < 0.0 {
            T::zero()
        } else if x.re() > 1.0 {
            T::one()
        } else {
            x
        }
    };
    let mut s = if denom.re() > 1e-12 * (a.re() * e.re()).max(1e-300) {
        clamp01((b * f - c * e) / denom)
    } else {
        T::zero()
    };
    let mut t = (b * s + f) / e;
    if t.re() < 0.0 {
        t = T::zero();
        s = clamp01(-c / a);
    } else if t.re() > 1.0 {
        t = T::one();
        s = clamp01((b - c) / a);
    }
    (s, t)
}

/// Signed distance between capsule A (`pose_a`, radius `ra`, half-length `la`) and capsule B.
#[inline]
pub fn capsule_capsule<T: Real>(
    pose_a: &Pose<T>,
    ra: f64,
    la: f64,
    pose_b: &Pose<T>,
    rb: f64,
    lb: f64,
    fallback: [f64; 3],
) -> SignedDistance<T> {
    let ends = |p: &Pose<T>, l: f64| {
        let p0 = p.apply(&V3::cst([-l, 0.0, 0.0]));
        let p1 = p.apply(&V3::cst([l, 0.0, 0.0]));
        (p0, p1 - p0)
    };
    let (a0, da) = ends(pose_a, la);
    let (b0, db) = ends(pose_b, lb);
    let (s, t) = closest_params(a0, da, b0, db);
    sphere_sphere(a0 + da.scale(s), ra, b0 + db.scale(t), rb, fallback)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::M3;

    #[test]
    fn crossing_and_parallel() {
        let a = Pose { rot: M3::identity(), pos: V3::cst([0.0, 0.0, 0.0]) };
        let b = Pose {
            rot: M3::rotation([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2),
            pos: V3::cst([0.2, 1.0, 0.0]),
        };
        // b's segment runs along y from 0.5 to 1.5 at x = 0.2; closest to a's segment at (0.2, 0).
        let c = capsule_capsule(&a, 0.1, 0.5, &b, 0.1, 0.5, [0.0, 0.0, 1.0]);
        assert!((c.phi - 0.3).abs() < 1e-12, "{:?}", c.phi);
        let b = Pose { rot: M3::identity(), pos: V3::cst([0.3, 0.5, 0.0]) };
        let c = capsule_capsule(&a, 0.1, 0.5, &b, 0.1, 0.5, [0.0, 0.0, 1.0]);
        assert!((c.phi - 0.3).abs() < 1e-12);
    }
}
