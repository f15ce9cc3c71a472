//! The space a task lives in: a plane embedded in 3D (planar tasks) or full 3D.
//!
//! Everything is computed in 3D. A planar task names its plane; its task file then gives points
//! and directions as 2-vectors in plane coordinates, revolute joints rotate about the plane normal,
//! and boxes are prisms of infinite extent along the normal (their cross-section is the rectangle).

use serde::{Deserialize, Serialize};

/// The plane of a planar task, or full 3D.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    /// The x-y plane (normal +z), coordinates (x, y).
    Xy,
    /// The y-z plane (normal +x), coordinates (y, z): rotations positive from +y towards +z.
    Yz,
    /// The x-z plane (normal -y), coordinates (x, z): rotations positive from +x towards +z.
    Xz,
    /// Full 3D.
    #[serde(rename = "3d")]
    Space,
}

impl Plane {
    /// The two in-plane unit axes, or `None` for 3D.
    pub fn axes(&self) -> Option<([f64; 3], [f64; 3])> {
        match self {
            Plane::Xy => Some(([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])),
            Plane::Yz => Some(([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])),
            Plane::Xz => Some(([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
            Plane::Space => None,
        }
    }
    /// The unit normal `e1 x e2` of a plane (rotation axis of planar revolute joints).
    pub fn normal(&self) -> Option<[f64; 3]> {
        self.axes()
            .map(|(a, b)| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
    }
    /// Number of coordinates a point or direction has in the task file: 2 or 3.
    pub fn dim(&self) -> usize {
        if self.axes().is_some() { 2 } else { 3 }
    }
    /// Names of the in-plane axes (for coordinate names such as `box_x`).
    pub fn axis_names(&self) -> [&'static str; 3] {
        match self {
            Plane::Xy => ["x", "y", "z"],
            Plane::Yz => ["y", "z", "x"],
            Plane::Xz => ["x", "z", "y"],
            Plane::Space => ["x", "y", "z"],
        }
    }
    /// Embeds a task-file vector (2 plane coordinates, or 3 for 3D) in 3D. The caller has
    /// checked the length.
    pub fn embed(&self, v: &[f64]) -> [f64; 3] {
        match self.axes() {
            Some((a, b)) => [a[0] * v[0] + b[0] * v[1], a[1] * v[0] + b[1] * v[1], a[2] * v[0] + b[2] * v[1]],
            None => [v[0], v[1], v[2]],
        }
    }
    /// Projects a 3D vector to task coordinates (2 for a plane, 3 for 3D).
    pub fn project(&self, v: [f64; 3]) -> Vec<f64> {
        match self.axes() {
            Some((a, b)) => {
                vec![a[0] * v[0] + a[1] * v[1] + a[2] * v[2], b[0] * v[0] + b[1] * v[1] + b[2] * v[2]]
            }
            None => v.to_vec(),
        }
    }
}
