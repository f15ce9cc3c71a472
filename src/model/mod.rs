//! The system model: bodies, joints, shapes and the contact pairs between them.
//!
//! A [`Model`] is built from a task file's system description ([`ModelSpec`]) by
//! [`Model::from_spec`], which validates every field. Coordinates are ordered objects first
//! (`q_u`, in the order the bodies are listed), then robots (`q_a`).

mod body;
mod error;
mod joint;
mod kinematics;
mod plane;
mod shape;
mod spec;

pub use body::{Body, Role};
pub use error::{FieldError, check_finite, check_nonnegative, check_positive, check_vec};
pub use joint::{Joint, JointKind};
pub use kinematics::Frames;
pub use plane::Plane;
pub use shape::{Geometry, Shape};
pub use spec::{
    BodySpec, ContactsSpec, InertiaSpec, JointSpec, JointType, ModelSpec, ShapeSpec, SystemSpec, WorldSpec,
};

use crate::math::{M3, Pose, V3};

/// A pair of geometries that may touch.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactPair {
    /// Geometry A (the normal points from B to A; forces are reported on A).
    pub a: usize,
    /// Geometry B.
    pub b: usize,
    /// Combined friction coefficient (harmonic mean of the two bodies').
    pub mu: f64,
}

/// A validated system.
#[derive(Clone, Debug)]
pub struct Model {
    /// Task name.
    pub name: String,
    /// Plane of motion, or 3D.
    pub plane: Plane,
    /// Bodies, parents before children.
    pub bodies: Vec<Body>,
    /// Elementary joints, in coordinate order (objects first).
    pub joints: Vec<Joint>,
    /// Collision geometries.
    pub geometries: Vec<Geometry>,
    /// Contact pairs considered by the dynamics.
    pub pairs: Vec<ContactPair>,
    /// Contact detection distance (m); `inf` when unlimited.
    pub max_distance: f64,
    /// Number of position coordinates.
    pub n_q: usize,
    /// Number of velocity coordinates.
    pub n_v: usize,
    /// Number of object (unactuated) coordinates; they come first.
    pub n_u_obj: usize,
    /// Number of robot (actuated) coordinates = length of the command `u`.
    pub n_a: usize,
    /// Robot stiffness, one per robot coordinate (`K_a` diagonal).
    pub kp: Vec<f64>,
    /// Object mass matrix `M_u` (n_u_obj x n_u_obj, row-major).
    pub mass_matrix: Vec<f64>,
    /// Generalized gravity force on the object coordinates (`tau_u_ext`).
    pub gravity_force: Vec<f64>,
    /// For each body, the joints that move it (its own and its ancestors').
    pub chains: Vec<Vec<usize>>,
    /// For each pair, the velocity coordinates its contact Jacobian can involve (sorted).
    pub pair_columns: Vec<Vec<usize>>,
}

impl Model {
    /// Builds and validates a model. Whether the geometry layer has a signed-distance routine
    /// for every pair is checked by the task loader ([`crate::task`]), which sits above both.
    pub fn from_spec(spec: &ModelSpec) -> Result<Model, FieldError> {
        build::build(spec)
    }

    /// Index of the body with this name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Names of the coordinates, in `q` order.
    pub fn coordinate_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Joint limits of the robot coordinates (in `q_a` order).
    pub fn robot_limits(&self) -> Vec<[f64; 2]> {
        self.joints[self.n_u_obj..].iter().map(|j| j.limits).collect()
    }

    /// Integrates `q+ = q (+) h v` (for every joint kind present, `q + h v`).
    pub fn integrate(&self, q: &[f64], v: &[f64], h: f64, out: &mut [f64]) {
        for j in &self.joints {
            out[j.q_index] = q[j.q_index] + h * v[j.v_index];
        }
    }

    /// Body name of a geometry (`world` for world-fixed ones).
    pub fn geometry_body_name(&self, g: usize) -> &str {
        match self.geometries[g].body {
            Some(b) => &self.bodies[b].name,
            None => "world",
        }
    }
}

mod build {
    use super::*;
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
            ShapeSpec::Box { name, size, position, angle } => {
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
                (name, position, ctx.rotation(&format!("{field}.angle"), *angle)?, Shape::Box { half })
            }
            ShapeSpec::Capsule { name, radius, length, position, angle } => {
                check_positive(&format!("{field}.radius"), *radius)?;
                check_positive(&format!("{field}.length"), *length)?;
                let mut pose = ctx.rotation(&format!("{field}.angle"), *angle)?;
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
        if sys.name.is_empty() || !sys.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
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
        let parent_of = |i: usize| -> Result<Option<usize>, FieldError> {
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
        for (k, &i) in order.iter().enumerate() {
            let b = &spec.bodies[i];
            let f = format!("bodies[{i}]");
            check_nonnegative(&format!("{f}.friction"), b.friction)?;
            let origin = ctx.point(&format!("{f}.origin"), &b.origin)?;
            // Joints.
            let mut specs: Vec<ElementarySpec> = Vec::new();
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
                        specs.push((
                            format!("{}_theta", b.name),
                            JointKind::Revolute { axis: n },
                            None,
                            None,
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
                            "unknown joint shorthand (expected `planar`)",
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
                        return Err(FieldError::missing(
                            format!("{jf}.axis"),
                            "prismatic joints need an axis",
                        ));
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
                        return Err(FieldError::missing(
                            format!("{jf}.kp"),
                            "robot joints need a stiffness kp",
                        ));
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
                let n = joints.len();
                joints.push(Joint { name, kind, body: k, q_index: n, v_index: n, limits, kp });
            }
            // Mass properties.
            let (mass, inertia) = match b.role {
                Role::Object => {
                    let m = b.mass.ok_or_else(|| {
                        FieldError::missing(format!("{f}.mass"), "objects need a mass (kg)")
                    })?;
                    check_positive(&format!("{f}.mass"), m)?;
                    let inf = format!("{f}.inertia");
                    let inertia = match (&b.inertia, sys.plane.normal()) {
                        (None, _) => {
                            return Err(FieldError::missing(inf, "objects need an inertia (kg m^2)"));
                        }
                        (Some(InertiaSpec::Scalar(i)), Some(n)) => {
                            check_positive(&inf, *i)?;
                            let mut m3 = [[0.0; 3]; 3];
                            for r in 0..3 {
                                for c in 0..3 {
                                    m3[r][c] = i * n[r] * n[c];
                                }
                            }
                            m3
                        }
                        (Some(InertiaSpec::Principal(v)), None) => {
                            check_vec(&inf, v, 3)?;
                            for &x in v {
                                check_positive(&inf, x)?;
                            }
                            [[v[0], 0.0, 0.0], [0.0, v[1], 0.0], [0.0, 0.0, v[2]]]
                        }
                        (Some(other), _) => {
                            return Err(FieldError::new(
                                inf,
                                other,
                                "planar tasks take one number, 3D tasks three principal moments",
                            ));
                        }
                    };
                    if parents[i].is_some() {
                        return Err(FieldError::new(
                            format!("{f}.parent"),
                            &b.parent,
                            "objects must be attached to the world",
                        ));
                    }
                    // Constant mass matrix: prismatic joints followed by at most one revolute.
                    let kinds: Vec<_> = body_joints.iter().map(|&j| joints[j].kind).collect();
                    let first_rev = kinds
                        .iter()
                        .position(|k| matches!(k, JointKind::Revolute { .. }))
                        .unwrap_or(kinds.len());
                    if kinds.len() > first_rev + 1 {
                        return Err(FieldError::new(
                            format!("{f}.joints"),
                            kinds.len(),
                            "object joints: prismatic joints, then at most one revolute joint last",
                        ));
                    }
                    (m, inertia)
                }
                Role::Robot => {
                    if let Some(m) = b.mass {
                        return Err(FieldError::new(
                            format!("{f}.mass"),
                            m,
                            "robots are position-controlled and massless in the quasi-dynamic model",
                        ));
                    }
                    if b.inertia.is_some() {
                        return Err(FieldError::new(
                            format!("{f}.inertia"),
                            "given",
                            "robots are position-controlled and massless in the quasi-dynamic model",
                        ));
                    }
                    (0.0, [[0.0; 3]; 3])
                }
            };
            let mut body_geoms = Vec::new();
            for (s, ss) in b.shapes.iter().enumerate() {
                let default_name =
                    if b.shapes.len() == 1 { b.name.clone() } else { format!("{}/{s}", b.name) };
                let (name, local, shape) = shape(&ctx, &format!("{f}.shapes[{s}]"), default_name, ss)?;
                body_geoms.push(geometries.len());
                geometries.push(Geometry { name, body: Some(k), local, shape });
            }
            bodies.push(Body {
                name: b.name.clone(),
                role: b.role,
                parent: parents[i].map(|p| new_index[&p]),
                origin,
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
        let n_q = joints.len();
        let n_u_obj = joints.iter().filter(|j| bodies[j.body].role == Role::Object).count();
        let n_a = n_q - n_u_obj;
        if n_a == 0 {
            return Err(FieldError::missing("bodies", "a task needs at least one robot joint"));
        }
        let kp = joints[n_u_obj..].iter().map(|j| j.kp).collect();
        let mut chains = Vec::new();
        for (k, b) in bodies.iter().enumerate() {
            let mut c: Vec<usize> = b.joints.clone();
            if let Some(p) = b.parent {
                let pc: &Vec<usize> = &chains[p];
                c.extend(pc.iter().copied());
            }
            let _ = k;
            chains.push(c);
        }

        // Contact pairs.
        let cs = &spec.contacts;
        let max_distance = match cs.max_distance {
            Some(d) => {
                check_positive("contacts.max_distance", d)?;
                d
            }
            None => f64::INFINITY,
        };
        let name_known =
            |n: &str| n == "world" || index.contains_key(n) || geometries.iter().any(|g| g.name == n);
        for (list, key) in [(&cs.exclude, "exclude"), (&cs.include, "include")] {
            for (e, pair) in list.iter().enumerate() {
                for n in pair {
                    if !name_known(n) {
                        return Err(FieldError::new(
                            format!("contacts.{key}[{e}]"),
                            n,
                            "no body or geometry with this name",
                        ));
                    }
                }
            }
        }
        let mu_of = |g: &Geometry| g.body.map(|b| bodies[b].friction);
        let mut pairs = Vec::new();
        for a in 0..geometries.len() {
            for b in a + 1..geometries.len() {
                let (ga, gb) = (&geometries[a], &geometries[b]);
                if ga.body == gb.body {
                    continue;
                }
                // Two geometries that cannot move (world-fixed, or on bodies without joints) never
                // constrain anything.
                let fixed = |g: &Geometry| g.body.is_none_or(|b| chains[b].is_empty());
                if fixed(ga) && fixed(gb) {
                    continue;
                }
                let role = |g: &Geometry| g.body.map(|b| bodies[b].role);
                let (ra, rb) = (role(ga), role(gb));
                let names_a = [model_body_name(&bodies, ga), ga.name.clone()];
                let names_b = [model_body_name(&bodies, gb), gb.name.clone()];
                let listed = |list: &Vec<[String; 2]>| {
                    list.iter().any(|[x, y]| {
                        (names_a.contains(x) && names_b.contains(y))
                            || (names_a.contains(y) && names_b.contains(x))
                    })
                };
                let has_object = ra == Some(Role::Object) || rb == Some(Role::Object);
                if !has_object && !listed(&cs.include) {
                    if !cs.robot_robot {
                        continue;
                    }
                    let parent = |g: &Geometry| g.body.and_then(|b| bodies[b].parent);
                    let adjacent = (ga.body.is_some() && parent(ga) == gb.body)
                        || (gb.body.is_some() && parent(gb) == ga.body);
                    if adjacent {
                        continue;
                    }
                }
                if listed(&cs.exclude) {
                    continue;
                }
                // Geometry A is the object side when there is one (forces reported on it).
                let (ia, ib) =
                    if rb == Some(Role::Object) && ra != Some(Role::Object) { (b, a) } else { (a, b) };
                let mu = match (mu_of(&geometries[ia]), mu_of(&geometries[ib])) {
                    (Some(x), Some(y)) => harmonic(x, y),
                    (Some(x), None) | (None, Some(x)) => x,
                    (None, None) => 0.0,
                };
                pairs.push(ContactPair { a: ia, b: ib, mu });
            }
        }
        if pairs.is_empty() {
            return Err(FieldError::missing("contacts", "the task has no contact pairs"));
        }

        // Object mass matrix and gravity force (constant for the allowed object joints).
        let mut model = Model {
            name: sys.name.clone(),
            plane: sys.plane,
            bodies,
            joints,
            geometries,
            pairs,
            max_distance,
            n_q,
            n_v: n_q,
            n_u_obj,
            n_a,
            kp,
            mass_matrix: vec![0.0; n_u_obj * n_u_obj],
            gravity_force: vec![0.0; n_u_obj],
            chains,
            pair_columns: Vec::new(),
        };
        model.pair_columns = model
            .pairs
            .iter()
            .map(|p| {
                let mut c: Vec<usize> = [p.a, p.b]
                    .iter()
                    .filter_map(|&g| model.geometries[g].body)
                    .flat_map(|b| model.chains[b].iter().map(|&j| model.joints[j].v_index))
                    .collect();
                c.sort_unstable();
                c.dedup();
                c
            })
            .collect();
        let gravity = match &sys.gravity {
            Some(g) => {
                check_vec("task.gravity", g, sys.plane.dim())?;
                sys.plane.embed(g)
            }
            None => [0.0; 3],
        };
        let q0 = vec![0.0; n_q];
        let mut frames = Frames::default();
        model.frames_into(&q0, &mut frames);
        let mut mm = vec![0.0; n_u_obj * n_u_obj];
        let mut gf = vec![0.0; n_u_obj];
        for (k, b) in model.bodies.iter().enumerate() {
            if b.role != Role::Object {
                continue;
            }
            let mut jv = vec![V3::<f64>::zero(); model.n_v];
            let origin = frames.body[k].pos;
            model.add_point_jacobian(&frames, Some(k), &origin, 1.0, &mut jv);
            let mut jw = vec![V3::<f64>::zero(); model.n_v];
            for &j in &model.chains[k] {
                if let JointKind::Revolute { .. } = model.joints[j].kind {
                    jw[model.joints[j].v_index] = frames.joint_axis[j];
                }
            }
            let iw = |w: &V3<f64>| -> V3<f64> {
                let r = &frames.body[k].rot;
                let wl = r.tr_mul_v(w);
                let il = V3::new(
                    b.inertia[0][0] * wl.x + b.inertia[0][1] * wl.y + b.inertia[0][2] * wl.z,
                    b.inertia[1][0] * wl.x + b.inertia[1][1] * wl.y + b.inertia[1][2] * wl.z,
                    b.inertia[2][0] * wl.x + b.inertia[2][1] * wl.y + b.inertia[2][2] * wl.z,
                );
                r.mul_v(&il)
            };
            for r in 0..n_u_obj {
                gf[r] += b.mass * jv[r].dot(&V3::cst(gravity));
                for c in 0..n_u_obj {
                    mm[r * n_u_obj + c] += b.mass * jv[r].dot(&jv[c]) + jw[r].dot(&iw(&jw[c]));
                }
            }
        }
        let mut chol = mm.clone();
        if !crate::math::cholesky_in_place(&mut chol, n_u_obj) {
            return Err(FieldError::new(
                "bodies",
                format!("mass matrix {mm:?}"),
                "the object joints are not independent (e.g. two prismatic joints along one axis): the object mass matrix is singular",
            ));
        }
        model.mass_matrix = mm;
        model.gravity_force = gf;
        Ok(model)
    }

    fn model_body_name(bodies: &[Body], g: &Geometry) -> String {
        g.body.map(|b| bodies[b].name.clone()).unwrap_or_else(|| "world".into())
    }

    fn harmonic(a: f64, b: f64) -> f64 {
        if a + b == 0.0 { 0.0 } else { 2.0 * a * b / (a + b) }
    }
}
