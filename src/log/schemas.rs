//! The official Foxglove JSON Schemas that the logs use, embedded in the binary.
//!
//! The files in `src/log/schemas/` are unmodified copies from the npm package `@foxglove/schemas`
//! 2.1.0 (MIT licence; see `schemas/ORIGIN.md`). Foxglove recognises a JSON channel by its schema
//! name, the `title` of the file (e.g. `foxglove.SceneUpdate`).

use serde_json::Value;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// `(schema name, JSON Schema text)` of every embedded schema, sorted by name.
const SCHEMAS: &[(&str, &str)] = &[
    ("foxglove.ArrowPrimitive", include_str!("schemas/ArrowPrimitive.json")),
    ("foxglove.Color", include_str!("schemas/Color.json")),
    ("foxglove.CubePrimitive", include_str!("schemas/CubePrimitive.json")),
    ("foxglove.CylinderPrimitive", include_str!("schemas/CylinderPrimitive.json")),
    ("foxglove.Duration", include_str!("schemas/Duration.json")),
    ("foxglove.FrameTransform", include_str!("schemas/FrameTransform.json")),
    ("foxglove.FrameTransforms", include_str!("schemas/FrameTransforms.json")),
    ("foxglove.Grid", include_str!("schemas/Grid.json")),
    ("foxglove.KeyValuePair", include_str!("schemas/KeyValuePair.json")),
    ("foxglove.LinePrimitive", include_str!("schemas/LinePrimitive.json")),
    ("foxglove.Log", include_str!("schemas/Log.json")),
    ("foxglove.ModelPrimitive", include_str!("schemas/ModelPrimitive.json")),
    ("foxglove.PackedElementField", include_str!("schemas/PackedElementField.json")),
    ("foxglove.Point3", include_str!("schemas/Point3.json")),
    ("foxglove.Pose", include_str!("schemas/Pose.json")),
    ("foxglove.PoseInFrame", include_str!("schemas/PoseInFrame.json")),
    ("foxglove.PosesInFrame", include_str!("schemas/PosesInFrame.json")),
    ("foxglove.Quaternion", include_str!("schemas/Quaternion.json")),
    ("foxglove.SceneEntity", include_str!("schemas/SceneEntity.json")),
    ("foxglove.SceneEntityDeletion", include_str!("schemas/SceneEntityDeletion.json")),
    ("foxglove.SceneUpdate", include_str!("schemas/SceneUpdate.json")),
    ("foxglove.SpherePrimitive", include_str!("schemas/SpherePrimitive.json")),
    ("foxglove.TextPrimitive", include_str!("schemas/TextPrimitive.json")),
    ("foxglove.Timestamp", include_str!("schemas/Timestamp.json")),
    ("foxglove.TriangleListPrimitive", include_str!("schemas/TriangleListPrimitive.json")),
    ("foxglove.Vector3", include_str!("schemas/Vector3.json")),
];

/// The official JSON Schema text of a Foxglove message by schema name (e.g.
/// `"foxglove.SceneUpdate"`), or `None` when it is not one of the embedded schemas.
pub fn foxglove_schema(name: &str) -> Option<&'static str> {
    SCHEMAS.iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
}

/// The names of all embedded Foxglove schemas, sorted.
pub fn foxglove_schema_names() -> impl Iterator<Item = &'static str> {
    SCHEMAS.iter().map(|(n, _)| *n)
}

/// The embedded schema `name`, parsed once per process.
pub fn foxglove_schema_value(name: &str) -> Option<&'static Value> {
    static PARSED: OnceLock<BTreeMap<&'static str, Value>> = OnceLock::new();
    PARSED
        .get_or_init(|| {
            SCHEMAS
                .iter()
                .map(|(n, text)| (*n, serde_json::from_str(text).expect("embedded schemas are valid JSON")))
                .collect()
        })
        .get(name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::validate::check_schema;

    #[test]
    fn every_embedded_schema_is_named_by_its_title_and_uses_the_supported_subset() {
        for (name, _) in SCHEMAS {
            let v = foxglove_schema_value(name).unwrap();
            assert_eq!(v["title"], *name);
            check_schema(v).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let names: Vec<_> = foxglove_schema_names().collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
    }

    #[test]
    fn the_schemas_the_logs_use_are_embedded() {
        for n in [
            "SceneUpdate",
            "FrameTransforms",
            "FrameTransform",
            "Log",
            "PosesInFrame",
            "PoseInFrame",
            "Grid",
            "LinePrimitive",
            "CubePrimitive",
            "SpherePrimitive",
            "CylinderPrimitive",
            "TextPrimitive",
            "Point3",
            "Color",
            "Pose",
        ] {
            assert!(foxglove_schema(&format!("foxglove.{n}")).is_some(), "{n}");
        }
        assert!(foxglove_schema("foxglove.Nope").is_none());
        assert!(foxglove_schema("SceneUpdate").is_none());
    }
}
