//! `Model::from_spec`: names, body order, joints and shapes from a task's system description,
//! every field validated. Contact pairs and mass properties have their own files.

use super::kinematics::IDENTITY;
use super::{
    Body, FieldError, Geometry, Joint, JointKind, JointType, Model, ModelSpec, Plane, Role, Shape, ShapeSpec,
    check_finite, check_nonnegative, check_positive, check_vec,
};
use crate::math::{M3, Pose, V3, rot_from_rpy};
use std::collections::HashMap;

struct Ctx {
    plane: Plane,
}

/// An elementary joint as written: name, kind, limits, stiffness.
type ElementarySpec = (String, JointKind, Option<[f64; 2]>, Option<f64>);

impl Ctx {
    fn point(&self, field: &str, v: &Option<Vec<f64>>) -> Result<[f64; 3], FieldError> {
        match v {
            None => Ok([0.0; 3]),
            Some(v) => {
                check_vec(field, v, self.plane.dim())?;
                Ok(self.plane.embed(v))
            }
        }
    }
    fn direction(&self, field: &str, v: &[f64]) -> Result<[f64; 3], FieldError> {
        check_vec(field, v, self.plane.dim())?;
        let a = self.plane.embed(v);
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if n < 1e-12 {
            return Err(FieldError::new(field, v, "axis must be non-zero"));
        }
        Ok([a[0] / n, a[1] / n, a[2] / n])
    }
    /// A 3D orientation from roll, pitch, yaw (rad); `None` is the identity.
    fn rpy(&self, field: &str, rpy: &Option<Vec<f64>>) -> Result<[[f64; 3]; 3], FieldError> {
        match rpy {
            None => Ok(IDENTITY),
            Some(v) if self.plane.axes().is_none() => {
                check_vec(field, v, 3)?;
                Ok(rot_from_rpy([v[0], v[1], v[2]]))
            }
            Some(v) => Err(FieldError::new(field, v, "`rpy` is for 3D tasks only (planar tasks: `angle`)")),
        }
    }
    fn rotation(&self, field: &str, angle: Option<f64>) -> Result<Pose<f64>, FieldError> {
        let mut p = Pose::identity();
        if let Some(a) = angle {
            check_finite(field, &[a])?;
            match self.plane.normal() {
                Some(n) => p.rot = M3::rotation(n, a),
                None => {
                    return Err(FieldError::new(field, a, "`angle` is for planar tasks only"));
                }
            }
        }
        Ok(p)
    }
}

fn shape(
    ctx: &Ctx,
    field: &str,
    default_name: String,
    s: &ShapeSpec,
) -> Result<(String, Pose<f64>, Shape), FieldError> {
    let (name, pos, mut pose, shape) = match s {
        ShapeSpec::Sphere { name, radius, position } => {
            check_positive(&format!("{field}.radius"), *radius)?;
            (name, position, Pose::identity(), Shape::Sphere { radius: *radius })
        }
        ShapeSpec::Box { name, size, position, angle, rpy } => {
            let f = format!("{field}.size");
            check_vec(&f, size, ctx.plane.dim())?;
            for &x in size {
                check_positive(&f, x)?;
            }
            let mut half = [f64::INFINITY; 3];
            match ctx.plane.axes() {
                Some((a, b)) => {
                    // Body axes: box local frame is the body frame; the in-plane axes map
                    // to the 3D axes e1, e2 (each a unit coordinate axis).
                    let ia = a.iter().position(|&x| x != 0.0).unwrap_or(0);
                    let ib = b.iter().position(|&x| x != 0.0).unwrap_or(1);
                    half[ia] = size[0] / 2.0;
                    half[ib] = size[1] / 2.0;
                }
                None => {
                    for k in 0..3 {
                        half[k] = size[k] / 2.0;
                    }
                }
            }
            let mut pose = ctx.rotation(&format!("{field}.angle"), *angle)?;
            pose.rot = pose.rot.mul_m(&M3::cst(ctx.rpy(&format!("{field}.rpy"), rpy)?));
            (name, position, pose, Shape::Box { half })
        }
        ShapeSpec::Capsule { name, radius, length, position, angle, rpy } => {
            check_positive(&format!("{field}.radius"), *radius)?;
            check_positive(&format!("{field}.length"), *length)?;
            let mut pose = ctx.rotation(&format!("{field}.angle"), *angle)?;
            pose.rot = pose.rot.mul_m(&M3::cst(ctx.rpy(&format!("{field}.rpy"), rpy)?));
            // The capsule's segment runs along the frame's first axis; in a plane that is
            // the plane's first axis, so rotate the frame so local x maps onto e1.
            if let Some((a, b)) = ctx.plane.axes() {
                let n = ctx.plane.normal().unwrap_or([0.0, 0.0, 1.0]);
                let base = M3::cst([[a[0], b[0], n[0]], [a[1], b[1], n[1]], [a[2], b[2], n[2]]]);
                pose.rot = pose.rot.mul_m(&base);
            }
            (name, position, pose, Shape::Capsule { radius: *radius, half_length: length / 2.0 })
        }
    };
    pose.pos = V3::cst(ctx.point(&format!("{field}.position"), pos)?);
    Ok((name.clone().unwrap_or(default_name), pose, shape))
}

pub(super) fn build(spec: &ModelSpec) -> Result<Model, FieldError> {
    let sys = &spec.system;
    if sys.name.is_empty() || !sys.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(FieldError::new(
            "task.name",
            &sys.name,
            "must be non-empty ASCII letters, digits, `_` or `-`",
        ));
    }
    let ctx = Ctx { plane: sys.plane };
    if spec.bodies.is_empty() {
        return Err(FieldError::missing("bodies", "a task needs at least one body"));
    }
    // Names and parents.
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (i, b) in spec.bodies.iter().enumerate() {
        if b.name == "world" || b.name.is_empty() {
            return Err(FieldError::new(format!("bodies[{i}].name"), &b.name, "reserved or empty name"));
        }
        if index.insert(b.name.as_str(), i).is_some() {
            return Err(FieldError::new(format!("bodies[{i}].name"), &b.name, "duplicate body name"));
        }
    }
    // Topological order: objects first (coordinate order), parents before children.
    let parent_of =
        |i: usize| -> Result<Option<usize>, FieldError> {
            match spec.bodies[i].parent.as_deref() {
                None | Some("world") => Ok(None),
                Some(p) => index.get(p).copied().map(Some).ok_or_else(|| {
                    FieldError::new(format!("bodies[{i}].parent"), p, "no body with this name")
                }),
            }
        };
    let mut parents = Vec::new();
    for i in 0..spec.bodies.len() {
        parents.push(parent_of(i)?);
    }
    let mut order: Vec<usize> = Vec::new();
    let mut placed = vec![false; spec.bodies.len()];
    for role in [Role::Object, Role::Robot] {
        loop {
            let mut progress = false;
            for i in 0..spec.bodies.len() {
                if placed[i] || spec.bodies[i].role != role {
                    continue;
                }
                if parents[i].is_none_or(|p| placed[p]) {
                    placed[i] = true;
                    order.push(i);
                    progress = true;
                }
            }
            if !progress {
                break;
            }
        }
    }
    if let Some(i) = (0..spec.bodies.len()).find(|&i| !placed[i]) {
        return Err(FieldError::new(
            format!("bodies[{i}].parent"),
            spec.bodies[i].parent.clone().unwrap_or_default(),
            "parent chain must end at the world without cycles, and robot links cannot carry objects",
        ));
    }
    let new_index: HashMap<usize, usize> = order.iter().enumerate().map(|(k, &i)| (i, k)).collect();

    let mut bodies = Vec::new();
    let mut joints: Vec<Joint> = Vec::new();
    let mut geometries = Vec::new();
    let mut joint_names: HashMap<String, String> = HashMap::new();
    let axis_names = sys.plane.axis_names();
    let (mut n_q, mut n_v) = (0usize, 0usize);
    for (k, &i) in order.iter().enumerate() {
        let b = &spec.bodies[i];
        let f = format!("bodies[{i}]");
        check_nonnegative(&format!("{f}.friction"), b.friction)?;
        let origin = ctx.point(&format!("{f}.origin"), &b.origin)?;
        let origin_rot = match (b.angle, &b.rpy) {
            (Some(_), Some(rpy)) => {
                return Err(FieldError::new(
                    format!("{f}.rpy"),
                    rpy,
                    "give either `rpy` or `angle`, not both",
                ));
            }
            (Some(_), None) => {
                let r = ctx.rotation(&format!("{f}.angle"), b.angle)?.rot.r;
                [r[0].re(), r[1].re(), r[2].re()]
            }
            (None, _) => ctx.rpy(&format!("{f}.rpy"), &b.rpy)?,
        };
        // Joints, in coordinate order; `kinematic` lists them in the order they act (a free
        // joint's quaternion comes first in `q` but acts after the translation).
        let mut specs: Vec<ElementarySpec> = Vec::new();
        let mut kinematic: Option<Vec<usize>> = None;
        if let Some(sh) = &b.joint {
            if !b.joints.is_empty() {
                return Err(FieldError::new(
                    format!("{f}.joint"),
                    sh,
                    "give either `joint` or `joints`, not both",
                ));
            }
            match (sh.as_str(), sys.plane.axes(), sys.plane.normal()) {
                ("planar", Some((e1, e2)), Some(n)) => {
                    specs.push((
                        format!("{}_{}", b.name, axis_names[0]),
                        JointKind::Prismatic { axis: e1 },
                        None,
                        None,
                    ));
                    specs.push((
                        format!("{}_{}", b.name, axis_names[1]),
                        JointKind::Prismatic { axis: e2 },
                        None,
                        None,
                    ));
                    specs.push((format!("{}_theta", b.name), JointKind::Revolute { axis: n }, None, None));
                }
                ("free", None, _) => {
                    if b.role != Role::Object {
                        return Err(FieldError::new(
                            format!("{f}.joint"),
                            sh,
                            "free joints are for objects (robots are position-controlled joint by joint)",
                        ));
                    }
                    specs.push((format!("{}_q", b.name), JointKind::Ball, None, None));
                    for (k, a) in ["x", "y", "z"].iter().enumerate() {
                        let mut axis = [0.0; 3];
                        axis[k] = 1.0;
                        specs.push((format!("{}_{a}", b.name), JointKind::Prismatic { axis }, None, None));
                    }
                    kinematic = Some(vec![1, 2, 3, 0]);
                }
                ("free", Some(_), _) => {
                    return Err(FieldError::new(
                        format!("{f}.joint"),
                        sh,
                        "`free` needs a 3D task (task.plane = \"3d\"); planar tasks use `planar`",
                    ));
                }
                ("planar", None, _) => {
                    return Err(FieldError::new(
                        format!("{f}.joint"),
                        sh,
                        "`planar` needs a planar task (task.plane = xy, yz or xz)",
                    ));
                }
                _ => {
                    return Err(FieldError::new(
                        format!("{f}.joint"),
                        sh,
                        "unknown joint shorthand (expected `planar` or `free`)",
                    ));
                }
            }
        }
        for (j, js) in b.joints.iter().enumerate() {
            let jf = format!("{f}.joints[{j}]");
            let kind = match (js.kind, &js.axis, sys.plane.normal()) {
                (JointType::Prismatic, Some(a), _) => {
                    JointKind::Prismatic { axis: ctx.direction(&format!("{jf}.axis"), a)? }
                }
                (JointType::Prismatic, None, _) => {
                    return Err(FieldError::missing(format!("{jf}.axis"), "prismatic joints need an axis"));
                }
                (JointType::Revolute, None, Some(n)) => JointKind::Revolute { axis: n },
                (JointType::Revolute, Some(a), Some(_)) => {
                    return Err(FieldError::new(
                        format!("{jf}.axis"),
                        a,
                        "planar revolute joints turn about the plane normal; leave `axis` out",
                    ));
                }
                (JointType::Revolute, Some(a), None) => {
                    JointKind::Revolute { axis: ctx.direction(&format!("{jf}.axis"), a)? }
                }
                (JointType::Revolute, None, None) => {
                    return Err(FieldError::missing(
                        format!("{jf}.axis"),
                        "revolute joints in 3D need an axis",
                    ));
                }
            };
            specs.push((js.name.clone(), kind, js.limits, js.kp));
        }
        if b.role == Role::Robot && specs.is_empty() && b.parent.is_none() {
            // A robot body without joints fixed to the world is allowed (static geometry),
            // but pointless; accept it.
        }
        let mut body_joints = Vec::new();
        for (j, (name, kind, limits, kp)) in specs.into_iter().enumerate() {
            let jf = if b.joint.is_some() { format!("{f}.joint") } else { format!("{f}.joints[{j}]") };
            if let Some(prev) = joint_names.insert(name.clone(), jf.clone()) {
                return Err(FieldError::new(
                    format!("{jf}.name"),
                    &name,
                    format!("duplicate coordinate name (also {prev})"),
                ));
            }
            let limits = match (b.role, limits) {
                (_, Some(l)) => {
                    check_finite(&format!("{jf}.limits"), &l)?;
                    if l[0] >= l[1] {
                        return Err(FieldError::new(
                            format!("{jf}.limits"),
                            l,
                            "lower limit must be below upper limit",
                        ));
                    }
                    l
                }
                (Role::Robot, None) => {
                    return Err(FieldError::missing(format!("{jf}.limits"), "robot joints need limits"));
                }
                (Role::Object, None) => [f64::NEG_INFINITY, f64::INFINITY],
            };
            let kp = match (b.role, kp) {
                (Role::Robot, Some(kp)) => {
                    check_positive(&format!("{jf}.kp"), kp)?;
                    kp
                }
                (Role::Robot, None) => {
                    return Err(FieldError::missing(format!("{jf}.kp"), "robot joints need a stiffness kp"));
                }
                (Role::Object, Some(kp)) => {
                    return Err(FieldError::new(
                        format!("{jf}.kp"),
                        kp,
                        "objects are unactuated; kp is for robot joints",
                    ));
                }
                (Role::Object, None) => 0.0,
            };
            body_joints.push(joints.len());
            joints.push(Joint { name, kind, body: k, q_index: n_q, v_index: n_v, limits, kp });
            n_q += kind.nq();
            n_v += kind.nv();
        }
        if let Some(order) = kinematic {
            body_joints = order.iter().map(|&o| body_joints[o]).collect();
        }
        let kinds: Vec<JointKind> = body_joints.iter().map(|&j| joints[j].kind).collect();
        let (mass, inertia) = super::mass::body_mass(&f, b, sys.plane, parents[i].is_some(), &kinds)?;
        let mut body_geoms = Vec::new();
        for (s, ss) in b.shapes.iter().enumerate() {
            let default_name = if b.shapes.len() == 1 { b.name.clone() } else { format!("{}/{s}", b.name) };
            let (name, local, shape) = shape(&ctx, &format!("{f}.shapes[{s}]"), default_name, ss)?;
            body_geoms.push(geometries.len());
            geometries.push(Geometry { name, body: Some(k), local, shape });
        }
        bodies.push(Body {
            name: b.name.clone(),
            role: b.role,
            parent: parents[i].map(|p| new_index[&p]),
            origin,
            origin_rot,
            joints: body_joints,
            mass,
            inertia,
            friction: b.friction,
            geometries: body_geoms,
        });
    }
    for (s, ss) in spec.world.shapes.iter().enumerate() {
        let (name, local, shape) = shape(&ctx, &format!("world.shapes[{s}]"), format!("world/{s}"), ss)?;
        geometries.push(Geometry { name, body: None, local, shape });
    }
    {
        let mut seen = HashMap::new();
        for g in &geometries {
            let own = |b: usize| bodies[b].name == g.name;
            let clashes_with_body = index.contains_key(g.name.as_str()) && !g.body.is_some_and(own);
            if seen.insert(g.name.clone(), ()).is_some() || clashes_with_body || g.name == "world" {
                return Err(FieldError::new(
                    "shapes.name",
                    &g.name,
                    "geometry names must be unique and may equal only their own body's name",
                ));
            }
        }
    }
    let objects = || joints.iter().filter(|j| bodies[j.body].role == Role::Object);
    let n_u_obj = objects().map(|j| j.kind.nq()).sum::<usize>();
    let n_v_obj = objects().map(|j| j.kind.nv()).sum::<usize>();
    let n_a = n_q - n_u_obj;
    if n_a == 0 {
        return Err(FieldError::missing("bodies", "a task needs at least one robot joint"));
    }
    let kp = joints[joints.len() - n_a..].iter().map(|j| j.kp).collect();
    if let Some(s) = sys.unactuated_mass_scale {
        check_positive("task.unactuated_mass_scale", s)?;
    }
    let mut chains: Vec<Vec<usize>> = Vec::new();
    for b in &bodies {
        let mut c: Vec<usize> = b.joints.clone();
        if let Some(p) = b.parent {
            c.extend(chains[p].iter().copied());
        }
        chains.push(c);
    }
    let (pairs, max_distance) = super::pairs::contact_pairs(&spec.contacts, &bodies, &geometries, &chains)?;
    let gravity = match &sys.gravity {
        Some(g) => {
            check_vec("task.gravity", g, sys.plane.dim())?;
            sys.plane.embed(g)
        }
        None => [0.0; 3],
    };
    let mut model = Model {
        name: sys.name.clone(),
        plane: sys.plane,
        bodies,
        joints,
        geometries,
        pairs,
        max_distance,
        n_q,
        n_v,
        n_u_obj,
        n_v_obj,
        n_a,
        kp,
        unactuated_mass_scale: sys.unactuated_mass_scale,
        mass_matrix: Vec::new(),
        gravity_force: Vec::new(),
        mass_varies: false,
        chains,
        pair_columns: Vec::new(),
    };
    model.pair_columns = super::pairs::pair_columns(&model);
    (model.mass_matrix, model.gravity_force, model.mass_varies) = super::mass::object_mass(&model, gravity)?;
    super::pairs::check_supported(&model)?;
    Ok(model)
}
