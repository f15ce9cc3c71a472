//! Model files that describe an articulated object: an object model (no `weld`) with several
//! links, or with a joint to the world. Each link with mass becomes an object body on its parent
//! link (or on the world), moved by its joint (revolute, continuous, prismatic or fixed), with
//! its centre of mass, inertia and collisions as the file gives them, and the spring and damper
//! of the joint's `<dynamics>`.
//!
//! Massless links (Drake's dummy links, such as the planar chain `x` prismatic, `y` prismatic,
//! `theta` revolute in `planar_brick.sdf`) are folded into their only child: the child gets
//! their joints before its own. A root link with mass and no joint to the world is a free body
//! (`free`, projected onto `planar` in planar tasks).

use super::super::raw::{RawJoint, RawJointKind, RawModel, rpy_from_rot};
use super::super::{BodySpec, JointSpec, JointType, Role};
use super::{Entry, Fail, Skipped, finite, link_body, link_shapes, object_mass, pose_finite};
use crate::math::Pose;
use std::collections::HashMap;

/// The object bodies of an articulated object file (see the module header); `parent_joint` is
/// each link's joint from its parent link or the world.
pub(super) fn articulated_object(
    entry: &Entry,
    raw: &RawModel,
    parent_joint: &[Option<usize>],
    skipped: &mut Vec<Skipped>,
) -> Result<Vec<BodySpec>, Fail> {
    let index: HashMap<&str, usize> =
        raw.links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();
    let massless: Vec<bool> = raw
        .links
        .iter()
        .map(|l| {
            l.inertial.as_ref().is_none_or(|i| i.mass == 0.0 && i.inertia.iter().flatten().all(|x| *x == 0.0))
        })
        .collect();
    check_joint_dynamics(entry, raw)?;
    let mut bodies = Vec::new();
    for (li, link) in raw.links.iter().enumerate() {
        if massless[li] {
            check_foldable(raw, li, parent_joint)?;
            continue;
        }
        let mass = object_mass(link)?;
        let (shapes, friction) = link_shapes(entry, link, [0.0; 3], skipped)?;
        let (parent, origin, joints) = lineage(entry, raw, li, parent_joint, &index, &massless)?;
        let free = joints.is_empty() && parent_joint[li].is_none();
        bodies.push(BodySpec {
            role: Role::Object,
            parent,
            origin: Some(origin.pos.re().to_vec()),
            rpy: Some(rpy_from_rot(&origin.rot).to_vec()),
            joint: free.then(|| "free".to_string()),
            joints,
            mass: mass.mass,
            inertia: mass.inertia,
            com: Some(mass.com.to_vec()),
            ..link_body(link, friction, shapes)
        });
    }
    Ok(bodies)
}

/// A massless link must carry no collision and have exactly one child, so that it folds into
/// that child.
fn check_foldable(raw: &RawModel, li: usize, parent_joint: &[Option<usize>]) -> Result<(), Fail> {
    let link = &raw.links[li];
    let children = parent_joint.iter().flatten().filter(|&&j| raw.joints[j].parent == link.name).count();
    if !link.collisions.is_empty() || children != 1 {
        return Err(Fail::File(format!(
            "{}: a massless link of an object must have no collision and exactly one child link (it is folded into it, as Drake's dummy links are); this one has {} collision(s) and {children} child link(s) (a model without `weld` is an object; weld it to make it a robot)",
            link.at,
            link.collisions.len()
        )));
    }
    Ok(())
}

/// Where a link's body hangs: its parent body (`None`: the world), the pose of its joint frame
/// there and its joints.
type Lineage = (Option<String>, Pose<f64>, Vec<JointSpec>);

/// Link `li`'s parent body (the nearest ancestor with mass, `None` for the world), the pose of
/// its joint frame there and its joints, those of the massless links folded into it first.
fn lineage(
    entry: &Entry,
    raw: &RawModel,
    li: usize,
    parent_joint: &[Option<usize>],
    index: &HashMap<&str, usize>,
    massless: &[bool],
) -> Result<Lineage, Fail> {
    let mut joints = Vec::new();
    let mut l = li;
    loop {
        let Some(j) = parent_joint[l] else {
            if l != li {
                return Err(Fail::File(format!(
                    "{}: a massless root link floats; give it a joint to the world (a model without `weld` is an object; weld it to make it a robot)",
                    raw.links[l].at
                )));
            }
            return Ok((None, Pose::identity(), joints));
        };
        let joint = &raw.joints[j];
        pose_finite(&joint.at, "pose", &joint.parent_to_child)?;
        if let Some(js) = object_joint(joint, entry)? {
            joints.insert(0, js);
        }
        if joint.parent == "world" {
            return Ok((None, joint.parent_to_child, joints));
        }
        let p = index[joint.parent.as_str()];
        if !massless[p] {
            return Ok((Some(joint.parent.clone()), joint.parent_to_child, joints));
        }
        if !is_identity(&joint.parent_to_child) {
            return Err(Fail::File(format!(
                "{}: the child link \"{}\" of the massless link \"{}\" must sit at its origin (identity pose) to be folded into it",
                joint.at, joint.child, joint.parent
            )));
        }
        l = p;
    }
}

fn is_identity(p: &Pose<f64>) -> bool {
    p.pos.re() == [0.0; 3]
        && (0..3).all(|i| (0..3).all(|j| p.rot.r[i].get(j) == if i == j { 1.0 } else { 0.0 }))
}

/// An object joint from the file: revolute, continuous or prismatic (`None` for a fixed
/// joint), with its unit axis, its limits (the entry's `limits`, or the file's finite ones), and its spring and
/// damper (the entry's `joint_dynamics` over the file's).
fn object_joint(joint: &RawJoint, entry: &Entry) -> Result<Option<JointSpec>, Fail> {
    let kind = match &joint.kind {
        RawJointKind::Revolute | RawJointKind::Continuous => JointType::Revolute,
        RawJointKind::Prismatic => JointType::Prismatic,
        RawJointKind::Fixed => return Ok(None),
        RawJointKind::Other(t) => {
            return Err(Fail::File(format!(
                "{} type = \"{t}\": not supported in an object (revolute, continuous, prismatic, fixed)",
                joint.at
            )));
        }
    };
    finite(&joint.at, "axis", &joint.axis)?;
    let n = joint.axis.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n < 1e-12 {
        return Err(Fail::File(format!("{} axis = {:?}: must be non-zero", joint.at, joint.axis)));
    }
    let dynamics: Vec<f64> = joint.dynamics.iter().flatten().copied().collect();
    finite(&joint.at, "dynamics", &dynamics)?;
    let [mut stiffness, mut rest, mut damping] = joint.dynamics;
    if let Some(map) = &entry.spec.joint_dynamics
        && let Some(o) = map.get(&joint.name).or_else(|| map.get("*"))
    {
        stiffness = o.stiffness.or(stiffness);
        rest = o.rest.or(rest);
        damping = o.damping.or(damping);
    }
    for (what, v) in [("spring_stiffness", stiffness), ("damping", damping)] {
        if v.is_some_and(|x| x < 0.0) {
            return Err(Fail::File(format!("{} dynamics {what} = {v:?}: must be >= 0", joint.at)));
        }
    }
    // The entry's `limits` first; files write +-1e16 (Drake) or leave limits out for
    // "unlimited".
    let limits = match entry.spec.limits.as_ref().and_then(|m| m.get(&joint.name)) {
        Some(l) => {
            let field = entry.field(&format!("limits.{}", joint.name));
            crate::model::check_finite(&field, l).map_err(Fail::Field)?;
            if l[0] >= l[1] {
                return Err(Fail::Field(crate::model::FieldError::new(
                    field,
                    l,
                    "lower limit must be below upper limit",
                )));
            }
            Some(*l)
        }
        None => joint.limits.filter(|l| l.iter().all(|x| x.abs() < 1e15) && l[0] < l[1]),
    };
    Ok(Some(JointSpec {
        name: joint.name.clone(),
        kind,
        axis: Some(joint.axis.iter().map(|x| x / n).collect()),
        limits,
        kp: None,
        effort: None,
        stiffness: stiffness.filter(|k| *k != 0.0),
        rest: rest.filter(|r| *r != 0.0),
        damping: damping.filter(|d| *d != 0.0),
    }))
}

/// `joint_dynamics` names movable joints of the file (or `"*"`).
fn check_joint_dynamics(entry: &Entry, raw: &RawModel) -> Result<(), Fail> {
    let Some(map) = &entry.spec.joint_dynamics else { return Ok(()) };
    let movable: Vec<&str> =
        raw.joints.iter().filter(|j| j.kind != RawJointKind::Fixed).map(|j| j.name.as_str()).collect();
    for (name, o) in map {
        let field = entry.field(&format!("joint_dynamics.{name}"));
        if name != "*" && !movable.contains(&name.as_str()) {
            return Err(Fail::Field(super::super::FieldError::new(
                field,
                name,
                format!(
                    "the file has no movable joint \"{name}\" (its movable joints: {movable:?}, or \"*\")"
                ),
            )));
        }
        for (what, v) in [("stiffness", o.stiffness), ("damping", o.damping)] {
            if let Some(x) = v {
                super::super::check_nonnegative(&format!("{field}.{what}"), x).map_err(Fail::Field)?;
            }
        }
        if let Some(r) = o.rest {
            super::super::check_finite(&format!("{field}.rest"), &[r]).map_err(Fail::Field)?;
        }
    }
    Ok(())
}
