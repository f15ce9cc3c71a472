//! Sphere-sphere signed distance.

use super::SignedDistance;
use crate::math::{Real, V3};

/// Signed distance between a sphere A (centre `ca`, radius `ra`) and a sphere B (`cb`, `rb`).
#[inline]
pub fn sphere_sphere<T: Real>(
    ca: V3<T>,
    ra: f64,
    cb: V3<T>,
    rb: f64,
    fallback: [f64; 3],
) -> SignedDistance<T> {
    let d = ca - cb;
    let dist2 = d.norm2();
    let (dist, normal) = if dist2.re() > 1e-24 {
        let dist = dist2.sqrt();
        (dist, d.scale(T::one() / dist))
    } else {
        (T::zero(), V3::cst(fallback))
    };
    SignedDistance { phi: dist - (ra + rb), normal, p_a: ca - normal * ra, p_b: cb + normal * rb }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apart_and_penetrating() {
        let c = sphere_sphere(
            V3::<f64>::cst([1.0, 0.0, 0.0]),
            0.3,
            V3::cst([0.0, 0.0, 0.0]),
            0.2,
            [0.0, 0.0, 1.0],
        );
        assert!((c.phi - 0.5).abs() < 1e-15);
        assert_eq!(c.normal.re(), [1.0, 0.0, 0.0]);
        assert_eq!(c.p_a.re(), [0.7, 0.0, 0.0]);
        assert_eq!(c.p_b.re(), [0.2, 0.0, 0.0]);
        let c = sphere_sphere(
            V3::<f64>::cst([0.0, 0.3, 0.0]),
            0.3,
            V3::cst([0.0, 0.0, 0.0]),
            0.2,
            [0.0, 0.0, 1.0],
        );
        assert!((c.phi + 0.2).abs() < 1e-15);
        let gap = c.p_a - c.p_b;
        assert!((gap.y - c.phi).abs() < 1e-15);
    }
}
