//! Conversion of a parsed model file ([`RawModel`]) into [`BodySpec`]s: the link tree, the
//! entry's fields, then one body per link (mass properties, collision shapes, joint). See
//! `model_file` for the rules.

use super::model_entry::{KpSpec, ModelFileSpec, WeldSpec};
use super::raw::{RawCollision, RawGeometry, RawJoint, RawJointKind, RawLink, RawModel, rpy_from_rot};
use super::{BodySpec, FieldError, InertiaSpec, JointSpec, JointType, Role, ShapeSpec};
use crate::math::{M3, Pose, V3};
use std::collections::HashMap;

mod articulated;

/// Why a model file cannot be converted.
pub(super) enum Fail {
    /// A problem in the file (the reason, with the element).
    File(String),
    /// A problem with the entry's own fields.
    Field(FieldError),
}

/// Every value finite and at most [`super::MAX_MAGNITUDE`] in magnitude (joint limits, where
/// files write 1e16 for "unlimited", are checked for finiteness only, then for that).
fn finite(at: &str, what: &str, v: &[f64]) -> Result<(), Fail> {
    if !v.iter().all(|x| x.is_finite()) {
        return Err(Fail::File(format!("{at} {what} = {v:?}: every value must be finite (no NaN or inf)")));
    }
    if v.iter().any(|x| x.abs() > super::MAX_MAGNITUDE) {
        return Err(Fail::File(format!(
            "{at} {what} = {v:?}: |value| > {:e}: beyond the range of the solvers (SI units)",
            super::MAX_MAGNITUDE
        )));
    }
    Ok(())
}

fn pose_finite(at: &str, what: &str, p: &Pose<f64>) -> Result<(), Fail> {
    let mut v: Vec<f64> = p.pos.re().to_vec();
    for r in &p.rot.r {
        v.extend(r.re());
    }
    finite(at, what, &v)
}

/// The position and orientation of weld `w`, whose fields are named `{field}.xyz` and so on.
fn weld_pose(field: &str, w: &WeldSpec) -> Result<(Vec<f64>, Option<Vec<f64>>), Fail> {
    let f = |k: &str| format!("{field}.{k}");
    let xyz = w.xyz.clone().unwrap_or_else(|| vec![0.0; 3]);
    super::check_vec(&f("xyz"), &xyz, 3).map_err(Fail::Field)?;
    let rpy = match (&w.rpy, &w.rpy_deg) {
        (Some(_), Some(_)) => {
            return Err(Fail::Field(FieldError::new(
                f("rpy_deg"),
                w.rpy_deg.as_deref().unwrap_or_default(),
                "give either `rpy` or `rpy_deg`, not both",
            )));
        }
        (Some(r), None) => {
            super::check_vec(&f("rpy"), r, 3).map_err(Fail::Field)?;
            Some(r.clone())
        }
        (None, Some(d)) => {
            super::check_vec(&f("rpy_deg"), d, 3).map_err(Fail::Field)?;
            Some(d.iter().map(|x| x.to_radians()).collect())
        }
        (None, None) => None,
    };
    Ok((xyz, rpy))
}

/// The link tree: for each link its parent joint (index into `raw.joints`), and the root link.
/// `several_roots`: the entry welds each root link (`welds`), so the links may form several
/// trees.
fn tree(raw: &RawModel, welded: bool, several_roots: bool) -> Result<(usize, Vec<Option<usize>>), Fail> {
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in raw.links.iter().enumerate() {
        if l.name.is_empty() {
            return Err(Fail::File(format!("{}: a link needs a non-empty name", l.at)));
        }
        if l.name == "world" {
            return Err(Fail::File(format!("{}: the name `world` is reserved", l.at)));
        }
        if index.insert(l.name.as_str(), i).is_some() {
            return Err(Fail::File(format!("{}: duplicate link name", l.at)));
        }
    }
    if raw.links.is_empty() {
        return Err(Fail::File("the model has no links".into()));
    }
    let mut parent_joint: Vec<Option<usize>> = vec![None; raw.links.len()];
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    for (j, joint) in raw.joints.iter().enumerate() {
        if joint_names.insert(joint.name.as_str(), ()).is_some() {
            return Err(Fail::File(format!("{}: duplicate joint name", joint.at)));
        }
        if joint.parent == "world" && welded {
            return Err(Fail::File(format!(
                "{}: parent `world`: a welded model (a robot) has no joints to the world (its root link is welded with the entry's `weld`)",
                joint.at
            )));
        }
        let p = if joint.parent == "world" {
            usize::MAX
        } else {
            *index.get(joint.parent.as_str()).ok_or_else(|| {
                Fail::File(format!("{}: parent link \"{}\": no link with this name", joint.at, joint.parent))
            })?
        };
        let c = *index.get(joint.child.as_str()).ok_or_else(|| {
            Fail::File(format!("{}: child link \"{}\": no link with this name", joint.at, joint.child))
        })?;
        if p == c {
            return Err(Fail::File(format!(
                "{}: parent and child are the same link \"{}\"",
                joint.at, joint.child
            )));
        }
        if let Some(prev) = parent_joint[c] {
            return Err(Fail::File(format!(
                "{}: link \"{}\" has two parents (also the child of joint \"{}\"); the links must form a tree",
                joint.at, joint.child, raw.joints[prev].name
            )));
        }
        parent_joint[c] = Some(j);
    }
    let world_joint = |i: usize| parent_joint[i].is_some_and(|j| raw.joints[j].parent == "world");
    let roots: Vec<usize> =
        (0..raw.links.len()).filter(|&i| parent_joint[i].is_none() || world_joint(i)).collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(Fail::File(
                "the joints form a cycle: every link has a parent joint (no root link)".into(),
            ));
        }
        [r, ..] if several_roots => *r,
        _ => {
            let names: Vec<&str> = roots.iter().map(|&r| raw.links[r].name.as_str()).collect();
            return Err(Fail::File(format!(
                "several root links (links that are no joint's child): {names:?}; the links must form one tree, \
                 or, for a robot, give each root link a weld: `welds = {{ {} = {{ xyz = [..], rpy = [..] }}, .. }}`",
                names[0]
            )));
        }
    };
    // Every link must reach the root (else there is a cycle among the others).
    for start in 0..raw.links.len() {
        let mut l = start;
        let mut steps = 0;
        while let Some(j) = parent_joint[l].filter(|&j| raw.joints[j].parent != "world") {
            l = index[raw.joints[j].parent.as_str()];
            steps += 1;
            if steps > raw.links.len() {
                return Err(Fail::File(format!(
                    "{}: the joints form a cycle through link \"{}\"",
                    raw.joints[j].at, raw.links[start].name
                )));
            }
        }
    }
    Ok((root, parent_joint))
}

/// The capsule frame rotation: our capsule runs along the first axis, the file's along z;
/// `Ry(-pi/2)` maps x onto z.
const X_TO_Z: [[f64; 3]; 3] = [[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];

/// A collision element left out because of `skip_unsupported_geometry`.
#[derive(Clone, Debug)]
pub(super) struct Skipped {
    /// Its link, as the file names it.
    pub link: String,
    /// Its collision name within the link.
    pub collision: String,
    /// The geometry element (`cylinder`, `mesh`, ...).
    pub kind: String,
}

/// The entry being converted: its fields, checked, and how to name them.
struct Entry<'a> {
    spec: &'a ModelFileSpec,
    index: usize,
    /// The friction of links for which the file gives none.
    default_friction: f64,
}

impl Entry<'_> {
    /// The path of the entry's field `k` (`models[0].kp`).
    fn field(&self, k: &str) -> String {
        format!("models[{}].{k}", self.index)
    }
    fn welded(&self) -> bool {
        self.spec.weld.is_some() || self.spec.welds.is_some()
    }
}

/// The bodies of entry `index` from its parsed file: the link tree and the entry's fields are
/// checked, then each link becomes a body (root first, then the links in the order of their
/// joints in the file); also the collision elements skipped.
pub(super) fn convert(
    spec: &ModelFileSpec,
    index: usize,
    raw: &RawModel,
) -> Result<(Vec<BodySpec>, Vec<Skipped>), Fail> {
    let several = spec.welds.is_some();
    let (root, parent_joint) = tree(raw, spec.weld.is_some() || several, several)?;
    let entry = check_entry(spec, index, raw)?;
    let roots: Vec<usize> = (0..raw.links.len()).filter(|&i| parent_joint[i].is_none()).collect();
    check_welds(&entry, raw, &roots)?;
    let mut bodies = Vec::new();
    let mut skipped = Vec::new();
    if !entry.welded() && (raw.links.len() > 1 || parent_joint[root].is_some()) {
        let bodies = articulated::articulated_object(&entry, raw, &parent_joint, &mut skipped)?;
        return Ok((bodies, skipped));
    }
    if !entry.welded() && spec.joint_dynamics.is_some() {
        return Err(Fail::Field(FieldError::new(
            entry.field("joint_dynamics"),
            "given",
            "the object has one link and no joint (a free body): there is no joint to give a spring",
        )));
    }
    for li in link_order(raw, if several { &roots } else { std::slice::from_ref(&root) }) {
        let link = &raw.links[li];
        let mass = if entry.welded() { MassProps::default() } else { object_mass(link)? };
        let (shapes, friction) = link_shapes(&entry, link, mass.com, &mut skipped)?;
        let body = match parent_joint[li] {
            None if entry.welded() => welded_root(&entry, link, friction, shapes)?,
            None => free_object(link, mass, friction, shapes),
            Some(j) => jointed_link(&entry, &raw.joints[j], link, friction, shapes)?,
        };
        bodies.push(body);
    }
    Ok((bodies, skipped))
}

/// The entry's own fields against the file: `kp` (robots only, every movable joint), one link
/// for an object, `friction` and `continuous_limits`.
fn check_entry<'a>(spec: &'a ModelFileSpec, index: usize, raw: &RawModel) -> Result<Entry<'a>, Fail> {
    let mut entry = Entry { spec, index, default_friction: 1.0 };
    check_kp(&entry, raw)?;
    if entry.welded() && spec.joint_dynamics.is_some() {
        return Err(Fail::Field(FieldError::new(
            entry.field("joint_dynamics"),
            "given",
            "springs and dampers are for the joints of objects (a welded model is a robot)",
        )));
    }
    if let Some(mu) = spec.friction {
        super::check_nonnegative(&entry.field("friction"), mu).map_err(Fail::Field)?;
        entry.default_friction = mu;
    }
    if let Some(map) = &spec.limits {
        let movable: Vec<&str> =
            raw.joints.iter().filter(|j| j.kind != RawJointKind::Fixed).map(|j| j.name.as_str()).collect();
        if let Some(name) = map.keys().find(|k| !movable.contains(&k.as_str())) {
            return Err(Fail::Field(FieldError::new(
                entry.field(&format!("limits.{name}")),
                map[name],
                format!("the file has no movable joint \"{name}\" (its movable joints: {movable:?})"),
            )));
        }
    }
    if let Some(l) = spec.continuous_limits {
        super::check_finite(&entry.field("continuous_limits"), &l).map_err(Fail::Field)?;
        if l[0] >= l[1] {
            return Err(Fail::Field(FieldError::new(
                entry.field("continuous_limits"),
                l,
                "lower limit must be below upper limit",
            )));
        }
    }
    Ok(entry)
}

/// `kp`: given for a welded model with movable joints (a per-joint table naming exactly its
/// movable joints), not for an object.
fn check_kp(entry: &Entry, raw: &RawModel) -> Result<(), Fail> {
    let field = |k: &str| entry.field(k);
    let movable = || raw.joints.iter().filter(|j| j.kind != RawJointKind::Fixed);
    match (entry.welded(), &entry.spec.kp) {
        (true, Some(KpSpec::Uniform(kp))) => super::check_positive(&field("kp"), *kp).map_err(Fail::Field)?,
        (true, Some(KpSpec::PerJoint(map))) => {
            for (name, kp) in map {
                super::check_positive(&field(&format!("kp.{name}")), *kp).map_err(Fail::Field)?;
                if !movable().any(|j| j.name == *name) {
                    let known: Vec<&str> = movable().map(|j| j.name.as_str()).collect();
                    return Err(Fail::Field(FieldError::new(
                        field(&format!("kp.{name}")),
                        kp,
                        format!("the file has no movable joint \"{name}\" (its movable joints: {known:?})"),
                    )));
                }
            }
            if let Some(j) = movable().find(|j| !map.contains_key(&j.name)) {
                return Err(Fail::Field(FieldError::missing(
                    field(&format!("kp.{}", j.name)),
                    "a per-joint kp table must give every movable joint's stiffness",
                )));
            }
        }
        (true, None) if movable().next().is_some() => {
            return Err(Fail::Field(FieldError::missing(
                field("kp"),
                "a welded model is a robot: give the stiffness kp (N m/rad or N/m, > 0) of its joints",
            )));
        }
        (false, Some(kp)) => {
            return Err(Fail::Field(FieldError::new(
                field("kp"),
                kp,
                "a model without `weld` is an object (unactuated); kp is for robots",
            )));
        }
        _ => {}
    }
    Ok(())
}

/// The links in body order: the roots first, then the child of each joint in file order.
fn link_order(raw: &RawModel, roots: &[usize]) -> Vec<usize> {
    let mut order = roots.to_vec();
    order.extend(raw.joints.iter().filter_map(|j| raw.links.iter().position(|l| l.name == j.child)));
    order
}

/// `welds` (excluding `weld`) names every root link of the file and nothing else.
fn check_welds(entry: &Entry, raw: &RawModel, roots: &[usize]) -> Result<(), Fail> {
    let Some(welds) = &entry.spec.welds else { return Ok(()) };
    if entry.spec.weld.is_some() {
        return Err(Fail::Field(FieldError::new(
            entry.field("welds"),
            "given",
            "give either `weld` or `welds`, not both",
        )));
    }
    let names: Vec<&str> = roots.iter().map(|&r| raw.links[r].name.as_str()).collect();
    if let Some(other) = welds.keys().find(|k| !names.contains(&k.as_str())) {
        return Err(Fail::Field(FieldError::new(
            entry.field(&format!("welds.{other}")),
            other,
            format!("not a root link of the file (its root links: {names:?})"),
        )));
    }
    if let Some(missing) = names.iter().find(|n| !welds.contains_key(**n)) {
        return Err(Fail::Field(FieldError::missing(
            entry.field(&format!("welds.{missing}")),
            format!("`welds` gives every root link a pose (the file's root links: {names:?})"),
        )));
    }
    Ok(())
}

/// The mass properties of a body: none for robot links (massless in the quasi-dynamic model).
#[derive(Default)]
struct MassProps {
    /// Centre of mass in the link frame (m): the body frame's offset from the link frame.
    com: [f64; 3],
    /// Mass (kg).
    mass: Option<f64>,
    /// Inertia about the centre of mass in the link's axes.
    inertia: Option<InertiaSpec>,
}

/// An object link's centre of mass, mass and inertia, checked.
fn object_mass(link: &RawLink) -> Result<MassProps, Fail> {
    let Some(inertial) = &link.inertial else {
        return Err(Fail::File(format!(
            "{}: an object needs an <inertial> with mass and inertia; the file gives none",
            link.at
        )));
    };
    finite(&inertial.at, "mass", &[inertial.mass])?;
    if inertial.mass <= 0.0 {
        return Err(Fail::File(format!("{} mass = {}: must be > 0", inertial.at, inertial.mass)));
    }
    finite(&inertial.at, "com", &inertial.com)?;
    let flat: Vec<f64> = inertial.inertia.iter().flatten().copied().collect();
    finite(&inertial.at, "inertia", &flat)?;
    let mut chol = flat.clone();
    if !crate::math::cholesky_in_place(&mut chol, 3) {
        return Err(Fail::File(format!(
            "{} inertia = {:?}: must be positive definite",
            inertial.at, inertial.inertia
        )));
    }
    Ok(MassProps {
        com: inertial.com,
        mass: Some(inertial.mass),
        inertia: Some(InertiaSpec::Matrix(inertial.inertia.iter().map(|r| r.to_vec()).collect())),
    })
}

/// A link's collision shapes (positions relative to the body frame at `com`) and its friction
/// (the one its collisions give, else the entry's default); unsupported geometry is skipped
/// into `skipped` or an error.
fn link_shapes(
    entry: &Entry,
    link: &RawLink,
    com: [f64; 3],
    skipped: &mut Vec<Skipped>,
) -> Result<(Vec<ShapeSpec>, f64), Fail> {
    let mut shapes = Vec::new();
    let mut friction: Option<(f64, &str)> = None;
    let mut seen: HashMap<&str, ()> = HashMap::new();
    for c in &link.collisions {
        if seen.insert(c.name.as_str(), ()).is_some() {
            return Err(Fail::File(format!("{}: duplicate collision name in link \"{}\"", c.at, link.name)));
        }
        pose_finite(&c.at, "pose", &c.pose)?;
        let Some(shape) = collision_shape(entry, link, c, com)? else {
            let kind = match &c.geometry {
                RawGeometry::Unsupported(kind) => kind.clone(),
                _ => String::new(),
            };
            skipped.push(Skipped { link: link.name.clone(), collision: c.name.clone(), kind });
            continue;
        };
        if let Some(mu) = c.friction {
            finite(&c.at, "friction mu", &[mu])?;
            if mu < 0.0 {
                return Err(Fail::File(format!("{} friction mu = {mu}: must be >= 0", c.at)));
            }
            match friction {
                Some((prev, other)) if prev != mu => {
                    return Err(Fail::File(format!(
                        "{} friction mu = {mu}: differs from {prev} of {other}; a link has one friction coefficient",
                        c.at
                    )));
                }
                _ => friction = Some((mu, &c.at)),
            }
        }
        shapes.push(shape);
    }
    Ok((shapes, friction.map_or(entry.default_friction, |(mu, _)| mu)))
}

/// The shape of collision `c` of `link`, its position relative to `com`; `None` when it is
/// unsupported and the entry skips such geometry.
fn collision_shape(
    entry: &Entry,
    link: &RawLink,
    c: &RawCollision,
    com: [f64; 3],
) -> Result<Option<ShapeSpec>, Fail> {
    let name = Some(format!("{}/{}", link.name, c.name));
    let origin = Some((c.pose.pos - V3::cst(com)).re().to_vec());
    let positive = |what: &str, v: &[f64]| -> Result<(), Fail> {
        finite(&format!("{} geometry", c.at), what, v)?;
        if v.iter().any(|x| *x <= 0.0) {
            return Err(Fail::File(format!("{} geometry {what} = {v:?}: must be > 0", c.at)));
        }
        Ok(())
    };
    Ok(Some(match &c.geometry {
        RawGeometry::Sphere(r) => {
            positive("radius", &[*r])?;
            ShapeSpec::Sphere { name, radius: *r, origin }
        }
        RawGeometry::Box(size) => {
            positive("size", size)?;
            let rpy = Some(rpy_from_rot(&c.pose.rot).to_vec());
            ShapeSpec::Box { name, size: size.to_vec(), origin, angle: None, rpy }
        }
        RawGeometry::Capsule(r, length) => {
            positive("radius", &[*r])?;
            positive("length", &[*length])?;
            let rpy = Some(rpy_from_rot(&c.pose.rot.mul_m(&M3::cst(X_TO_Z))).to_vec());
            ShapeSpec::Capsule { name, radius: *r, length: *length, origin, angle: None, rpy }
        }
        RawGeometry::Unsupported(_) if entry.spec.skip_unsupported_geometry => return Ok(None),
        RawGeometry::Unsupported(kind) => {
            return Err(Fail::File(format!(
                "{} geometry: `{kind}` is not supported (sphere, box, capsule); set {} = true to skip such geometry",
                c.at,
                entry.field("skip_unsupported_geometry")
            )));
        }
    }))
}

/// A body of `link` with the given fields and no joint, mass or inertia (the rest filled in
/// by the callers).
fn link_body(link: &RawLink, friction: f64, shapes: Vec<ShapeSpec>) -> BodySpec {
    BodySpec {
        name: link.name.clone(),
        role: Role::Robot,
        parent: None,
        origin: None,
        rpy: None,
        angle: None,
        joint: None,
        joints: Vec::new(),
        mass: None,
        inertia: None,
        com: None,
        friction,
        shapes,
    }
}

/// A robot's root link: fixed to the world at the weld pose.
fn welded_root(
    entry: &Entry,
    link: &RawLink,
    friction: f64,
    shapes: Vec<ShapeSpec>,
) -> Result<BodySpec, Fail> {
    let (field, weld) = match entry.spec.welds.as_ref().and_then(|w| w.get(&link.name)) {
        Some(w) => (entry.field(&format!("welds.{}", link.name)), w.clone()),
        None => (entry.field("weld"), entry.spec.weld.clone().unwrap_or_default()),
    };
    let (xyz, rpy) = weld_pose(&field, &weld)?;
    Ok(BodySpec { origin: Some(xyz), rpy, ..link_body(link, friction, shapes) })
}

/// An object's only link: a free body.
fn free_object(link: &RawLink, mass: MassProps, friction: f64, shapes: Vec<ShapeSpec>) -> BodySpec {
    BodySpec {
        role: Role::Object,
        joint: Some("free".into()),
        mass: mass.mass,
        inertia: mass.inertia,
        ..link_body(link, friction, shapes)
    }
}

/// A robot link below its parent joint: at the joint's pose in the parent link, with one
/// revolute or prismatic joint (none for a fixed joint).
fn jointed_link(
    entry: &Entry,
    joint: &RawJoint,
    link: &RawLink,
    friction: f64,
    shapes: Vec<ShapeSpec>,
) -> Result<BodySpec, Fail> {
    pose_finite(&joint.at, "pose", &joint.parent_to_child)?;
    let kind = match &joint.kind {
        RawJointKind::Revolute | RawJointKind::Continuous => Some(JointType::Revolute),
        RawJointKind::Prismatic => Some(JointType::Prismatic),
        RawJointKind::Fixed => None,
        RawJointKind::Other(t) => {
            return Err(Fail::File(format!(
                "{} type = \"{t}\": not supported (revolute, prismatic, fixed; continuous with {})",
                joint.at,
                entry.field("continuous_limits")
            )));
        }
    };
    let joints = match kind {
        Some(kind) => vec![joint_spec(entry, joint, kind)?],
        None => Vec::new(),
    };
    Ok(BodySpec {
        parent: Some(joint.parent.clone()),
        origin: Some(joint.parent_to_child.pos.re().to_vec()),
        rpy: Some(rpy_from_rot(&joint.parent_to_child.rot).to_vec()),
        joints,
        ..link_body(link, friction, shapes)
    })
}

/// The elementary joint of a movable file joint: its unit axis, limits and stiffness.
fn joint_spec(entry: &Entry, joint: &RawJoint, kind: JointType) -> Result<JointSpec, Fail> {
    finite(&joint.at, "axis", &joint.axis)?;
    let n = joint.axis.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n < 1e-12 {
        return Err(Fail::File(format!("{} axis = {:?}: must be non-zero", joint.at, joint.axis)));
    }
    Ok(JointSpec {
        name: joint.name.clone(),
        kind,
        axis: Some(joint.axis.iter().map(|x| x / n).collect()),
        limits: Some(joint_limits(entry, joint)?),
        kp: match &entry.spec.kp {
            Some(KpSpec::Uniform(kp)) => Some(*kp),
            Some(KpSpec::PerJoint(map)) => map.get(&joint.name).copied(),
            None => None,
        },
        effort: joint.effort,
        stiffness: None,
        rest: None,
        damping: None,
    })
}

/// A movable joint's limits: the entry's `limits` for it, else its `continuous_limits` for a
/// continuous joint, else the file's (required, finite, ordered).
fn joint_limits(entry: &Entry, joint: &RawJoint) -> Result<[f64; 2], Fail> {
    if let Some(l) = entry.spec.limits.as_ref().and_then(|m| m.get(&joint.name)) {
        let field = entry.field(&format!("limits.{}", joint.name));
        super::check_finite(&field, l).map_err(Fail::Field)?;
        if l[0] >= l[1] {
            return Err(Fail::Field(FieldError::new(field, l, "lower limit must be below upper limit")));
        }
        return Ok(*l);
    }
    if joint.kind == RawJointKind::Continuous {
        return entry.spec.continuous_limits.ok_or_else(|| {
            Fail::File(format!(
                "{} type = \"continuous\": robot joints need limits; give {} = [lower, upper] (rad)",
                joint.at,
                entry.field("continuous_limits")
            ))
        });
    }
    let l = joint.limits.ok_or_else(|| {
        Fail::File(format!(
            "{} limit: missing (robot joints need lower and upper limits; give them with {} = {{ {} = [lower, upper] }})",
            joint.at,
            entry.field("limits"),
            joint.name
        ))
    })?;
    if !l.iter().all(|x| x.is_finite()) {
        return Err(Fail::File(format!(
            "{} limit = {l:?}: every value must be finite (no NaN or inf)",
            joint.at
        )));
    }
    if l[0] >= l[1] {
        return Err(Fail::File(format!("{} limit = {l:?}: lower limit must be below upper limit", joint.at)));
    }
    if l[0] <= -1e15 || l[1] >= 1e15 {
        return Err(Fail::File(format!(
            "{} limit = {l:?}: unlimited (robot joints need finite limits)",
            joint.at
        )));
    }
    Ok(l)
}
