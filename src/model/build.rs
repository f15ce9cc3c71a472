//! `Model::from_spec`: names, body order, joints and shapes from a task's system description,
//! every field validated. Contact pairs and mass properties have their own files.

use super::kinematics::IDENTITY;
use super::{
    Body, BodySpec, FieldError, Geometry, Joint, JointKind, JointType, Model, ModelSpec, Plane, Role, Shape,
    ShapeSpec, check_finite, check_nonnegative, check_positive, check_vec,
};
use crate::math::{M3, Pose, V3, rot_from_rpy};
use std::collections::HashMap;

struct Ctx {
    plane: Plane,
}

/// `contacts.limit_tolerance` when the task gives none (m or rad): more than an object coordinate
/// moves in one step of the reference tasks.
const DEFAULT_LIMIT_TOLERANCE: f64 = 0.2;

/// An elementary joint as specified, before its fields are checked.
struct ElementarySpec {
    name: String,
    kind: JointKind,
    limits: Option<[f64; 2]>,
    kp: Option<f64>,
    effort: Option<f64>,
    /// Spring stiffness, rest position and damping (objects only).
    elastic: [Option<f64>; 3],
}

impl ElementarySpec {
    /// A joint with nothing but its name and kind (the shorthands' joints).
    fn bare(name: String, kind: JointKind) -> Self {
        ElementarySpec { name, kind, limits: None, kp: None, effort: None, elastic: [None; 3] }
    }
}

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
        ShapeSpec::Sphere { name, radius, origin } => {
            check_positive(&format!("{field}.radius"), *radius)?;
            (name, origin, Pose::identity(), Shape::Sphere { radius: *radius })
        }
        ShapeSpec::Box { name, size, origin, angle, rpy } => {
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
            (name, origin, pose, Shape::Box { half })
        }
        ShapeSpec::Capsule { name, radius, length, origin, angle, rpy } => {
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
            (name, origin, pose, Shape::Capsule { radius: *radius, half_length: length / 2.0 })
        }
    };
    pose.pos = V3::cst(ctx.point(&format!("{field}.origin"), pos)?);
    Ok((name.clone().unwrap_or(default_name), pose, shape))
}

/// Builds and validates a model: the task name, the bodies in coordinate order (their joints,
/// mass properties and shapes), the world's shapes, the contact pairs and the mass matrix;
/// `body(i)` names `spec.bodies[i]` and where it comes from.
pub(super) fn build(spec: &ModelSpec, body: &dyn Fn(usize) -> String) -> Result<Model, FieldError> {
    let sys = &spec.system;
    check_task_name(&sys.name)?;
    let ctx = Ctx { plane: sys.plane };
    if spec.bodies.is_empty() {
        return Err(FieldError::missing("bodies", "a task needs at least one body"));
    }
    let index = body_names(spec)?;
    let parents = body_parents(spec, &index)?;
    let order = body_order(spec, &parents)?;
    let mut position = vec![0; order.len()];
    for (k, &i) in order.iter().enumerate() {
        position[i] = k;
    }
    let mut parts = Parts::default();
    for (k, &i) in order.iter().enumerate() {
        parts.add_body(&ctx, &spec.bodies[i], i, k, parents[i].map(|p| position[p]))?;
    }
    for (s, ss) in spec.world.shapes.iter().enumerate() {
        let (name, local, shape) = shape(&ctx, &format!("world.shapes[{s}]"), format!("world/{s}"), ss)?;
        parts.geometries.push(Geometry { name, body: None, local, shape });
    }
    check_geometry_names(&parts, &index)?;
    let Parts { bodies, joints, geometries, n_q, n_v, .. } = parts;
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
    let chains = joint_chains(&bodies);
    let (pairs, max_distance) = super::pairs::contact_pairs(&spec.contacts, &bodies, &geometries, &chains)?;
    let gravity = match &sys.gravity {
        Some(g) => {
            check_vec("task.gravity", g, sys.plane.dim())?;
            sys.plane.embed(g)
        }
        None => [0.0; 3],
    };
    let support = support_friction(sys.plane, spec.world.support)?;
    let mut model = Model {
        name: sys.name.clone(),
        plane: sys.plane,
        bodies,
        joints,
        geometries,
        pairs,
        max_distance,
        limit_tolerance: match spec.contacts.limit_tolerance {
            Some(t) => {
                check_positive("contacts.limit_tolerance", t)?;
                t
            }
            None => DEFAULT_LIMIT_TOLERANCE,
        },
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
        force_varies: false,
        gravity_varies: false,
        gravity,
        support,
        chains,
        pair_columns: Vec::new(),
    };
    model.pair_columns = super::pairs::pair_columns(&model);
    if model.support.is_some() {
        let points = super::support::support_points(&model);
        if let Some(s) = &mut model.support {
            s.points = points;
        }
    }
    let mass = super::mass::object_mass(&model)?;
    model.mass_matrix = mass.mass_matrix;
    model.gravity_force = mass.gravity_force;
    model.mass_varies = mass.mass_varies;
    model.gravity_varies = mass.gravity_varies;
    model.force_varies = mass.force_varies;
    super::pairs::check_supported(&model, &|k| body(order[k]))?;
    Ok(model)
}

/// `[world] support`: planar tasks only, the friction >= 0 and the gravity > 0 (its points are
/// set once the bodies and geometries are built).
fn support_friction(
    plane: super::Plane,
    spec: Option<super::SupportSpec>,
) -> Result<Option<super::SupportFriction>, FieldError> {
    let Some(s) = spec else { return Ok(None) };
    if plane.dim() == 3 {
        return Err(FieldError::new(
            "world.support",
            "given",
            "support friction is for planar tasks (a table under the plane); a 3D task has its ground as world geometry",
        ));
    }
    if !(s.friction.is_finite() && s.friction >= 0.0) {
        return Err(FieldError::new("world.support.friction", s.friction, "must be finite and >= 0"));
    }
    let gravity = s.gravity.unwrap_or(9.81);
    check_positive("world.support.gravity", gravity)?;
    Ok(Some(super::SupportFriction { mu: s.friction, gravity, points: Vec::new() }))
}

/// `task.name`: an identifier (it names log files).
fn check_task_name(name: &str) -> Result<(), FieldError> {
    super::check_identifier("task.name", name)
}

/// The index of each body by name (names unique, not empty, not `world`).
fn body_names(spec: &ModelSpec) -> Result<HashMap<&str, usize>, FieldError> {
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (i, b) in spec.bodies.iter().enumerate() {
        if b.name == "world" || b.name.is_empty() {
            return Err(FieldError::new(format!("bodies[{i}].name"), &b.name, "reserved or empty name"));
        }
        if index.insert(b.name.as_str(), i).is_some() {
            return Err(FieldError::new(format!("bodies[{i}].name"), &b.name, "duplicate body name"));
        }
    }
    Ok(index)
}

/// Each body's parent (index into `spec.bodies`; `None` for the world).
fn body_parents(spec: &ModelSpec, index: &HashMap<&str, usize>) -> Result<Vec<Option<usize>>, FieldError> {
    let parent_of =
        |i: usize| -> Result<Option<usize>, FieldError> {
            match spec.bodies[i].parent.as_deref() {
                None | Some("world") => Ok(None),
                Some(p) => index.get(p).copied().map(Some).ok_or_else(|| {
                    FieldError::new(format!("bodies[{i}].parent"), p, "no body with this name")
                }),
            }
        };
    (0..spec.bodies.len()).map(parent_of).collect()
}

/// The body order (indices into `spec.bodies`): objects first (coordinate order), parents
/// before children; an error when a parent chain does not end at the world.
fn body_order(spec: &ModelSpec, parents: &[Option<usize>]) -> Result<Vec<usize>, FieldError> {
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
    Ok(order)
}

/// The bodies, joints and geometries built so far, with the coordinate counts.
#[derive(Default)]
struct Parts {
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    geometries: Vec<Geometry>,
    /// Where each coordinate name was given (for the duplicate error).
    joint_names: HashMap<String, String>,
    n_q: usize,
    n_v: usize,
}

impl Parts {
    /// Adds body `b` (`bodies[i]` in the file) as body `k`, child of `parent` (in body order):
    /// its frame, joints, mass properties and shapes, each checked.
    fn add_body(
        &mut self,
        ctx: &Ctx,
        b: &BodySpec,
        i: usize,
        k: usize,
        parent: Option<usize>,
    ) -> Result<(), FieldError> {
        let f = format!("bodies[{i}]");
        check_nonnegative(&format!("{f}.friction"), b.friction)?;
        let origin = ctx.point(&format!("{f}.origin"), &b.origin)?;
        let origin_rot = body_orientation(ctx, &f, b)?;
        let (specs, kinematic) = elementary_joints(ctx, &f, b)?;
        let mut body_joints = Vec::new();
        for (j, spec) in specs.into_iter().enumerate() {
            let jf = if b.joint.is_some() { format!("{f}.joint") } else { format!("{f}.joints[{j}]") };
            body_joints.push(self.joints.len());
            self.add_joint(&jf, b.role, k, spec)?;
        }
        if let Some(order) = kinematic {
            body_joints = order.iter().map(|&o| body_joints[o]).collect();
        }
        let (mass, inertia) = super::mass::body_mass(&f, b, ctx.plane)?;
        let com = match (&b.com, b.role) {
            (Some(c), Role::Robot) => {
                return Err(FieldError::new(
                    format!("{f}.com"),
                    c,
                    "robots are massless in the quasi-dynamic model",
                ));
            }
            _ => ctx.point(&format!("{f}.com"), &b.com)?,
        };
        let mut body_geoms = Vec::new();
        for (s, ss) in b.shapes.iter().enumerate() {
            let default_name = if b.shapes.len() == 1 { b.name.clone() } else { format!("{}/{s}", b.name) };
            let (name, local, shape) = shape(ctx, &format!("{f}.shapes[{s}]"), default_name, ss)?;
            body_geoms.push(self.geometries.len());
            self.geometries.push(Geometry { name, body: Some(k), local, shape });
        }
        self.bodies.push(Body {
            name: b.name.clone(),
            role: b.role,
            parent,
            origin,
            origin_rot,
            joints: body_joints,
            mass,
            com,
            inertia,
            friction: b.friction,
            geometries: body_geoms,
        });
        Ok(())
    }

    /// Adds an elementary joint of body `k` (field `jf`): its name unique, limits (required
    /// for robots) and stiffness (robots only, required there).
    fn add_joint(&mut self, jf: &str, role: Role, k: usize, spec: ElementarySpec) -> Result<(), FieldError> {
        let ElementarySpec { name, kind, limits, kp, effort, elastic } = spec;
        if let Some(prev) = self.joint_names.insert(name.clone(), jf.to_string()) {
            return Err(FieldError::new(
                format!("{jf}.name"),
                &name,
                format!("duplicate coordinate name (also {prev})"),
            ));
        }
        let limits = match (role, limits) {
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
        let kp = match (role, kp) {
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
        match (role, effort) {
            (Role::Robot, Some(e)) => check_positive(&format!("{jf}.effort"), e)?,
            (Role::Object, Some(e)) => {
                return Err(FieldError::new(
                    format!("{jf}.effort"),
                    e,
                    "objects are unactuated; effort limits are for robot joints",
                ));
            }
            (_, None) => {}
        }
        let [stiffness, rest, damping] = elastic_fields(jf, role, kind, elastic)?;
        let (q_index, v_index) = (self.n_q, self.n_v);
        self.joints.push(Joint {
            name,
            kind,
            body: k,
            q_index,
            v_index,
            limits,
            kp,
            effort,
            stiffness,
            rest,
            damping,
        });
        self.n_q += kind.nq();
        self.n_v += kind.nv();
        Ok(())
    }
}

/// A joint's spring stiffness, rest position and damping (`jf.stiffness`, `.rest`, `.damping`):
/// objects' one-coordinate joints only, stiffness and damping >= 0; zero when not given.
fn elastic_fields(
    jf: &str,
    role: Role,
    kind: JointKind,
    elastic: [Option<f64>; 3],
) -> Result<[f64; 3], FieldError> {
    let names = ["stiffness", "rest", "damping"];
    let mut out = [0.0; 3];
    for (i, (value, name)) in elastic.iter().zip(names).enumerate() {
        let Some(x) = *value else { continue };
        let f = format!("{jf}.{name}");
        if role == Role::Robot {
            return Err(FieldError::new(
                f,
                x,
                "robot joints are position-controlled; springs are for object joints",
            ));
        }
        if kind == JointKind::Ball {
            return Err(FieldError::new(f, x, "elastic joints have one coordinate (prismatic or revolute)"));
        }
        if name == "rest" {
            check_finite(&f, &[x])?
        } else {
            check_nonnegative(&f, x)?
        }
        out[i] = x;
    }
    Ok(out)
}

/// The orientation of a body's joint frame: `angle` (planar) or `rpy` (3D), not both.
fn body_orientation(ctx: &Ctx, f: &str, b: &BodySpec) -> Result<[[f64; 3]; 3], FieldError> {
    match (b.angle, &b.rpy) {
        (Some(_), Some(rpy)) => {
            Err(FieldError::new(format!("{f}.rpy"), rpy, "give either `rpy` or `angle`, not both"))
        }
        (Some(_), None) => {
            let r = ctx.rotation(&format!("{f}.angle"), b.angle)?.rot.r;
            Ok([r[0].re(), r[1].re(), r[2].re()])
        }
        (None, _) => ctx.rpy(&format!("{f}.rpy"), &b.rpy),
    }
}

/// A body's elementary joints in coordinate order (from the `joint` shorthand or the `joints`
/// list), and the order in which they act when it differs (a free joint's quaternion comes
/// first in `q` but acts after the translation).
fn elementary_joints(
    ctx: &Ctx,
    f: &str,
    b: &BodySpec,
) -> Result<(Vec<ElementarySpec>, Option<Vec<usize>>), FieldError> {
    if let Some(sh) = &b.joint {
        if !b.joints.is_empty() {
            return Err(FieldError::new(
                format!("{f}.joint"),
                sh,
                "give either `joint` or `joints`, not both",
            ));
        }
        return shorthand_joints(ctx, f, b, sh);
    }
    let mut specs: Vec<ElementarySpec> = Vec::new();
    for (j, js) in b.joints.iter().enumerate() {
        let jf = format!("{f}.joints[{j}]");
        let kind = match (js.kind, &js.axis, ctx.plane.normal()) {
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
                return Err(FieldError::missing(format!("{jf}.axis"), "revolute joints in 3D need an axis"));
            }
        };
        specs.push(ElementarySpec {
            name: js.name.clone(),
            kind,
            limits: js.limits,
            kp: js.kp,
            effort: js.effort,
            elastic: [js.stiffness, js.rest, js.damping],
        });
    }
    Ok((specs, None))
}

/// The joints of the shorthand `sh`: `planar` (x, y, theta in a planar task) or `free` (a
/// quaternion and a position, for 3D objects).
fn shorthand_joints(
    ctx: &Ctx,
    f: &str,
    b: &BodySpec,
    sh: &str,
) -> Result<(Vec<ElementarySpec>, Option<Vec<usize>>), FieldError> {
    let axis_names = ctx.plane.axis_names();
    let err = |reason: &str| Err(FieldError::new(format!("{f}.joint"), sh, reason));
    match (sh, ctx.plane.axes(), ctx.plane.normal()) {
        ("planar", Some((e1, e2)), Some(n)) => Ok((
            vec![
                ElementarySpec::bare(
                    format!("{}_{}", b.name, axis_names[0]),
                    JointKind::Prismatic { axis: e1 },
                ),
                ElementarySpec::bare(
                    format!("{}_{}", b.name, axis_names[1]),
                    JointKind::Prismatic { axis: e2 },
                ),
                ElementarySpec::bare(format!("{}_theta", b.name), JointKind::Revolute { axis: n }),
            ],
            None,
        )),
        ("free", None, _) => {
            if b.role != Role::Object {
                return err("free joints are for objects (robots are position-controlled joint by joint)");
            }
            let mut specs = vec![ElementarySpec::bare(format!("{}_q", b.name), JointKind::Ball)];
            for (k, a) in ["x", "y", "z"].iter().enumerate() {
                let mut axis = [0.0; 3];
                axis[k] = 1.0;
                specs.push(ElementarySpec::bare(format!("{}_{a}", b.name), JointKind::Prismatic { axis }));
            }
            Ok((specs, Some(vec![1, 2, 3, 0])))
        }
        ("free", Some(_), _) => {
            err("`free` needs a 3D task (task.plane = \"3d\"); planar tasks use `planar`")
        }
        ("planar", None, _) => err("`planar` needs a planar task (task.plane = xy, yz or xz)"),
        _ => err("unknown joint shorthand (expected `planar` or `free`)"),
    }
}

/// Geometry names: unique, not `world`, and equal to a body's name only for that body's own.
fn check_geometry_names(parts: &Parts, index: &HashMap<&str, usize>) -> Result<(), FieldError> {
    let mut seen = HashMap::new();
    for g in &parts.geometries {
        let own = |b: usize| parts.bodies[b].name == g.name;
        let clashes_with_body = index.contains_key(g.name.as_str()) && !g.body.is_some_and(own);
        if seen.insert(g.name.clone(), ()).is_some() || clashes_with_body || g.name == "world" {
            return Err(FieldError::new(
                "shapes.name",
                &g.name,
                "geometry names must be unique and may equal only their own body's name",
            ));
        }
    }
    Ok(())
}

/// For each body, the joints that move it: its own, then its ancestors'.
fn joint_chains(bodies: &[Body]) -> Vec<Vec<usize>> {
    let mut chains: Vec<Vec<usize>> = Vec::new();
    for b in bodies {
        let mut c: Vec<usize> = b.joints.clone();
        if let Some(p) = b.parent {
            c.extend(chains[p].iter().copied());
        }
        chains.push(c);
    }
    chains
}
