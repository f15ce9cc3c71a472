//! A subset of SDF (the format of Drake's and Gazebo's models), read with `roxmltree`.
//!
//! Supported (SDF 1.7 frame semantics): one `<model>`; `<link>` with `<pose>` (in the model
//! frame; `relative_to="__model__"` or none), `<inertial>` (`<mass>`, `<inertia>` with `ixx` ..
//! `izz`, optional `<pose>` in the link frame), `<collision>` with `<pose>` (in the link frame),
//! `<geometry>` and `<surface><friction><ode><mu>`; `<joint>` of type revolute, prismatic, fixed
//! or continuous with `<parent>`, `<child>`, `<axis><xyz>` (`expressed_in="__model__"`, the parent
//! or child link, or none: the joint frame, which is the child link's frame; SDF 1.6's
//! `<use_parent_model_frame>` too; default `0 0 1`) and `<axis><limit><lower>`/`<upper>`. A joint
//! `<pose>` other than zero, `<include>`, nested models and other `relative_to` frames are
//! errors. Visuals, the model's own `<pose>` (its placement in a world) and other elements
//! are ignored.

use super::raw::{
    RawCollision, RawGeometry, RawInertial, RawJoint, RawJointKind, RawLink, RawModel, inertia_in_link,
    inertia_matrix, pose_from_xyz_rpy, pose_inverse, transpose,
};
use crate::math::{Pose, V3};
use roxmltree::{Document, Node};
use std::collections::HashMap;

struct Reader<'a> {
    doc: &'a Document<'a>,
}

impl<'a> Reader<'a> {
    fn line(&self, n: Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }
    fn child<'b>(&self, n: Node<'b, 'b>, name: &str) -> Option<Node<'b, 'b>> {
        n.children().find(|c| c.is_element() && c.tag_name().name() == name)
    }
    /// The numbers in element `n` (exactly `count` of them; `what` names it in errors).
    fn numbers(&self, n: Node, what: &str, count: usize) -> Result<Vec<f64>, String> {
        let text = n.text().unwrap_or("");
        let parsed: Result<Vec<f64>, _> = text.split_whitespace().map(str::parse::<f64>).collect();
        let at = format!("line {}: {what}", self.line(n));
        let v = parsed.map_err(|_| format!("{at} = \"{}\": not a list of numbers", text.trim()))?;
        if v.len() != count {
            let expected = crate::text::plural(count, "number");
            return Err(format!("{at} = \"{}\": expected {expected}, got {}", text.trim(), v.len()));
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(format!("{at} = \"{}\": every value must be finite (no NaN or inf)", text.trim()));
        }
        Ok(v)
    }
    fn number(&self, n: Node, what: &str) -> Result<f64, String> {
        Ok(self.numbers(n, what, 1)?[0])
    }
    /// The number in child `name` of `n`, if present.
    fn child_number(&self, n: Node, name: &str, what: &str) -> Result<Option<f64>, String> {
        match self.child(n, name) {
            Some(c) => Ok(Some(self.number(c, &format!("{what} {name}"))?)),
            None => Ok(None),
        }
    }
    /// The `<pose>` child of `n` (identity when absent); `allowed` lists the accepted
    /// `relative_to` frames besides none.
    fn pose(&self, n: Node, what: &str, allowed: &[&str]) -> Result<Pose<f64>, String> {
        let Some(p) = self.child(n, "pose") else { return Ok(Pose::identity()) };
        let at = format!("line {}: {what} pose", self.line(p));
        if let Some(r) = p.attribute("relative_to")
            && !allowed.contains(&r)
        {
            return Err(format!(
                "{at} relative_to = \"{r}\": not supported (accepted: none{})",
                allowed.iter().map(|a| format!(", \"{a}\"")).collect::<String>()
            ));
        }
        if let Some(f) = p.attribute("rotation_format")
            && f != "euler_rpy"
        {
            return Err(format!("{at} rotation_format = \"{f}\": not supported (euler_rpy)"));
        }
        let degrees = match p.attribute("degrees") {
            None | Some("false") | Some("0") => false,
            Some("true") | Some("1") => true,
            Some(d) => return Err(format!("{at} degrees = \"{d}\": expected true or false")),
        };
        if p.text().unwrap_or("").trim().is_empty() {
            return Ok(Pose::identity());
        }
        let v = self.numbers(p, &format!("{what} pose"), 6)?;
        let k = if degrees { std::f64::consts::PI / 180.0 } else { 1.0 };
        Ok(pose_from_xyz_rpy([v[0], v[1], v[2]], [v[3] * k, v[4] * k, v[5] * k]))
    }
    fn name(&self, n: Node, what: &str) -> Result<String, String> {
        match n.attribute("name") {
            Some(s) if !s.is_empty() => Ok(s.to_string()),
            _ => Err(format!("line {}: {what}: missing `name` attribute", self.line(n))),
        }
    }
    fn text(&self, n: Node, name: &str, what: &str) -> Result<String, String> {
        let c =
            self.child(n, name).ok_or_else(|| format!("line {}: {what}: missing <{name}>", self.line(n)))?;
        let t = c.text().unwrap_or("").trim().to_string();
        if t.is_empty() {
            return Err(format!("line {}: {what} <{name}>: empty", self.line(c)));
        }
        Ok(t)
    }
}

fn elements<'b>(n: Node<'b, 'b>) -> impl Iterator<Item = Node<'b, 'b>> {
    n.children().filter(|c| c.is_element())
}

/// Parses SDF text into the loader's intermediate model; the error names the element (with
/// its line) and the reason.
pub(super) fn parse(text: &str) -> Result<RawModel, String> {
    let doc = Document::parse(text).map_err(|e| format!("malformed XML: {e}"))?;
    let r = Reader { doc: &doc };
    let root = doc.root_element();
    if root.tag_name().name() != "sdf" {
        return Err(format!(
            "line {}: root element <{}>: expected <sdf>",
            r.line(root),
            root.tag_name().name()
        ));
    }
    let mut models = Vec::new();
    for c in elements(root) {
        match c.tag_name().name() {
            "model" => models.push(c),
            "world" => {
                return Err(format!(
                    "line {}: <world>: not supported (the file must hold one <model>)",
                    r.line(c)
                ));
            }
            _ => {}
        }
    }
    let model = match models.as_slice() {
        [m] => *m,
        [] => return Err(format!("line {}: <sdf>: no <model>", r.line(root))),
        _ => {
            return Err(format!(
                "line {}: <sdf>: {} models; the file must hold exactly one <model>",
                r.line(models[1]),
                models.len()
            ));
        }
    };
    // Links, with their poses in the model frame.
    let mut raw = RawModel::default();
    let mut link_pose: HashMap<String, Pose<f64>> = HashMap::new();
    let mut joint_nodes = Vec::new();
    for c in elements(model) {
        match c.tag_name().name() {
            "link" => {
                let name = r.name(c, "link")?;
                let what = format!("link \"{name}\"");
                let pose = r.pose(c, &what, &["__model__"])?;
                let inertial = match r.child(c, "inertial") {
                    Some(i) => Some(inertial(&r, i, &what, &name)?),
                    None => None,
                };
                let mut collisions = Vec::new();
                for (k, col) in elements(c).filter(|e| e.tag_name().name() == "collision").enumerate() {
                    collisions.push(collision(&r, col, k, &what, &name)?);
                }
                link_pose.insert(name.clone(), pose);
                raw.links.push(RawLink {
                    name,
                    at: format!("line {}: {what}", r.line(c)),
                    inertial,
                    collisions,
                });
            }
            "joint" => joint_nodes.push(c),
            "include" | "model" => {
                return Err(format!(
                    "line {}: <{}> in the model: not supported (one flat model)",
                    r.line(c),
                    c.tag_name().name()
                ));
            }
            _ => {}
        }
    }
    for c in joint_nodes {
        raw.joints.push(joint(&r, c, &link_pose)?);
    }
    Ok(raw)
}

fn inertial(r: &Reader, n: Node, what: &str, link: &str) -> Result<RawInertial, String> {
    let what = format!("{what} inertial");
    let pose = r.pose(n, &what, &[link])?;
    let at = format!("line {}: {what}", r.line(n));
    let mass = r.child_number(n, "mass", &what)?.ok_or_else(|| format!("{at}: missing <mass>"))?;
    if mass.is_nan() || mass < 0.0 {
        return Err(format!("{at} mass = {mass}: must be >= 0 (kg)"));
    }
    let i = r.child(n, "inertia").ok_or_else(|| format!("{at}: missing <inertia>"))?;
    let iw = format!("{what} inertia");
    let diag = |k: &str| -> Result<f64, String> {
        r.child_number(i, k, &iw)?.ok_or_else(|| format!("line {}: {iw}: missing <{k}>", r.line(i)))
    };
    let off = |k: &str| -> Result<f64, String> { Ok(r.child_number(i, k, &iw)?.unwrap_or(0.0)) };
    let m = inertia_matrix(diag("ixx")?, off("ixy")?, off("ixz")?, diag("iyy")?, off("iyz")?, diag("izz")?);
    Ok(RawInertial { at, mass, com: pose.pos.re(), inertia: inertia_in_link(&pose.rot, &m) })
}

fn collision(r: &Reader, n: Node, k: usize, what: &str, link: &str) -> Result<RawCollision, String> {
    let name = n.attribute("name").map_or_else(|| format!("collision_{k}"), str::to_string);
    let what = format!("{what} collision \"{name}\"");
    let at = format!("line {}: {what}", r.line(n));
    let pose = r.pose(n, &what, &[link])?;
    let g = r.child(n, "geometry").ok_or_else(|| format!("{at}: missing <geometry>"))?;
    let shape = elements(g).next().ok_or_else(|| format!("{at} geometry: empty"))?;
    let gw = format!("{what} geometry");
    let geometry = match shape.tag_name().name() {
        "sphere" => RawGeometry::Sphere(
            r.child_number(shape, "radius", &format!("{gw} sphere"))?
                .ok_or_else(|| format!("{at} geometry sphere: missing <radius>"))?,
        ),
        "box" => {
            let s = r.child(shape, "size").ok_or_else(|| format!("{at} geometry box: missing <size>"))?;
            let v = r.numbers(s, &format!("{gw} box size"), 3)?;
            RawGeometry::Box([v[0], v[1], v[2]])
        }
        "capsule" => {
            let cw = format!("{gw} capsule");
            let rad = r
                .child_number(shape, "radius", &cw)?
                .ok_or_else(|| format!("{at} geometry capsule: missing <radius>"))?;
            let len = r
                .child_number(shape, "length", &cw)?
                .ok_or_else(|| format!("{at} geometry capsule: missing <length>"))?;
            RawGeometry::Capsule(rad, len)
        }
        other => RawGeometry::Unsupported(other.to_string()),
    };
    let friction =
        match r.child(n, "surface").and_then(|s| r.child(s, "friction")).and_then(|f| r.child(f, "ode")) {
            Some(ode) => r.child_number(ode, "mu", &format!("{what} surface friction ode"))?,
            None => None,
        };
    Ok(RawCollision { name, at, pose, geometry, friction })
}

fn joint(r: &Reader, n: Node, link_pose: &HashMap<String, Pose<f64>>) -> Result<RawJoint, String> {
    let name = r.name(n, "joint")?;
    let what = format!("joint \"{name}\"");
    let at = format!("line {}: {what}", r.line(n));
    let kind = match n.attribute("type") {
        Some("revolute") => RawJointKind::Revolute,
        Some("prismatic") => RawJointKind::Prismatic,
        Some("fixed") => RawJointKind::Fixed,
        Some("continuous") => RawJointKind::Continuous,
        Some(t) => RawJointKind::Other(t.to_string()),
        None => return Err(format!("{at}: missing `type` attribute")),
    };
    let parent = r.text(n, "parent", &what)?;
    let child = r.text(n, "child", &what)?;
    let find = |l: &str, role: &str| {
        link_pose.get(l).copied().ok_or_else(|| format!("{at}: {role} link \"{l}\": no link with this name"))
    };
    // The world is the model frame (an object model is not welded; the tree check rejects a
    // world joint in a welded model).
    let x_mp = if parent == "world" { Pose::identity() } else { find(&parent, "parent")? };
    let x_mc = find(&child, "child")?;
    let joint_pose = r.pose(n, &what, &[child.as_str()])?;
    let moved = joint_pose.pos.norm() > 0.0
        || (0..3).any(|i| (0..3).any(|j| joint_pose.rot.r[i].get(j) != if i == j { 1.0 } else { 0.0 }));
    if moved {
        return Err(format!(
            "{at} pose: a joint frame away from the child link's origin is not supported (give the child link's pose instead)"
        ));
    }
    let x_pc = pose_inverse(&x_mp).compose(&x_mc);
    let mut axis = [0.0, 0.0, 1.0];
    let mut limits = None;
    let mut effort = None;
    let mut dynamics = [None; 3];
    if let Some(a) = r.child(n, "axis") {
        let aw = format!("{what} axis");
        if let Some(d) = r.child(a, "dynamics") {
            let dw = format!("{aw} dynamics");
            for (slot, tag) in dynamics.iter_mut().zip(["spring_stiffness", "spring_reference", "damping"]) {
                *slot = r.child_number(d, tag, &dw)?;
            }
        }
        if let Some(x) = r.child(a, "xyz") {
            let v = r.numbers(x, &format!("{aw} xyz"), 3)?;
            let v = V3::cst([v[0], v[1], v[2]]);
            let legacy = r
                .child(a, "use_parent_model_frame")
                .is_some_and(|u| matches!(u.text().map(str::trim), Some("true") | Some("1")));
            let in_child = match x.attribute("expressed_in") {
                Some("__model__") => transpose(&x_mc.rot).mul_v(&v),
                None | Some("") if legacy => transpose(&x_mc.rot).mul_v(&v),
                None | Some("") => v,
                Some(f) if f == child => v,
                Some(f) if f == parent => transpose(&x_pc.rot).mul_v(&v),
                Some(f) => {
                    return Err(format!(
                        "line {}: {aw} xyz expressed_in = \"{f}\": not supported (\"__model__\", the parent or the child link, or none)",
                        r.line(x)
                    ));
                }
            };
            axis = in_child.re();
        }
        if let Some(l) = r.child(a, "limit") {
            let lw = format!("{aw} limit");
            let lo = r.child_number(l, "lower", &lw)?;
            let hi = r.child_number(l, "upper", &lw)?;
            effort = r.child_number(l, "effort", &lw)?.filter(|e| *e > 0.0);
            match (lo, hi) {
                (Some(lo), Some(hi)) => limits = Some([lo, hi]),
                (None, None) => {}
                _ => {
                    return Err(format!("line {}: {lw}: give both <lower> and <upper>", r.line(l)));
                }
            }
        }
    }
    Ok(RawJoint { name, at, kind, parent, child, parent_to_child: x_pc, axis, limits, effort, dynamics })
}
