//! Sphere-box signed distance (boxes with an infinite half-extent are prisms).

use super::SignedDistance;
use crate::math::{Pose, Real, V3};

/// Signed distance between a sphere A (centre `c`, radius `r`) and a box B at `pose` with
/// half-extents `half` (an infinite half-extent makes the box a prism along that axis). Inside the
/// box the nearest face gives the normal.
#[inline]
pub fn sphere_box<T: Real>(
    c: V3<T>,
    r: f64,
    pose: &Pose<T>,
    half: &[f64; 3],
    fallback: [f64; 3],
) -> SignedDistance<T> {
    let l = pose.apply_inv(&c);
    let mut closest = l;
    let mut outside = false;
    for k in 0..3 {
        let lk = l.get(k).re();
        if lk > half[k] {
            closest.set(k, T::cst(half[k]));
            outside = true;
        } else if lk < -half[k] {
            closest.set(k, T::cst(-half[k]));
            outside = true;
        }
    }
    let d = l - closest;
    let dist2 = d.norm2();
    // Outside by more than 1e-12 m: the closest feature's normal. Closer (or inside), the nearest
    // face's: d / |d| would divide by a distance of the order of the rounding error, and its
    // derivative lose every digit (the same threshold as sphere-sphere's coincident centres).
    let (phi_core, n_local, witness_local) = if outside && dist2.re() > 1e-24 {
        let dist = dist2.sqrt();
        (dist, d.scale(T::one() / dist), closest)
    } else {
        // Nearest face among the finite axes (on the surface: the face the centre is outside of,
        // its depth negative).
        let mut best = usize::MAX;
        let mut best_depth = f64::INFINITY;
        for k in 0..3 {
            if half[k].is_finite() {
                let depth = half[k] - l.get(k).re().abs();
                if depth < best_depth {
                    best_depth = depth;
                    best = k;
                }
            }
        }
        if best == usize::MAX {
            // A box infinite along every axis contains everything: no meaningful face.
            let n = V3::cst(fallback);
            return SignedDistance { phi: T::cst(-1e9), normal: n, p_a: c - n * r, p_b: c };
        }
        let s = if l.get(best).re() >= 0.0 { 1.0 } else { -1.0 };
        let mut n = V3::zero();
        n.set(best, T::cst(s));
        let mut w = l;
        w.set(best, T::cst(s * half[best]));
        (-(T::cst(half[best]) - l.get(best).abs()), n, w)
    };
    let normal = pose.rot.mul_v(&n_local);
    SignedDistance { phi: phi_core - r, normal, p_a: c - normal * r, p_b: pose.apply(&witness_local) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::M3;

    fn square(theta: f64) -> Pose<f64> {
        Pose { rot: M3::rotation([0.0, 0.0, 1.0], theta), pos: V3::cst([0.0, 0.0, 0.0]) }
    }
    const HALF: [f64; 3] = [0.5, 0.5, f64::INFINITY];

    #[test]
    fn face_corner_and_inside() {
        // Face region: left of the square.
        let c = sphere_box(V3::<f64>::cst([-0.8, 0.1, 0.0]), 0.1, &square(0.0), &HALF, [1.0, 0.0, 0.0]);
        assert!((c.phi - 0.2).abs() < 1e-15);
        assert_eq!(c.normal.re(), [-1.0, 0.0, 0.0]);
        assert_eq!(c.p_b.re(), [-0.5, 0.1, 0.0]);
        // Corner region.
        let c = sphere_box(V3::<f64>::cst([0.8, 0.9, 0.0]), 0.1, &square(0.0), &HALF, [1.0, 0.0, 0.0]);
        assert!((c.phi - (0.3f64.powi(2) + 0.4f64.powi(2)).sqrt() + 0.1).abs() < 1e-15);
        // Penetrating: the nearest face gives the normal, and p_a - p_b = phi n.
        let c = sphere_box(V3::<f64>::cst([0.45, 0.1, 0.0]), 0.1, &square(0.0), &HALF, [1.0, 0.0, 0.0]);
        assert!((c.phi + 0.15).abs() < 1e-15);
        assert_eq!(c.normal.re(), [1.0, 0.0, 0.0]);
        let g = c.p_a - c.p_b;
        assert!((g.x - c.phi).abs() < 1e-15 && g.y.abs() < 1e-15);
        // Rotated box.
        let c = sphere_box(
            V3::<f64>::cst([0.0, -1.0, 0.0]),
            0.1,
            &square(std::f64::consts::FRAC_PI_4),
            &HALF,
            [1.0, 0.0, 0.0],
        );
        assert!((c.phi - (1.0 - 0.5 * 2f64.sqrt() - 0.1)).abs() < 1e-12);
    }
}
