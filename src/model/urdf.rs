//! URDF files, read with the `urdf-rs` crate.
//!
//! Joint origins are parent-to-child transforms (the joint frame is the child link's frame);
//! axes are in the joint frame (default `1 0 0`); inertial and collision origins are in the link
//! frame. Joint types revolute, prismatic, fixed and continuous (with the entry's
//! `continuous_limits`); floating, planar and spherical joints and mimic joints are errors.
//! Collision geometry: sphere, box and capsule (along the local z axis, as Drake's extension);
//! cylinder and mesh are unsupported. The text is first checked with `roxmltree`, for malformed
//! XML with a line number and for the lines named in later errors.

use super::raw::{
    RawCollision, RawGeometry, RawInertial, RawJoint, RawJointKind, RawLink, RawModel, inertia_in_link,
    inertia_matrix, pose_from_xyz_rpy,
};
use crate::math::Pose;
use std::collections::HashMap;

fn pose(p: &urdf_rs::Pose) -> Pose<f64> {
    pose_from_xyz_rpy(p.xyz.0, p.rpy.0)
}

/// The numeric attributes of the URDF elements the loader reads: (element, attribute, count).
const NUMERIC_ATTRIBUTES: [(&str, &str, usize); 17] = [
    ("sphere", "radius", 1),
    ("cylinder", "radius", 1),
    ("cylinder", "length", 1),
    ("capsule", "radius", 1),
    ("capsule", "length", 1),
    ("box", "size", 3),
    ("origin", "xyz", 3),
    ("origin", "rpy", 3),
    ("axis", "xyz", 3),
    ("limit", "lower", 1),
    ("limit", "upper", 1),
    ("mass", "value", 1),
    ("inertia", "ixx", 1),
    ("inertia", "iyy", 1),
    ("inertia", "izz", 1),
    ("inertia", "ixy", 1),
    ("inertia", "ixz", 1),
];

/// Checks what the URDF reader would reject with a message naming neither element nor line:
/// numeric attributes that are not `count` numbers, and geometry that is no URDF shape.
fn check_elements(doc: &roxmltree::Document) -> Result<(), String> {
    for n in doc.root_element().descendants().filter(|n| n.is_element()) {
        let tag = n.tag_name().name();
        let line = doc.text_pos_at(n.range().start).row;
        for (_, attr, count) in NUMERIC_ATTRIBUTES.iter().filter(|(t, _, _)| *t == tag) {
            if let Some(v) = n.attribute(*attr) {
                let parsed: Result<Vec<f64>, _> = v.split_whitespace().map(str::parse::<f64>).collect();
                if !parsed.is_ok_and(|p| p.len() == *count) {
                    let expected = crate::text::plural(*count, "number");
                    return Err(format!("line {line}: <{tag}> {attr} = \"{v}\": expected {expected}"));
                }
            }
        }
        if tag == "geometry"
            && let Some(shape) = n.children().find(|c| c.is_element())
            && !["sphere", "box", "cylinder", "capsule", "mesh"].contains(&shape.tag_name().name())
        {
            return Err(format!(
                "line {}: <geometry> <{}>: not a URDF geometry (sphere, box, cylinder, capsule, mesh)",
                doc.text_pos_at(shape.range().start).row,
                shape.tag_name().name()
            ));
        }
    }
    Ok(())
}

/// Parses URDF text into the loader's intermediate model; the error names the element (with
/// its line where known) and the reason.
pub(super) fn parse(text: &str) -> Result<RawModel, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("malformed XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(format!(
            "line {}: root element <{}>: expected <robot>",
            doc.text_pos_at(root.range().start).row,
            root.tag_name().name()
        ));
    }
    let lines = Lines::of(&doc)?;
    check_elements(&doc)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| format!("not a valid URDF robot: {e}"))?;
    let mut raw = RawModel::default();
    for l in &robot.links {
        raw.links.push(link(&lines, l)?);
    }
    raw.joints.extend(robot.joints.iter().map(|j| joint(&lines, j)));
    Ok(raw)
}

/// The lines of links (and their collisions) and joints, by name, for the messages.
struct Lines {
    /// By (tag, name) of links and joints.
    elements: HashMap<(&'static str, String), u32>,
    /// By (link name, collision index).
    collisions: HashMap<(String, usize), u32>,
}

impl Lines {
    /// The lines of `doc`'s links, collisions and joints; also rejects what the URDF reader
    /// would report without a line: an empty `<geometry>` and mimic joints.
    fn of(doc: &roxmltree::Document) -> Result<Lines, String> {
        let mut lines = Lines { elements: HashMap::new(), collisions: HashMap::new() };
        for c in doc.root_element().children().filter(|c| c.is_element()) {
            let line = doc.text_pos_at(c.range().start).row;
            let (tag, Some(name)) = (c.tag_name().name(), c.attribute("name")) else { continue };
            let tag = match tag {
                "link" => "link",
                "joint" => "joint",
                _ => continue,
            };
            lines.elements.entry((tag, name.to_string())).or_insert(line);
            if tag == "link" {
                lines.link_collisions(doc, c, name)?;
            }
            if tag == "joint" && c.children().any(|e| e.is_element() && e.tag_name().name() == "mimic") {
                return Err(format!("line {line}: joint \"{name}\" mimic: mimic joints are not supported"));
            }
        }
        Ok(lines)
    }

    /// The lines of the collisions of link `name` (element `link`).
    fn link_collisions(
        &mut self,
        doc: &roxmltree::Document,
        link: roxmltree::Node,
        name: &str,
    ) -> Result<(), String> {
        let collisions = link.children().filter(|e| e.is_element() && e.tag_name().name() == "collision");
        for (k, col) in collisions.enumerate() {
            let row = doc.text_pos_at(col.range().start).row;
            self.collisions.insert((name.to_string(), k), row);
            // The URDF reader's own message for this is its parser's debug output.
            if let Some(g) = col.children().find(|e| e.is_element() && e.tag_name().name() == "geometry")
                && !g.children().any(|e| e.is_element())
            {
                let collision = match col.attribute("name") {
                    Some(c) => format!("\"{c}\""),
                    None => format!("{k}"),
                };
                return Err(format!(
                    "line {}: link \"{name}\" collision {collision} geometry: empty (expected one shape element: sphere, box, capsule, cylinder or mesh)",
                    doc.text_pos_at(g.range().start).row
                ));
            }
        }
        Ok(())
    }

    /// `line N: <tag> "<name>"` (without the line when unknown).
    fn at(&self, tag: &'static str, name: &str) -> String {
        match self.elements.get(&(tag, name.to_string())) {
            Some(l) => format!("line {l}: {tag} \"{name}\""),
            None => format!("{tag} \"{name}\""),
        }
    }
}

/// A link: its inertial (when the file gives a mass or an inertia) and collisions.
fn link(lines: &Lines, l: &urdf_rs::Link) -> Result<RawLink, String> {
    let link_at = lines.at("link", &l.name);
    let i = &l.inertial;
    let inertia = [i.inertia.ixx, i.inertia.ixy, i.inertia.ixz, i.inertia.iyy, i.inertia.iyz, i.inertia.izz];
    if !i.mass.value.is_finite() || i.mass.value < 0.0 {
        return Err(format!("{link_at} inertial mass = {}: must be finite and >= 0 (kg)", i.mass.value));
    }
    let given = i.mass.value != 0.0 || inertia.iter().any(|x| *x != 0.0);
    let inertial = given.then(|| {
        let p = pose(&i.origin);
        let m = inertia_matrix(inertia[0], inertia[1], inertia[2], inertia[3], inertia[4], inertia[5]);
        RawInertial {
            at: format!("{link_at} inertial"),
            mass: i.mass.value,
            com: p.pos.re(),
            inertia: inertia_in_link(&p.rot, &m),
        }
    });
    let mut collisions = Vec::new();
    for (k, c) in l.collision.iter().enumerate() {
        let name = c.name.clone().filter(|n| !n.is_empty()).unwrap_or_else(|| format!("collision_{k}"));
        let geometry = match &c.geometry {
            urdf_rs::Geometry::Sphere { radius } => RawGeometry::Sphere(*radius),
            urdf_rs::Geometry::Box { size } => RawGeometry::Box(size.0),
            urdf_rs::Geometry::Capsule { radius, length } => RawGeometry::Capsule(*radius, *length),
            urdf_rs::Geometry::Cylinder { .. } => RawGeometry::Unsupported("cylinder".into()),
            urdf_rs::Geometry::Mesh { .. } => RawGeometry::Unsupported("mesh".into()),
        };
        let line =
            lines.collisions.get(&(l.name.clone(), k)).map_or(String::new(), |n| format!("line {n}: "));
        collisions.push(RawCollision {
            name: name.clone(),
            at: format!("{line}link \"{}\" collision \"{name}\"", l.name),
            pose: pose(&c.origin),
            geometry,
            friction: None,
        });
    }
    Ok(RawLink { name: l.name.clone(), at: link_at, inertial, collisions })
}

/// A joint: its type, links, origin, axis and limits.
fn joint(lines: &Lines, j: &urdf_rs::Joint) -> RawJoint {
    use urdf_rs::JointType as T;
    let kind = match j.joint_type {
        T::Revolute => RawJointKind::Revolute,
        T::Prismatic => RawJointKind::Prismatic,
        T::Fixed => RawJointKind::Fixed,
        T::Continuous => RawJointKind::Continuous,
        T::Floating => RawJointKind::Other("floating".into()),
        T::Planar => RawJointKind::Other("planar".into()),
        T::Spherical => RawJointKind::Other("spherical".into()),
    };
    // urdf-rs gives 0, 0 for a missing <limit>; URDF 1.2 gives infinities.
    let l = &j.limit;
    let limits = (l.lower != 0.0 || l.upper != 0.0).then_some([l.lower, l.upper]);
    RawJoint {
        name: j.name.clone(),
        at: lines.at("joint", &j.name),
        kind,
        parent: j.parent.link.clone(),
        child: j.child.link.clone(),
        parent_to_child: pose(&j.origin),
        axis: j.axis.xyz.0,
        limits,
        effort: (l.effort > 0.0).then_some(l.effort),
        dynamics: [None, None, j.dynamics.as_ref().map(|d| d.damping)],
    }
}
