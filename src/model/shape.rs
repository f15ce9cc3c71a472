//! Collision shapes and their placement on bodies.

use crate::math::Pose;

/// A collision shape, in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A sphere (a disk in planar tasks) centred at the frame origin.
    Sphere {
        /// Radius (m), > 0.
        radius: f64,
    },
    /// A box centred at the frame origin, axis-aligned in its frame. A half-extent of `inf`
    /// makes it a prism along that axis (how planar tasks describe rectangles).
    Box {
        /// Half-extents along the frame axes (m), > 0, `inf` allowed.
        half: [f64; 3],
    },
    /// A capsule: the points within `radius` of the segment from `-half_length` to
    /// `+half_length` along the frame's first axis.
    Capsule {
        /// Radius (m), > 0.
        radius: f64,
        /// Half the length of the core segment (m), > 0.
        half_length: f64,
    },
}

impl Shape {
    /// A short name of the shape type, for messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Shape::Sphere { .. } => "sphere",
            Shape::Box { .. } => "box",
            Shape::Capsule { .. } => "capsule",
        }
    }
}

/// Whether the geometry layer has a signed-distance routine for shapes `a` and `b` (either order):
/// a sphere with anything, and two capsules. [`crate::model::Model::from_spec`] rejects any other
/// contact pair; `crate::geometry::signed_distance` implements exactly these.
pub fn pair_supported(a: &Shape, b: &Shape) -> bool {
    use Shape::*;
    matches!((a, b), (Sphere { .. }, _) | (_, Sphere { .. }) | (Capsule { .. }, Capsule { .. }))
}

/// The shape pairs [`pair_supported`] accepts, for messages (a sphere is a disk, a box a
/// rectangle and a capsule a stadium in planar tasks).
pub const SUPPORTED_PAIRS: &str = "sphere-sphere, sphere-box, sphere-capsule, capsule-capsule";

/// A shape attached to a body (or to the world).
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// Name (unique in the model), for messages and logs.
    pub name: String,
    /// Owning body, `None` for the world.
    pub body: Option<usize>,
    /// Pose of the shape frame in the body frame.
    pub local: Pose<f64>,
    /// The shape.
    pub shape: Shape,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn supported_pairs_lists_exactly_what_pair_supported_accepts() {
        let shapes = [
            Shape::Sphere { radius: 1.0 },
            Shape::Box { half: [1.0; 3] },
            Shape::Capsule { radius: 1.0, half_length: 1.0 },
        ];
        let listed: Vec<&str> = SUPPORTED_PAIRS.split(", ").collect();
        for a in &shapes {
            for b in &shapes {
                let (x, y) = (a.type_name(), b.type_name());
                let named = listed.contains(&format!("{x}-{y}").as_str())
                    || listed.contains(&format!("{y}-{x}").as_str());
                assert_eq!(named, pair_supported(a, b), "{x}-{y}");
            }
        }
    }
}
