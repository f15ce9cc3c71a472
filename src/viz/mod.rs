//! Drawing the model for Foxglove: scene entities (the SDK's `foxglove::messages`) of the bodies'
//! shapes at a configuration, and the points that trace robot motion. This sits above the model
//! and the log sink and turns one into the other; the math never depends on it.

pub mod plan_log;
pub mod sampler_log;

use crate::log::{Recorder, timestamp};
use crate::math::{M3, V3};
use crate::model::{Frames, Model, Role, Shape};
use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SpherePrimitive, Vector3, line_primitive,
};
use std::collections::BTreeMap;

/// Thickness (m) given to shapes of infinite extent (planar prisms) when drawn.
pub const PRISM_THICKNESS: f64 = 0.1;

/// A colour, each channel in `0..=1`.
pub const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

/// A point in 3D.
pub fn point(p: [f64; 3]) -> Point3 {
    Point3 { x: p[0], y: p[1], z: p[2] }
}

fn vector(p: [f64; 3]) -> Vector3 {
    Vector3 { x: p[0], y: p[1], z: p[2] }
}

/// The unit quaternion of a rotation matrix (nalgebra's, which 3D free bodies use too).
pub fn quaternion(r: &M3<f64>) -> Quaternion {
    let m = nalgebra::Matrix3::from_fn(|i, j| r.r[i].get(j));
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m));
    Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }
}

fn pose(p: &crate::math::Pose<f64>) -> Pose {
    Pose { position: Some(vector(p.pos.re())), orientation: Some(quaternion(&p.rot)) }
}

/// An empty entity `id` in the `world` frame at `time_ns`, lasting until replaced.
pub fn entity(id: impl Into<String>, time_ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(time_ns)),
        frame_id: "world".into(),
        id: id.into(),
        ..Default::default()
    }
}

/// A sphere of `radius` at `center`.
pub fn ball(center: Point3, radius: f64, color: Color) -> SpherePrimitive {
    let d = 2.0 * radius;
    SpherePrimitive {
        pose: Some(Pose {
            position: Some(Vector3 { x: center.x, y: center.y, z: center.z }),
            orientation: Some(IDENTITY),
        }),
        size: Some(Vector3 { x: d, y: d, z: d }),
        color: Some(color),
    }
}

const IDENTITY: Quaternion = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };

/// A line in the entity's frame, `thickness` in metres.
pub fn line(kind: line_primitive::Type, points: Vec<Point3>, thickness: f64, color: Color) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: Some(Pose { position: Some(Vector3::default()), orientation: Some(IDENTITY) }),
        thickness,
        scale_invariant: false,
        points,
        color: Some(color),
        colors: Vec::new(),
        indices: Vec::new(),
    }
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
        Palette { object: rgba(0.85, 0.6, 0.2, 0.9), robot: rgba(0.25, 0.45, 0.9, 0.9) }
    }
}

/// Adds the shapes of the bodies with role `role` (all bodies for `None`) at configuration `q` to
/// an entity.
pub fn add_shapes(model: &Model, q: &[f64], role: Option<Role>, palette: &Palette, e: &mut SceneEntity) {
    let mut frames = Frames::default();
    model.frames_into(q, &mut frames);
    add_shapes_at(model, &frames, role, palette, e);
}

/// [`add_shapes`] with the bodies' frames already computed (`Model::frames_into`), for drawing
/// several roles of one configuration.
pub fn add_shapes_at(
    model: &Model,
    frames: &Frames<f64>,
    role: Option<Role>,
    palette: &Palette,
    e: &mut SceneEntity,
) {
    for (g, geom) in model.geometries.iter().enumerate() {
        let r = geom.body.map(|b| model.bodies[b].role);
        if role.is_some() && r != role {
            continue;
        }
        let color = if r == Some(Role::Object) { palette.object } else { palette.robot };
        let wp = model.geometry_pose(frames, g);
        match geom.shape {
            Shape::Sphere { radius } => {
                e.spheres.push(ball(point(wp.pos.re()), radius, color));
            }
            Shape::Box { half } => {
                let s = half.map(|h| if h.is_finite() { 2.0 * h } else { PRISM_THICKNESS });
                e.cubes.push(CubePrimitive {
                    pose: Some(pose(&wp)),
                    size: Some(vector(s)),
                    color: Some(color),
                });
            }
            Shape::Capsule { radius, half_length } => {
                // A cylinder along the local x axis (Foxglove cylinders run along z) and two caps.
                let to_z = M3::rotation([0.0, 1.0, 0.0], std::f64::consts::FRAC_PI_2);
                let cyl = crate::math::Pose { rot: wp.rot.mul_m(&to_z), pos: wp.pos };
                e.cylinders.push(CylinderPrimitive {
                    pose: Some(pose(&cyl)),
                    size: Some(vector([2.0 * radius, 2.0 * radius, 2.0 * half_length])),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(color),
                });
                for s in [-1.0, 1.0] {
                    e.spheres.push(ball(
                        point(wp.apply(&V3::cst([s * half_length, 0.0, 0.0])).re()),
                        radius,
                        color,
                    ));
                }
            }
        }
    }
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

/// Where an object pose is drawn in the tree view ("object space"): in a planar task the first
/// two object coordinates in the plane and the third (the angle, in rad) along the plane normal;
/// in 3D the first three.
pub fn object_space_point(model: &Model, x: &[f64]) -> Point3 {
    let c = |i: usize| x.get(i).copied().unwrap_or(0.0);
    match (model.plane.axes(), model.plane.normal()) {
        (Some(_), Some(n)) => {
            let p = model.plane.embed(&[c(0), c(1)]);
            point([p[0] + n[0] * c(2), p[1] + n[1] * c(2), p[2] + n[2] * c(2)])
        }
        _ => point([c(0), c(1), c(2)]),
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
    /// Writes the `task` and `parameters` metadata records (when the recorder writes a file).
    pub fn write(&self, rec: &Recorder) -> Result<(), crate::log::LogError> {
        let mut task = BTreeMap::new();
        task.insert("origin".to_string(), self.origin.clone());
        task.insert("task_toml".to_string(), self.source.clone());
        rec.metadata("task", task)?;
        rec.metadata("parameters", self.parameters.clone())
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
