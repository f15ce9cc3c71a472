//! Drawing the model for Foxglove: scene entities of the bodies' shapes at a configuration, and
//! the points that trace robot motion. This sits above the model and the log sink and turns one
//! into the other; the math never depends on it.

pub mod plan_log;
pub mod sampler_log;

use crate::log::{
    Color, CubePrimitive, CylinderPrimitive, Point3, Pose, Quaternion, SceneEntity, SpherePrimitive, Vector3,
};
use crate::math::{M3, V3};
use crate::model::{Frames, Model, Role, Shape};
use std::collections::BTreeMap;

/// Thickness (m) given to shapes of infinite extent (planar prisms) when drawn.
pub const PRISM_THICKNESS: f64 = 0.1;

/// A unit quaternion from a rotation matrix (Shepperd's method).
pub fn quaternion(r: &M3<f64>) -> Quaternion {
    let m = |i: usize, j: usize| r.r[i].get(j);
    let tr = m(0, 0) + m(1, 1) + m(2, 2);
    let (x, y, z, w) = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        ((m(2, 1) - m(1, 2)) / s, (m(0, 2) - m(2, 0)) / s, (m(1, 0) - m(0, 1)) / s, 0.25 * s)
    } else if m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2) {
        let s = (1.0 + m(0, 0) - m(1, 1) - m(2, 2)).sqrt() * 2.0;
        (0.25 * s, (m(0, 1) + m(1, 0)) / s, (m(0, 2) + m(2, 0)) / s, (m(2, 1) - m(1, 2)) / s)
    } else if m(1, 1) > m(2, 2) {
        let s = (1.0 + m(1, 1) - m(0, 0) - m(2, 2)).sqrt() * 2.0;
        ((m(0, 1) + m(1, 0)) / s, 0.25 * s, (m(1, 2) + m(2, 1)) / s, (m(0, 2) - m(2, 0)) / s)
    } else {
        let s = (1.0 + m(2, 2) - m(0, 0) - m(1, 1)).sqrt() * 2.0;
        ((m(0, 2) + m(2, 0)) / s, (m(1, 2) + m(2, 1)) / s, 0.25 * s, (m(1, 0) - m(0, 1)) / s)
    };
    let n = (x * x + y * y + z * z + w * w).sqrt();
    Quaternion { x: x / n, y: y / n, z: z / n, w: w / n }
}

fn pose(p: &crate::math::Pose<f64>) -> Pose {
    let [x, y, z] = p.pos.re();
    Pose { position: Vector3::new(x, y, z), orientation: quaternion(&p.rot) }
}

/// Colours of the drawn bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Palette {
    /// Objects.
    pub object: Color,
    /// Robot links.
    pub robot: Color,
}

impl Default for Palette {
    fn default() -> Self {
        Palette { object: Color::rgba(0.85, 0.6, 0.2, 0.9), robot: Color::rgba(0.25, 0.45, 0.9, 0.9) }
    }
}

/// Adds the shapes of the bodies with role `role` (all bodies for `None`) at configuration `q` to
/// an entity.
pub fn add_shapes(
    model: &Model,
    q: &[f64],
    role: Option<Role>,
    palette: &Palette,
    mut e: SceneEntity,
) -> SceneEntity {
    let mut frames = Frames::default();
    model.frames_into(q, &mut frames);
    for (g, geom) in model.geometries.iter().enumerate() {
        let r = geom.body.map(|b| model.bodies[b].role);
        if role.is_some() && r != role {
            continue;
        }
        let color = if r == Some(Role::Object) { palette.object } else { palette.robot };
        let wp = model.geometry_pose(&frames, g);
        match geom.shape {
            Shape::Sphere { radius } => {
                let [x, y, z] = wp.pos.re();
                e = e.sphere(SpherePrimitive::ball(Point3::new(x, y, z), radius, color));
            }
            Shape::Box { half } => {
                let s = half.map(|h| if h.is_finite() { 2.0 * h } else { PRISM_THICKNESS });
                e = e.cube(CubePrimitive::new(pose(&wp), Vector3::new(s[0], s[1], s[2]), color));
            }
            Shape::Capsule { radius, half_length } => {
                // A cylinder along the local x axis (Foxglove cylinders run along z) and two caps.
                let to_z = M3::rotation([0.0, 1.0, 0.0], std::f64::consts::FRAC_PI_2);
                let cyl = crate::math::Pose { rot: wp.rot.mul_m(&to_z), pos: wp.pos };
                e = e.cylinder(CylinderPrimitive::new(
                    pose(&cyl),
                    Vector3::new(2.0 * radius, 2.0 * radius, 2.0 * half_length),
                    color,
                ));
                for s in [-1.0, 1.0] {
                    let [x, y, z] = wp.apply(&V3::cst([s * half_length, 0.0, 0.0])).re();
                    e = e.sphere(SpherePrimitive::ball(Point3::new(x, y, z), radius, color));
                }
            }
        }
    }
    e
}

/// The points that trace the robot's motion: the centre of the last shape of every robot body
/// without children (the pusher, each fingertip).
pub fn tip_points(model: &Model, q: &[f64]) -> Vec<[f64; 3]> {
    let mut frames = Frames::default();
    model.frames_into(q, &mut frames);
    let has_child = |b: usize| model.bodies.iter().any(|o| o.parent == Some(b));
    model
        .bodies
        .iter()
        .enumerate()
        .filter(|(b, body)| body.role == Role::Robot && !body.joints.is_empty() && !has_child(*b))
        .filter_map(|(_, body)| body.geometries.last())
        .map(|&g| model.geometry_pose(&frames, g).pos.re())
        .collect()
}

/// A point in 3D.
pub fn point(p: [f64; 3]) -> Point3 {
    Point3::new(p[0], p[1], p[2])
}

/// Where an object pose is drawn in the tree view ("object space"): in a planar task the first
/// two object coordinates in the plane and the third (the angle, in rad) along the plane normal;
/// in 3D the first three.
pub fn object_space_point(model: &Model, x: &[f64]) -> Point3 {
    let c = |i: usize| x.get(i).copied().unwrap_or(0.0);
    match (model.plane.axes(), model.plane.normal()) {
        (Some(_), Some(n)) => {
            let p = model.plane.embed(&[c(0), c(1)]);
            Point3::new(p[0] + n[0] * c(2), p[1] + n[1] * c(2), p[2] + n[2] * c(2))
        }
        _ => Point3::new(c(0), c(1), c(2)),
    }
}

/// What a log records about its run: where the task came from, its TOML text, and the run's
/// parameters (each written as MCAP metadata).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunInfo {
    /// Task origin (a path or `built-in:<name>`).
    pub origin: String,
    /// The task file's text.
    pub source: String,
    /// Run parameters (name to text, e.g. JSON of the settings).
    pub parameters: BTreeMap<String, String>,
}

impl RunInfo {
    /// Writes the `task` and `parameters` metadata records.
    pub fn write(&self, log: &mut crate::log::McapLog) -> Result<(), crate::log::LogError> {
        let mut task = BTreeMap::new();
        task.insert("origin".to_string(), self.origin.clone());
        task.insert("task_toml".to_string(), self.source.clone());
        log.metadata("task", &task)?;
        log.metadata("parameters", &self.parameters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternions_of_rotations() {
        for (axis, angle) in
            [([0.0, 0.0, 1.0], 0.7), ([1.0, 0.0, 0.0], -2.9), ([0.0, 1.0, 0.0], 3.1), ([0.6, 0.0, 0.8], 1.3)]
        {
            let q = quaternion(&M3::rotation(axis, angle));
            let (s, c) = (0.5 * angle).sin_cos();
            let expect = [axis[0] * s, axis[1] * s, axis[2] * s, c];
            let sign = if (q.w - expect[3]).abs() < 1e-9 { 1.0 } else { -1.0 };
            for (a, b) in [q.x, q.y, q.z, q.w].iter().zip(expect) {
                assert!((a - sign * b).abs() < 1e-12, "{q:?} vs {expect:?}");
            }
        }
    }
}
