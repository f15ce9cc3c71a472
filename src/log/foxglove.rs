//! Typed Foxglove messages: serde mirrors of the official schemas in `schemas/` that the logs emit.
//!
//! Every field a schema marks required is a field here (unused lists are empty), enums serialize
//! as their integer values, and all numbers are `f64` or integers, so a message built from these
//! types validates against the official schema as long as its numbers are finite.
//! Times are nanoseconds on the log's timeline, the same value as the MCAP log time.

use serde::{Serialize, Serializer};

/// A Foxglove message type that is written on its own channel, with its schema name.
pub trait FoxgloveMessage: Serialize {
    /// The schema name, e.g. `foxglove.SceneUpdate` (see [`crate::log::foxglove_schema`]).
    const SCHEMA_NAME: &'static str;
}

macro_rules! top_level {
    ($($t:ident),*) => {$(
        impl FoxgloveMessage for $t {
            const SCHEMA_NAME: &'static str = concat!("foxglove.", stringify!($t));
        }
    )*};
}
top_level!(SceneUpdate, FrameTransforms, FrameTransform, Log, PoseInFrame, PosesInFrame);

const NANOS_PER_SEC: u64 = 1_000_000_000;

/// A timestamp: seconds and nanoseconds (`nsec < 1e9`) since the timeline's origin.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, in `0..1_000_000_000`.
    pub nsec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after the origin.
    pub fn from_nanos(ns: u64) -> Time {
        Time { sec: ns / NANOS_PER_SEC, nsec: (ns % NANOS_PER_SEC) as u32 }
    }
    /// Nanoseconds since the origin (saturating at `u64::MAX`).
    pub fn as_nanos(self) -> u64 {
        self.sec.saturating_mul(NANOS_PER_SEC).saturating_add(u64::from(self.nsec))
    }
}

/// A signed duration: seconds and nanoseconds (`0 <= nsec < 1e9`, so -0.5 s is `{-1, 5e8}`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct Duration {
    /// Whole seconds (rounded towards minus infinity).
    pub sec: i64,
    /// Nanoseconds, in `0..1_000_000_000`.
    pub nsec: u32,
}

impl Duration {
    /// Zero; as an entity lifetime it means "until replaced or deleted".
    pub const ZERO: Duration = Duration { sec: 0, nsec: 0 };
    /// A duration of `ns` nanoseconds.
    pub fn from_nanos(ns: i64) -> Duration {
        let n = NANOS_PER_SEC as i64;
        Duration { sec: ns.div_euclid(n), nsec: ns.rem_euclid(n) as u32 }
    }
}

/// A vector in 3D space.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl Vector3 {
    /// `(x, y, z)`.
    pub const fn new(x: f64, y: f64, z: f64) -> Vector3 {
        Vector3 { x, y, z }
    }
}

/// A point in 3D space.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Point3 {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// z coordinate.
    pub z: f64,
}

impl Point3 {
    /// `(x, y, z)`.
    pub const fn new(x: f64, y: f64, z: f64) -> Point3 {
        Point3 { x, y, z }
    }
}

/// A rotation as a unit quaternion (`w` is the scalar part).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Quaternion {
    /// x value.
    pub x: f64,
    /// y value.
    pub y: f64,
    /// z value.
    pub z: f64,
    /// w value (scalar part).
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion::identity()
    }
}

impl Quaternion {
    /// No rotation.
    pub const fn identity() -> Quaternion {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
    /// The rotation by `angle` radians about `axis` (any length; a zero axis gives the identity).
    pub fn from_axis_angle(axis: Vector3, angle: f64) -> Quaternion {
        let n = (axis.x * axis.x + axis.y * axis.y + axis.z * axis.z).sqrt();
        if n == 0.0 || !n.is_finite() {
            return Quaternion::identity();
        }
        let (s, c) = (0.5 * angle).sin_cos();
        Quaternion { x: s * axis.x / n, y: s * axis.y / n, z: s * axis.z / n, w: c }
    }
    /// The rotation by `yaw` radians about +z.
    pub fn yaw(yaw: f64) -> Quaternion {
        let (s, c) = (0.5 * yaw).sin_cos();
        Quaternion { x: 0.0, y: 0.0, z: s, w: c }
    }
    /// The shortest rotation taking +x onto the direction `d` (identity for a zero `d`).
    pub fn x_onto(d: Vector3) -> Quaternion {
        let n = (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
        if n == 0.0 || !n.is_finite() {
            return Quaternion::identity();
        }
        let (dx, dy, dz) = (d.x / n, d.y / n, d.z / n);
        if dx < -1.0 + 1e-12 {
            return Quaternion::yaw(std::f64::consts::PI);
        }
        // Half-way quaternion: (x cross d, 1 + x . d), normalized.
        let (x, y, z, w) = (0.0, -dz, dy, 1.0 + dx);
        let m = (x * x + y * y + z * z + w * w).sqrt();
        Quaternion { x: x / m, y: y / m, z: z / m, w: w / m }
    }
}

/// A position and orientation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// The origin with no rotation.
    pub const fn identity() -> Pose {
        Pose { position: Vector3::new(0.0, 0.0, 0.0), orientation: Quaternion::identity() }
    }
    /// At `(x, y, z)` with no rotation.
    pub const fn translation(x: f64, y: f64, z: f64) -> Pose {
        Pose { position: Vector3::new(x, y, z), orientation: Quaternion::identity() }
    }
    /// At `(x, y, z)`, rotated by `yaw` radians about +z: a planar pose `(x, y, theta)`.
    pub fn planar(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
        Pose { position: Vector3::new(x, y, z), orientation: Quaternion::yaw(yaw) }
    }
    /// At `position`, rotated by `angle` radians about `axis`.
    pub fn from_axis_angle(position: Vector3, axis: Vector3, angle: f64) -> Pose {
        Pose { position, orientation: Quaternion::from_axis_angle(axis, angle) }
    }
}

/// A color, each channel in `0..=1`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha (1 = opaque).
    pub a: f64,
}

impl Color {
    /// Red, green, blue and alpha in `0..=1`.
    pub const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
        Color { r, g, b, a }
    }
    /// An opaque color.
    pub const fn rgb(r: f64, g: f64, b: f64) -> Color {
        Color { r, g, b, a: 1.0 }
    }
}

/// A key with its value (entity metadata).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// An arrow along the +x axis of its pose, tail at the pose's position.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ArrowPrimitive {
    /// Tail position and orientation (identity points along +x).
    pub pose: Pose,
    /// Shaft length.
    pub shaft_length: f64,
    /// Shaft diameter.
    pub shaft_diameter: f64,
    /// Head length.
    pub head_length: f64,
    /// Head diameter.
    pub head_diameter: f64,
    /// Color.
    pub color: Color,
}

impl ArrowPrimitive {
    /// An arrow from `from` to `to` (e.g. a contact force): the head is 30% of the length and
    /// twice the shaft diameter.
    pub fn between(from: Point3, to: Point3, shaft_diameter: f64, color: Color) -> ArrowPrimitive {
        let d = Vector3::new(to.x - from.x, to.y - from.y, to.z - from.z);
        let len = (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
        ArrowPrimitive {
            pose: Pose { position: Vector3::new(from.x, from.y, from.z), orientation: Quaternion::x_onto(d) },
            shaft_length: 0.7 * len,
            shaft_diameter,
            head_length: 0.3 * len,
            head_diameter: 2.0 * shaft_diameter,
            color,
        }
    }
}

/// A box centred at its pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Side lengths along the pose's axes.
    pub size: Vector3,
    /// Color.
    pub color: Color,
}

impl CubePrimitive {
    /// A box.
    pub fn new(pose: Pose, size: Vector3, color: Color) -> CubePrimitive {
        CubePrimitive { pose, size, color }
    }
}

/// An ellipsoid centred at its pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters along the pose's axes.
    pub size: Vector3,
    /// Color.
    pub color: Color,
}

impl SpherePrimitive {
    /// An ellipsoid.
    pub fn new(pose: Pose, size: Vector3, color: Color) -> SpherePrimitive {
        SpherePrimitive { pose, size, color }
    }
    /// A sphere of `radius` at `center`.
    pub fn ball(center: Point3, radius: f64, color: Color) -> SpherePrimitive {
        let d = 2.0 * radius;
        SpherePrimitive {
            pose: Pose::translation(center.x, center.y, center.z),
            size: Vector3::new(d, d, d),
            color,
        }
    }
}

/// A cylinder or cone along the +z axis of its pose, centred at the pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CylinderPrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters in x and y, height in z.
    pub size: Vector3,
    /// Scale of the bottom face (0 = a cone's point, 1 = full size).
    pub bottom_scale: f64,
    /// Scale of the top face.
    pub top_scale: f64,
    /// Color.
    pub color: Color,
}

impl CylinderPrimitive {
    /// A straight cylinder (both scales 1).
    pub fn new(pose: Pose, size: Vector3, color: Color) -> CylinderPrimitive {
        CylinderPrimitive { pose, size, bottom_scale: 1.0, top_scale: 1.0, color }
    }
}

/// How the points of a [`LinePrimitive`] are joined.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LineType {
    /// Connected segments 0-1, 1-2, ..., (n-1)-n.
    LineStrip = 0,
    /// A closed polygon: a strip plus n-0.
    LineLoop = 1,
    /// Separate segments 0-1, 2-3, ...
    LineList = 2,
}

/// Points joined by lines.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LinePrimitive {
    /// How the points are joined.
    #[serde(rename = "type")]
    pub kind: LineType,
    /// Origin of the points.
    pub pose: Pose,
    /// Line thickness (world units, or pixels when `scale_invariant`).
    pub thickness: f64,
    /// Whether `thickness` is in screen pixels.
    pub scale_invariant: bool,
    /// The points.
    pub points: Vec<Point3>,
    /// Color of the whole line (ignored when `colors` is non-empty).
    pub color: Color,
    /// Per-point colors: empty, or one per point.
    pub colors: Vec<Color>,
    /// Indices into `points` and `colors`; empty means `0..n`.
    pub indices: Vec<u32>,
}

impl LinePrimitive {
    /// A line in the entity's frame (identity pose), `thickness` in world units.
    pub fn new(kind: LineType, points: Vec<Point3>, thickness: f64, color: Color) -> LinePrimitive {
        LinePrimitive {
            kind,
            pose: Pose::identity(),
            thickness,
            scale_invariant: false,
            points,
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        }
    }
}

/// Triangles (every three points or indices form one).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TriangleListPrimitive {
    /// Origin of the points.
    pub pose: Pose,
    /// Vertices.
    pub points: Vec<Point3>,
    /// Color of the whole mesh (ignored when `colors` is non-empty).
    pub color: Color,
    /// Per-vertex colors: empty, or one per point.
    pub colors: Vec<Color>,
    /// Indices into `points`; empty means `0..n`.
    pub indices: Vec<u32>,
}

impl TriangleListPrimitive {
    /// A mesh in the entity's frame with one color.
    pub fn new(points: Vec<Point3>, color: Color) -> TriangleListPrimitive {
        TriangleListPrimitive {
            pose: Pose::identity(),
            points,
            color,
            colors: Vec::new(),
            indices: Vec::new(),
        }
    }
}

/// A text label.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TextPrimitive {
    /// Position (and orientation, unless `billboard`).
    pub pose: Pose,
    /// Whether the text always faces the camera.
    pub billboard: bool,
    /// Font size (world units, or pixels when `scale_invariant`).
    pub font_size: f64,
    /// Whether `font_size` is in screen pixels.
    pub scale_invariant: bool,
    /// Color.
    pub color: Color,
    /// The text.
    pub text: String,
}

impl TextPrimitive {
    /// A label facing the camera, `font_size` in world units.
    pub fn new(pose: Pose, text: impl Into<String>, font_size: f64, color: Color) -> TextPrimitive {
        TextPrimitive { pose, billboard: true, font_size, scale_invariant: false, color, text: text.into() }
    }
}

/// A 3D model loaded from a URL (or embedded data, base64 in JSON).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelPrimitive {
    /// Origin and orientation.
    pub pose: Pose,
    /// Scale along each axis.
    pub scale: Vector3,
    /// Solid color to use when `override_color`.
    pub color: Color,
    /// Whether to replace the model's colors by `color`.
    pub override_color: bool,
    /// URL of the model (empty when `data` is used).
    pub url: String,
    /// Media type of `data` (e.g. `model/gltf-binary`).
    pub media_type: String,
    /// Embedded model, base64 (empty when `url` is used).
    pub data: String,
}

impl ModelPrimitive {
    /// The model at `url`, unscaled, with its own colors.
    pub fn from_url(pose: Pose, url: impl Into<String>) -> ModelPrimitive {
        ModelPrimitive {
            pose,
            scale: Vector3::new(1.0, 1.0, 1.0),
            color: Color::rgb(1.0, 1.0, 1.0),
            override_color: false,
            url: url.into(),
            media_type: String::new(),
            data: String::new(),
        }
    }
}

/// A visual element of a 3D scene: primitives sharing one frame, replaced by a later entity with
/// the same `id` on the same topic.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneEntity {
    /// Timestamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: String,
    /// Identifier, unique per topic.
    pub id: String,
    /// How long it stays after `timestamp`; zero: until replaced or deleted.
    pub lifetime: Duration,
    /// Whether it follows `frame_id` as that frame moves (true) or stays put in the fixed frame.
    pub frame_locked: bool,
    /// User metadata (unique keys).
    pub metadata: Vec<KeyValuePair>,
    /// Arrows.
    pub arrows: Vec<ArrowPrimitive>,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres and ellipsoids.
    pub spheres: Vec<SpherePrimitive>,
    /// Cylinders and cones.
    pub cylinders: Vec<CylinderPrimitive>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Triangle meshes.
    pub triangles: Vec<TriangleListPrimitive>,
    /// Text labels.
    pub texts: Vec<TextPrimitive>,
    /// Models.
    pub models: Vec<ModelPrimitive>,
}

impl SceneEntity {
    /// An empty entity `id` in `frame_id` at `time_ns`, with an unlimited lifetime; add primitives
    /// with the builder methods.
    pub fn new(id: impl Into<String>, frame_id: impl Into<String>, time_ns: u64) -> SceneEntity {
        SceneEntity {
            timestamp: Time::from_nanos(time_ns),
            frame_id: frame_id.into(),
            id: id.into(),
            lifetime: Duration::ZERO,
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
    /// Sets the lifetime.
    pub fn lifetime(mut self, lifetime: Duration) -> Self {
        self.lifetime = lifetime;
        self
    }
    /// Sets `frame_locked`.
    pub fn frame_locked(mut self, locked: bool) -> Self {
        self.frame_locked = locked;
        self
    }
    /// Adds a metadata entry.
    pub fn meta(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.metadata.push(KeyValuePair { key: key.into(), value: value.into() });
        self
    }
    /// Adds an arrow.
    pub fn arrow(mut self, a: ArrowPrimitive) -> Self {
        self.arrows.push(a);
        self
    }
    /// Adds a box.
    pub fn cube(mut self, c: CubePrimitive) -> Self {
        self.cubes.push(c);
        self
    }
    /// Adds a sphere.
    pub fn sphere(mut self, s: SpherePrimitive) -> Self {
        self.spheres.push(s);
        self
    }
    /// Adds a cylinder.
    pub fn cylinder(mut self, c: CylinderPrimitive) -> Self {
        self.cylinders.push(c);
        self
    }
    /// Adds a line.
    pub fn line(mut self, l: LinePrimitive) -> Self {
        self.lines.push(l);
        self
    }
    /// Adds a triangle mesh.
    pub fn triangles(mut self, t: TriangleListPrimitive) -> Self {
        self.triangles.push(t);
        self
    }
    /// Adds a text label.
    pub fn text(mut self, t: TextPrimitive) -> Self {
        self.texts.push(t);
        self
    }
    /// Adds a model.
    pub fn model(mut self, m: ModelPrimitive) -> Self {
        self.models.push(m);
        self
    }
}

/// What a [`SceneEntityDeletion`] removes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SceneEntityDeletionType {
    /// The entity with the given `id`.
    MatchingId = 0,
    /// Every entity on the topic.
    All = 1,
}

/// Removes entities published before `timestamp`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneEntityDeletion {
    /// Only matching entities older than this are deleted.
    pub timestamp: Time,
    /// By id, or all.
    #[serde(rename = "type")]
    pub kind: SceneEntityDeletionType,
    /// The id to delete (for `MatchingId`).
    pub id: String,
}

impl SceneEntityDeletion {
    /// Deletes entity `id`.
    pub fn matching_id(id: impl Into<String>, time_ns: u64) -> SceneEntityDeletion {
        SceneEntityDeletion {
            timestamp: Time::from_nanos(time_ns),
            kind: SceneEntityDeletionType::MatchingId,
            id: id.into(),
        }
    }
    /// Deletes every entity on the topic.
    pub fn all(time_ns: u64) -> SceneEntityDeletion {
        SceneEntityDeletion {
            timestamp: Time::from_nanos(time_ns),
            kind: SceneEntityDeletionType::All,
            id: String::new(),
        }
    }
}

/// `foxglove.SceneUpdate`: deletions (applied first), then new or replaced entities.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SceneUpdate {
    /// Deletions.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities.
    pub entities: Vec<SceneEntity>,
}

impl SceneUpdate {
    /// An update adding or replacing `entities`.
    pub fn new(entities: Vec<SceneEntity>) -> SceneUpdate {
        SceneUpdate { deletions: Vec::new(), entities }
    }
    /// Adds an entity.
    pub fn entity(mut self, e: SceneEntity) -> Self {
        self.entities.push(e);
        self
    }
    /// Adds a deletion.
    pub fn deletion(mut self, d: SceneEntityDeletion) -> Self {
        self.deletions.push(d);
        self
    }
}

/// `foxglove.FrameTransform`: the pose of `child_frame_id` in `parent_frame_id`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameTransform {
    /// Timestamp.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// Origin of the child frame in the parent frame.
    pub translation: Vector3,
    /// Orientation of the child frame in the parent frame.
    pub rotation: Quaternion,
}

impl FrameTransform {
    /// `child` placed at `pose` in `parent` at `time_ns`.
    pub fn new(
        parent: impl Into<String>,
        child: impl Into<String>,
        time_ns: u64,
        pose: Pose,
    ) -> FrameTransform {
        FrameTransform {
            timestamp: Time::from_nanos(time_ns),
            parent_frame_id: parent.into(),
            child_frame_id: child.into(),
            translation: pose.position,
            rotation: pose.orientation,
        }
    }
}

/// `foxglove.FrameTransforms`: several transforms in one message.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FrameTransforms {
    /// The transforms.
    pub transforms: Vec<FrameTransform>,
}

/// Severity of a [`Log`] message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LogLevel {
    /// Unknown.
    Unknown = 0,
    /// Debug.
    Debug = 1,
    /// Info.
    Info = 2,
    /// Warning.
    Warning = 3,
    /// Error.
    Error = 4,
    /// Fatal.
    Fatal = 5,
}

/// `foxglove.Log`: a text message for the Log panel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Log {
    /// Timestamp.
    pub timestamp: Time,
    /// Severity.
    pub level: LogLevel,
    /// The message.
    pub message: String,
    /// Process or component name.
    pub name: String,
    /// Source file (may be empty).
    pub file: String,
    /// Line in `file` (0 when unknown).
    pub line: u32,
}

impl Log {
    /// A message from component `name` at `time_ns` (no source location).
    pub fn new(level: LogLevel, name: impl Into<String>, message: impl Into<String>, time_ns: u64) -> Log {
        Log {
            timestamp: Time::from_nanos(time_ns),
            level,
            message: message.into(),
            name: name.into(),
            file: String::new(),
            line: 0,
        }
    }
}

/// `foxglove.PoseInFrame`: one timestamped pose.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseInFrame {
    /// Timestamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: String,
    /// The pose.
    pub pose: Pose,
}

impl PoseInFrame {
    /// `pose` in `frame_id` at `time_ns`.
    pub fn new(frame_id: impl Into<String>, time_ns: u64, pose: Pose) -> PoseInFrame {
        PoseInFrame { timestamp: Time::from_nanos(time_ns), frame_id: frame_id.into(), pose }
    }
}

/// `foxglove.PosesInFrame`: a timestamped list of poses (e.g. a path).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PosesInFrame {
    /// Timestamp.
    pub timestamp: Time,
    /// Frame of reference.
    pub frame_id: String,
    /// The poses.
    pub poses: Vec<Pose>,
}

impl PosesInFrame {
    /// `poses` in `frame_id` at `time_ns`.
    pub fn new(frame_id: impl Into<String>, time_ns: u64, poses: Vec<Pose>) -> PosesInFrame {
        PosesInFrame { timestamp: Time::from_nanos(time_ns), frame_id: frame_id.into(), poses }
    }
}

macro_rules! serialize_as_integer {
    ($($t:ty),*) => {$(
        impl Serialize for $t {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_u8(*self as u8)
            }
        }
    )*};
}
serialize_as_integer!(LineType, SceneEntityDeletionType, LogLevel);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{foxglove_schema_value, validate};
    use serde_json::json;

    fn valid<T: FoxgloveMessage>(m: &T) -> serde_json::Value {
        let v = serde_json::to_value(m).unwrap();
        validate(foxglove_schema_value(T::SCHEMA_NAME).unwrap(), &v).unwrap_or_else(|e| panic!("{e}"));
        v
    }

    #[test]
    fn times_split_into_seconds_and_nanoseconds() {
        assert_eq!(Time::from_nanos(3_250_000_001), Time { sec: 3, nsec: 250_000_001 });
        assert_eq!(Time::from_nanos(3_250_000_001).as_nanos(), 3_250_000_001);
        assert_eq!(Duration::from_nanos(-500_000_000), Duration { sec: -1, nsec: 500_000_000 });
        assert_eq!(Duration::from_nanos(1_000_000_000), Duration { sec: 1, nsec: 0 });
    }

    #[test]
    fn rotations() {
        let q = Quaternion::from_axis_angle(Vector3::new(0.0, 0.0, 2.0), std::f64::consts::FRAC_PI_2);
        let p = Pose::planar(1.0, 2.0, 0.0, std::f64::consts::FRAC_PI_2);
        assert!((q.z - p.orientation.z).abs() < 1e-15 && (q.w - p.orientation.w).abs() < 1e-15);
        assert!((q.z - 0.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(Quaternion::from_axis_angle(Vector3::default(), 1.0), Quaternion::identity());
        // +x onto +y is a quarter turn about z; onto -x a half turn.
        let q = Quaternion::x_onto(Vector3::new(0.0, 3.0, 0.0));
        assert!((q.z - 0.5f64.sqrt()).abs() < 1e-15 && (q.w - 0.5f64.sqrt()).abs() < 1e-15);
        let q = Quaternion::x_onto(Vector3::new(-1.0, 0.0, 0.0));
        assert!((q.z.abs() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn messages_serialize_as_the_official_schemas_expect() {
        let red = Color::rgba(1.0, 0.0, 0.0, 0.5);
        let e = SceneEntity::new("box", "world", 1_500_000_000)
            .meta("node", "3")
            .cube(CubePrimitive::new(Pose::planar(0.0, 0.0, 0.0, 0.3), Vector3::new(1.0, 1.0, 0.1), red))
            .sphere(SpherePrimitive::ball(Point3::new(0.5, 0.0, 0.0), 0.1, red))
            .cylinder(CylinderPrimitive::new(Pose::identity(), Vector3::new(0.1, 0.1, 1.0), red))
            .line(LinePrimitive::new(
                LineType::LineList,
                vec![Point3::default(), Point3::new(1.0, 0.0, 0.0)],
                0.01,
                red,
            ))
            .triangles(TriangleListPrimitive::new(vec![Point3::default(); 3], red))
            .text(TextPrimitive::new(Pose::identity(), "node 3", 0.1, red))
            .arrow(ArrowPrimitive::between(Point3::default(), Point3::new(0.0, 1.0, 0.0), 0.02, red))
            .model(ModelPrimitive::from_url(Pose::identity(), "package://x.glb"));
        let u = SceneUpdate::new(vec![e]).deletion(SceneEntityDeletion::all(0));
        let v = valid(&u);
        assert_eq!(v["entities"][0]["timestamp"], json!({"sec": 1, "nsec": 500_000_000}));
        assert_eq!(v["entities"][0]["lines"][0]["type"], 2);
        assert_eq!(v["deletions"][0]["type"], 1);
        assert_eq!(v["entities"][0]["lifetime"], json!({"sec": 0, "nsec": 0}));
        let log = Log::new(LogLevel::Warning, "planner", "hello", 7);
        assert_eq!(valid(&log)["level"], 3);
        let t = FrameTransform::new("world", "box", 7, Pose::planar(1.0, 2.0, 0.0, 0.5));
        valid(&t);
        valid(&FrameTransforms { transforms: vec![t] });
        valid(&PoseInFrame::new("world", 7, Pose::identity()));
        valid(&PosesInFrame::new("world", 7, vec![Pose::identity(), Pose::translation(1.0, 0.0, 0.0)]));
    }
}
