//! Signed distances between pairs of shapes, with unit normal and witness points, generic over
//! the scalar (so dual numbers give their exact derivatives with respect to the poses).
//!
//! Convention: for a pair (A, B), `phi` is the signed distance (negative in penetration), `normal`
//! the unit vector from B to A, `p_a` / `p_b` the witness points on A and B, so that
//! `p_a - p_b = phi * normal` whether the shapes are apart or penetrating.

mod capsule_capsule;
mod outline;
mod sphere_box;
mod sphere_capsule;
mod sphere_sphere;

pub use capsule_capsule::capsule_capsule;
pub use outline::{planar_outline, role_outlines};
pub use sphere_box::sphere_box;
pub use sphere_capsule::sphere_capsule;
pub use sphere_sphere::sphere_sphere;

use crate::math::{Pose, Real, V3};
use crate::model::Shape;

/// The closest-point description of a shape pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignedDistance<T> {
    /// Signed distance (m), negative in penetration.
    pub phi: T,
    /// Unit normal from B to A.
    pub normal: V3<T>,
    /// Witness point on A (world).
    pub p_a: V3<T>,
    /// Witness point on B (world).
    pub p_b: V3<T>,
}

impl<T: Real> SignedDistance<T> {
    /// The same contact seen from the other side (A and B swapped).
    pub fn swapped(self) -> Self {
        SignedDistance { phi: self.phi, normal: -self.normal, p_a: self.p_b, p_b: self.p_a }
    }
}

/// Whether [`signed_distance`] handles this pair of shapes (in either order).
pub use crate::model::pair_supported;

/// Signed distance between shape `a` at `pose_a` and shape `b` at `pose_b`. `fallback` is the
/// normal used when it is undefined (coincident centres). Pairs outside [`pair_supported`] are
/// rejected when a task is loaded; should one reach here it is reported as infinitely far apart.
#[inline]
pub fn signed_distance<T: Real>(
    a: &Shape,
    pose_a: &Pose<T>,
    b: &Shape,
    pose_b: &Pose<T>,
    fallback: [f64; 3],
) -> SignedDistance<T> {
    use Shape::*;
    match (a, b) {
        (Sphere { radius: ra }, Sphere { radius: rb }) => {
            sphere_sphere(pose_a.pos, *ra, pose_b.pos, *rb, fallback)
        }
        (Sphere { radius }, Box { half }) => sphere_box(pose_a.pos, *radius, pose_b, half, fallback),
        (Box { half }, Sphere { radius }) => {
            sphere_box(pose_b.pos, *radius, pose_a, half, fallback).swapped()
        }
        (Sphere { radius }, Capsule { radius: rc, half_length }) => {
            sphere_capsule(pose_a.pos, *radius, pose_b, *rc, *half_length, fallback)
        }
        (Capsule { radius: rc, half_length }, Sphere { radius }) => {
            sphere_capsule(pose_b.pos, *radius, pose_a, *rc, *half_length, fallback).swapped()
        }
        (Capsule { radius: ra, half_length: la }, Capsule { radius: rb, half_length: lb }) => {
            capsule_capsule(pose_a, *ra, *la, pose_b, *rb, *lb, fallback)
        }
        _ => SignedDistance {
            phi: T::cst(f64::INFINITY),
            normal: V3::cst(fallback),
            p_a: pose_a.pos,
            p_b: pose_b.pos,
        },
    }
}
