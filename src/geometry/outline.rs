//! Planar outlines of shapes (polygons in plane coordinates) for pictures and logs.

use crate::math::{Pose, V3};
use crate::model::{Frames, Model, Plane, Role, Shape};

/// The cross-section of `shape` at `pose` in the task plane, as a closed polygon in plane
/// coordinates (`segments` per full circle for round shapes). Empty for 3D tasks.
pub fn planar_outline(shape: &Shape, pose: &Pose<f64>, plane: Plane, segments: usize) -> Vec<[f64; 2]> {
    let Some((e1, e2)) = plane.axes() else { return Vec::new() };
    let proj = |p: V3<f64>| {
        let v = plane.project(p.re());
        [v[0], v[1]]
    };
    let circle = |c: V3<f64>, r: f64, from: f64, to: f64, n: usize| -> Vec<[f64; 2]> {
        let cc = proj(c);
        (0..=n)
            .map(|k| {
                let a = from + (to - from) * k as f64 / n as f64;
                [cc[0] + r * a.cos(), cc[1] + r * a.sin()]
            })
            .collect()
    };
    match shape {
        Shape::Sphere { radius } => {
            let mut c = circle(pose.pos, *radius, 0.0, std::f64::consts::TAU, segments);
            c.pop();
            c
        }
        Shape::Box { half } => {
            // The two finite half-extents span the cross-section.
            let axes: Vec<usize> = (0..3).filter(|&k| half[k].is_finite()).collect();
            let (i, j) = match axes.as_slice() {
                [i, j] => (*i, *j),
                _ => {
                    // A 3D box: take the local axes closest to the plane axes.
                    let score = |k: usize, e: [f64; 3]| pose.rot.col(k).dot(&V3::cst(e)).abs();
                    let i = (0..3).max_by(|&a, &b| score(a, e1).total_cmp(&score(b, e1))).unwrap_or(0);
                    let j = (0..3)
                        .filter(|&k| k != i)
                        .max_by(|&a, &b| score(a, e2).total_cmp(&score(b, e2)))
                        .unwrap_or(1);
                    (i, j)
                }
            };
            let corner = |si: f64, sj: f64| {
                let mut l = V3::zero();
                l.set(i, si * half[i]);
                l.set(j, sj * half[j]);
                proj(pose.apply(&l))
            };
            vec![corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)]
        }
        Shape::Capsule { radius, half_length } => {
            let a = pose.apply(&V3::cst([-half_length, 0.0, 0.0]));
            let b = pose.apply(&V3::cst([*half_length, 0.0, 0.0]));
            let (pa, pb) = (proj(a), proj(b));
            let ang = (pb[1] - pa[1]).atan2(pb[0] - pa[0]);
            let half = segments / 2;
            let pi = std::f64::consts::PI;
            let mut pts = circle(b, *radius, ang - pi / 2.0, ang + pi / 2.0, half);
            pts.extend(circle(a, *radius, ang + pi / 2.0, ang + 3.0 * pi / 2.0, half));
            pts
        }
    }
}

/// Outlines of every geometry of the bodies with `role` at configuration `q` (plane coordinates).
pub fn role_outlines(model: &Model, q: &[f64], role: Role, segments: usize) -> Vec<Vec<[f64; 2]>> {
    let mut frames = Frames::default();
    model.frames_into(q, &mut frames);
    (0..model.geometries.len())
        .filter(|&g| model.geometries[g].body.is_some_and(|b| model.bodies[b].role == role))
        .map(|g| {
            planar_outline(
                &model.geometries[g].shape,
                &model.geometry_pose(&frames, g),
                model.plane,
                segments,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::M3;

    #[test]
    fn box_and_disk_outlines_in_the_plane() {
        let pose = Pose {
            rot: M3::rotation([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2),
            pos: V3::cst([1.0, 2.0, 0.0]),
        };
        let b = planar_outline(&Shape::Box { half: [0.5, 0.25, f64::INFINITY] }, &pose, Plane::Xy, 32);
        assert_eq!(b.len(), 4);
        // Rotated by 90 degrees: local (-0.5, -0.25) maps to (1 + 0.25, 2 - 0.5).
        assert!((b[0][0] - 1.25).abs() < 1e-12 && (b[0][1] - 1.5).abs() < 1e-12, "{b:?}");
        let c = planar_outline(&Shape::Sphere { radius: 0.1 }, &pose, Plane::Xy, 16);
        assert_eq!(c.len(), 16);
        assert!(c.iter().all(|p| (((p[0] - 1.0).powi(2) + (p[1] - 2.0).powi(2)).sqrt() - 0.1).abs() < 1e-12));
        // A point in the y-z plane projects to (y, z).
        let p = Pose { rot: M3::identity(), pos: V3::cst([0.0, 0.3, 0.4]) };
        let c = planar_outline(&Shape::Sphere { radius: 0.1 }, &p, Plane::Yz, 4);
        assert!((c[0][0] - 0.4).abs() < 1e-12 && (c[0][1] - 0.4).abs() < 1e-12);
    }
}
