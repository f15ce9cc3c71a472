//! Sphere-capsule signed distance.

use super::{SignedDistance, sphere_sphere};
use crate::math::{Pose, Real, V3};

/// Signed distance between a sphere A (centre `c`, radius `r`) and a capsule B at `pose`
/// (segment along the frame's first axis from `-half_length` to `+half_length`, radius `rc`).
#[inline]
pub fn sphere_capsule<T: Real>(
    c: V3<T>,
    r: f64,
    pose: &Pose<T>,
    rc: f64,
    half_length: f64,
    fallback: [f64; 3],
) -> SignedDistance<T> {
    let l = pose.apply_inv(&c);
    let s = l.x.re().clamp(-half_length, half_length);
    let core_local = if l.x.re() == s {
        V3::new(l.x, T::zero(), T::zero())
    } else {
        V3::new(T::cst(s), T::zero(), T::zero())
    };
    let core = pose.apply(&core_local);
    sphere_sphere(c, r, core, rc, fallback)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::M3;

    #[test]
    fn side_and_cap() {
        let pose = Pose { rot: M3::identity(), pos: V3::cst([0.0, 0.0, 0.0]) };
        let c = sphere_capsule(V3::<f64>::cst([0.2, 0.5, 0.0]), 0.1, &pose, 0.1, 0.5, [0.0, 0.0, 1.0]);
        assert!((c.phi - 0.3).abs() < 1e-15);
        assert_eq!(c.normal.re(), [0.0, 1.0, 0.0]);
        let c = sphere_capsule(V3::<f64>::cst([1.0, 0.0, 0.0]), 0.1, &pose, 0.1, 0.5, [0.0, 0.0, 1.0]);
        assert!((c.phi - 0.3).abs() < 1e-15);
        assert_eq!(c.p_b.re(), [0.6, 0.0, 0.0]);
    }
}
