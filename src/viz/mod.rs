//! Drawing the model for Foxglove: scene entities (the SDK's `foxglove::messages`) of the bodies'
//! shapes at a configuration, and the points that trace robot motion. This sits above the model
//! and the log sink and turns one into the other; the math never depends on it.

pub mod plan_log;
pub mod sampler_log;

use crate::log::{Recorder, timestamp};
use crate::math::{M3, V3, quat_log};
use crate::model::{Frames, JointKind, Model, Role, Shape};
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3, Pose, Quaternion,
    SceneEntity, SpherePrimitive, TextPrimitive, Vector3, line_primitive,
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
    /// Objects (the orientation triads of objects take its alpha).
    pub object: Color,
    /// Robot links.
    pub robot: Color,
    /// World-fixed geometry (a table).
    pub world: Color,
}

impl Default for Palette {
    fn default() -> Self {
        Palette {
            object: rgba(0.85, 0.6, 0.2, 0.9),
            robot: rgba(0.25, 0.45, 0.9, 0.9),
            world: rgba(0.55, 0.55, 0.55, 0.6),
        }
    }
}

/// Colours (red, green, blue) of the orientation triad's arrows along the body's x, y and z axes.
pub const TRIAD_RGB: [[f64; 3]; 3] = [[0.9, 0.1, 0.1], [0.1, 0.75, 0.1], [0.1, 0.3, 0.95]];
/// Length of the orientation triad's arrows relative to the body's size ([`body_size`]).
pub const TRIAD_SCALE: f64 = 1.5;

/// The size of body `b` (m): the largest distance from the body origin of a point of its shapes
/// (infinite box extents left out); 0 for a body without shapes.
pub fn body_size(model: &Model, b: usize) -> f64 {
    let norm = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    model.bodies[b]
        .geometries
        .iter()
        .map(|&g| {
            let geom = &model.geometries[g];
            let reach = match geom.shape {
                Shape::Sphere { radius } => radius,
                Shape::Box { half } => norm(half.map(|h| if h.is_finite() { h } else { 0.0 })),
                Shape::Capsule { radius, half_length } => radius + half_length,
            };
            norm(geom.local.pos.re()) + reach
        })
        .fold(0.0, f64::max)
}

/// The bodies with a ball (quaternion) joint, which get an orientation triad when drawn.
pub fn ball_bodies(model: &Model) -> Vec<usize> {
    (0..model.bodies.len())
        .filter(|&b| model.bodies[b].joints.iter().any(|&j| model.joints[j].kind == JointKind::Ball))
        .collect()
}

/// The rotations taking an arrow's +x (Foxglove's arrow direction) to the body's x, y and z axes.
fn triad_axes() -> [M3<f64>; 3] {
    use std::f64::consts::FRAC_PI_2;
    [M3::identity(), M3::rotation([0.0, 0.0, 1.0], FRAC_PI_2), M3::rotation([0.0, 1.0, 0.0], -FRAC_PI_2)]
}

/// Adds the orientation triad of body `b` at its world pose `body` to an entity: three arrows from
/// the body origin along its x (red), y (green) and z (blue) axes, [`TRIAD_SCALE`] times the
/// body's size long (0.1 m for a body without shapes), with opacity `alpha` in `0..=1`.
pub fn add_triad(model: &Model, b: usize, body: &crate::math::Pose<f64>, alpha: f64, e: &mut SceneEntity) {
    let size = body_size(model, b);
    let length = if size > 0.0 { TRIAD_SCALE * size } else { 0.1 };
    for (axis, rgb) in triad_axes().iter().zip(TRIAD_RGB) {
        let p = crate::math::Pose { rot: body.rot.mul_m(axis), pos: body.pos };
        e.arrows.push(ArrowPrimitive {
            pose: Some(pose(&p)),
            shaft_length: 0.8 * length,
            shaft_diameter: 0.06 * length,
            head_length: 0.2 * length,
            head_diameter: 0.14 * length,
            color: Some(rgba(rgb[0], rgb[1], rgb[2], alpha)),
        });
    }
}

/// Adds the shapes of the bodies with role `role` (all bodies and the world for `None`) at
/// configuration `q` to an entity, with the orientation triad ([`add_triad`]) of every object
/// body with a ball joint.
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
    add_geometries(model, frames, |r| role.is_none() || r == role, palette, e);
    if matches!(role, None | Some(Role::Object)) {
        for b in ball_bodies(model) {
            if model.bodies[b].role == Role::Object {
                add_triad(model, b, &frames.body[b], palette.object.a, e);
            }
        }
    }
}

/// Adds the geometries whose body role (`None`: the world) passes `keep`.
fn add_geometries(
    model: &Model,
    frames: &Frames<f64>,
    keep: impl Fn(Option<Role>) -> bool,
    palette: &Palette,
    e: &mut SceneEntity,
) {
    for (g, geom) in model.geometries.iter().enumerate() {
        let r = geom.body.map(|b| model.bodies[b].role);
        if !keep(r) {
            continue;
        }
        let color = match r {
            Some(Role::Object) => palette.object,
            Some(Role::Robot) => palette.robot,
            None => palette.world,
        };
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

/// The world-fixed geometry (a table) as entity `world` at `time_ns`, or `None` when the model
/// has none (planar tasks usually).
pub fn world_entity(model: &Model, palette: &Palette, time_ns: u64) -> Option<SceneEntity> {
    if model.geometries.iter().all(|g| g.body.is_some()) {
        return None;
    }
    let mut e = entity("world", time_ns);
    // World geometry poses do not depend on the bodies' frames.
    add_geometries(model, &Frames::default(), |r| r.is_none(), palette, &mut e);
    Some(e)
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

/// How the tree view places an object pose ("object space").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectSpace {
    /// A planar task: the first two object coordinates in the plane, the third (the angle, rad)
    /// along the plane normal.
    Planar,
    /// An object with a ball joint: the rotation vector ([`quat_log`], axis times angle in rad,
    /// `|r| <= pi`) of the quaternion at object coordinates `q_index..q_index + 4` (the first ball
    /// joint of the objects), so that a yaw of pi is the point (0, 0, pi).
    RotationVector {
        /// Index of the quaternion's `qw` in the object pose.
        q_index: usize,
    },
    /// Other 3D tasks: the first three object coordinates.
    Coordinates,
}

impl ObjectSpace {
    /// The object space of `model`.
    pub fn of(model: &Model) -> ObjectSpace {
        if model.plane.axes().is_some() {
            return ObjectSpace::Planar;
        }
        model
            .joints
            .iter()
            .find(|j| j.kind == JointKind::Ball && j.q_index + 4 <= model.n_u_obj)
            .map_or(ObjectSpace::Coordinates, |j| ObjectSpace::RotationVector { q_index: j.q_index })
    }

    /// The point of object pose `x` (missing coordinates count as 0; a zero or non-finite
    /// quaternion as the identity).
    pub fn point(&self, model: &Model, x: &[f64]) -> Point3 {
        let c = |i: usize| x.get(i).copied().unwrap_or(0.0);
        match self {
            ObjectSpace::Planar => {
                let n = model.plane.normal().unwrap_or([0.0, 0.0, 1.0]);
                let p = model.plane.embed(&[c(0), c(1)]);
                point([p[0] + n[0] * c(2), p[1] + n[1] * c(2), p[2] + n[2] * c(2)])
            }
            ObjectSpace::RotationVector { q_index: i } => {
                let q = [c(*i), c(i + 1), c(i + 2), c(i + 3)];
                let n2: f64 = q.iter().map(|v| v * v).sum();
                if n2 > 0.0 && n2.is_finite() { point(quat_log(&q)) } else { point([0.0; 3]) }
            }
            ObjectSpace::Coordinates => point([c(0), c(1), c(2)]),
        }
    }

    /// The axis names and unit drawn by [`ObjectSpace::axes_entity`].
    pub fn axis_labels(&self) -> [&'static str; 3] {
        match self {
            ObjectSpace::Planar => ["1st coordinate", "2nd coordinate", "angle (rad)"],
            ObjectSpace::RotationVector { .. } => ["rx (rad)", "ry (rad)", "rz (rad)"],
            ObjectSpace::Coordinates => ["x (m)", "y (m)", "z (m)"],
        }
    }

    /// The entity `tree/axes` that tells a user what the tree view shows: for a rotation-vector
    /// space its three axes from -pi to pi, labelled `rx (rad)`, `ry (rad)`, `rz (rad)`, the
    /// circles of radius pi in the three coordinate planes (the space is the ball `|r| <= pi`)
    /// and a title; for other 3D spaces the axes (length 1) with their labels. `None` for planar
    /// tasks, whose tree view is unchanged.
    pub fn axes_entity(&self, time_ns: u64) -> Option<SceneEntity> {
        use std::f64::consts::PI;
        let (extent, title) = match self {
            ObjectSpace::Planar => return None,
            ObjectSpace::RotationVector { .. } => {
                (PI, "tree: object rotation vector r = log(q) (axis x angle, rad; |r| <= pi)")
            }
            ObjectSpace::Coordinates => (1.0, "tree: object coordinates 1-3"),
        };
        let mut e = entity("tree/axes", time_ns);
        let grey = rgba(0.75, 0.75, 0.75, 0.7);
        let mut axes = Vec::new();
        for k in 0..3 {
            let mut a = [0.0; 3];
            a[k] = -extent;
            axes.push(point(a));
            a[k] = extent;
            axes.push(point(a));
        }
        e.lines.push(line(line_primitive::Type::LineList, axes, 0.004, grey));
        if matches!(self, ObjectSpace::RotationVector { .. }) {
            for (i, j) in [(0, 1), (1, 2), (0, 2)] {
                let pts = (0..=96)
                    .map(|s| {
                        let t = 2.0 * PI * s as f64 / 96.0;
                        let mut p = [0.0; 3];
                        p[i] = PI * t.cos();
                        p[j] = PI * t.sin();
                        point(p)
                    })
                    .collect();
                e.lines.push(line(line_primitive::Type::LineStrip, pts, 0.003, rgba(0.75, 0.75, 0.75, 0.3)));
            }
        }
        let white = rgba(0.95, 0.95, 0.95, 1.0);
        for (k, name) in self.axis_labels().iter().enumerate() {
            let mut p = [0.0; 3];
            p[k] = 1.08 * extent;
            e.texts.push(label(point(p), name, 14.0, white));
        }
        e.texts.push(label(point([0.0, 0.0, 1.3 * extent]), title, 14.0, white));
        Some(e)
    }
}

/// Where an object pose is drawn in the tree view: [`ObjectSpace::point`] of the model's space.
pub fn object_space_point(model: &Model, x: &[f64]) -> Point3 {
    ObjectSpace::of(model).point(model, x)
}

/// A text label at `p` facing the camera, `font_px` pixels high.
pub fn label(p: Point3, text: &str, font_px: f64, color: Color) -> TextPrimitive {
    TextPrimitive {
        pose: Some(Pose { position: Some(Vector3 { x: p.x, y: p.y, z: p.z }), orientation: Some(IDENTITY) }),
        billboard: true,
        font_size: font_px,
        scale_invariant: true,
        color: Some(color),
        text: text.to_string(),
    }
}

/// The Foxglove layout (file name under `planners/`) for the logs of `model`: a 3D task's scene
/// is centimetres across and seen in perspective, a planar task's metres across and from above.
pub fn layout_file(model: &Model) -> &'static str {
    if model.plane.axes().is_some() { "foxglove_layout.json" } else { "foxglove_layout_3d.json" }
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
