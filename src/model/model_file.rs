//! `[[models]]`: a robot or an object taken from an SDF or a URDF file instead of TOML
//! `[[bodies]]`.
//!
//! Each entry becomes a list of [`BodySpec`]s (one per link) that the task appends to its
//! `[[bodies]]` before [`crate::model::Model::from_spec`] validates everything:
//!
//! - Body names are the link names; geometry names are `<link>/<collision name>` (collision names
//!   repeat across links in SDF files, link names do not).
//! - With `weld`, the model is a robot: its root link (the one that is no joint's child) is fixed
//!   to the world at the weld pose, every other link is a robot body, the child of its joint's
//!   parent link, with one revolute or prismatic joint named after the file's joint, the file's
//!   limits and the entry's `kp`. A `fixed` joint gives a body without joints (a separate body,
//!   not merged into its parent, so that contact pairs keep naming the file's links). Robots are
//!   massless in the quasi-dynamic model: the file's inertials are ignored for them.
//! - Without `weld`, the model is an object: it must have exactly one link, which becomes a free
//!   body (`joint = "free"`: unit quaternion and position in the world frame). It needs an
//!   inertial (mass and inertia). The body frame is at the centre of mass with the link's axes:
//!   the collision shapes are shifted when the inertial pose has an offset, and the inertia is
//!   rotated into the link's axes.
//! - Joint frames are at the child link's origin; joint axes are converted to the child link's
//!   frame at `q = 0` (the frame before the joint).
//! - Collision geometry: sphere, box, capsule (the file's capsule runs along its local z axis;
//!   ours along the first axis, so the shape frame is rotated). Mesh, cylinder, plane and other
//!   geometry are an error unless `skip_unsupported_geometry = true`. Visual elements are
//!   ignored.
//! - Friction: the file's `<surface><friction><ode><mu>` when given (SDF; all collisions of one
//!   link must then agree), else the entry's `friction`, else 1.0 (Drake's default).
//!
//! - `prefix` is put before every link, joint and geometry name, so one file can serve several
//!   times (two identical arms); `kp` is one stiffness or a table by the file's joint names.
//! - In a planar task the model must already move in the task plane: see `planar_projection`
//!   (link frames rotate only about the plane normal, revolute axes along it, capsules in the
//!   plane; an object gets the `planar` joint).
//!
//! Errors name the entry (`models[i].file`), the file as resolved, the element (with its line in
//! the file where known), the value and the reason.

use super::{BodySpec, FieldError, InertiaSpec, JointSpec, JointType, Plane, Role, ShapeSpec};
use crate::math::{M3, Pose, V3, rot_from_rpy};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One `[[models]]` entry of a task file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFileSpec {
    /// Path of the model file, relative to the task file's directory (or absolute). The type
    /// comes from the extension: `.sdf` (SDF, the subset used by Drake's models: one `<model>`,
    /// SDF 1.7 frame semantics) or `.urdf`.
    pub file: String,
    /// Weld of the root link to the world. Given: the model is a robot fixed to the world at this
    /// pose. Omitted: the model is an object, a free body (it must then have exactly one link).
    #[serde(default)]
    pub weld: Option<WeldSpec>,
    /// Stiffness of the robot joints (N m/rad for revolute, N/m for prismatic joints), finite
    /// and > 0: one number for every joint, or a table from the file's joint names to numbers
    /// naming every movable joint (`kp = { j1 = 400.0, j2 = 300.0 }`); required for a robot
    /// with joints, not allowed for objects.
    #[serde(default)]
    pub kp: Option<KpSpec>,
    /// Prefix for every link, joint and geometry name of the file (ASCII letters, digits, `_`,
    /// `-`), so that one file can be used several times in a task (`prefix = "left_"`); default
    /// none.
    #[serde(default)]
    pub prefix: Option<String>,
    /// Coulomb friction coefficient (>= 0) of links for which the file gives none; default 1.0
    /// (Drake's default).
    #[serde(default)]
    pub friction: Option<f64>,
    /// Skip collision geometry of unsupported types (mesh, cylinder, plane, ...) instead of
    /// failing; default false. Skipped geometries are listed in [`LoadedModel::skipped`].
    #[serde(default)]
    pub skip_unsupported_geometry: bool,
    /// Limits `[lower, upper]` (rad, lower < upper, finite) given to `continuous` joints, which
    /// the file leaves unlimited; without it a continuous joint is an error (robot joints need
    /// limits).
    #[serde(default)]
    pub continuous_limits: Option<[f64; 2]>,
}

/// Joint stiffness of a robot model: one value or one per joint.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum KpSpec {
    /// The same stiffness for every joint.
    Uniform(f64),
    /// Stiffness by the file's joint name (every movable joint, no others).
    PerJoint(std::collections::BTreeMap<String, f64>),
}

/// Pose of a robot's root link in the world.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeldSpec {
    /// Position (m, world frame); default zero.
    #[serde(default)]
    pub xyz: Option<Vec<f64>>,
    /// Orientation as roll, pitch, yaw (rad, `R = Rz(yaw) Ry(pitch) Rx(roll)`); default none.
    /// Excludes `rpy_deg`.
    #[serde(default)]
    pub rpy: Option<Vec<f64>>,
    /// Orientation as roll, pitch, yaw in degrees (same convention as `rpy`). Excludes `rpy`.
    #[serde(default)]
    pub rpy_deg: Option<Vec<f64>>,
}

/// The bodies of one `[[models]]` entry.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    /// The model file as resolved.
    pub path: PathBuf,
    /// One body per link: the root first, then the other links in the order of their joints in
    /// the file.
    pub bodies: Vec<BodySpec>,
    /// Names (`<link>/<collision>`) of the collision geometries skipped because of
    /// `skip_unsupported_geometry`.
    pub skipped: Vec<String>,
}

// ---------------------------------------------------------------------------------------------
// The intermediate description both parsers produce.

/// A model as read from a file, before conversion to [`BodySpec`]s.
#[derive(Clone, Debug, Default)]
pub(super) struct RawModel {
    /// Links in file order.
    pub links: Vec<RawLink>,
    /// Joints in file order.
    pub joints: Vec<RawJoint>,
}

/// A link.
#[derive(Clone, Debug)]
pub(super) struct RawLink {
    /// Name.
    pub name: String,
    /// Where it is, for errors (`line 12: link "x"`).
    pub at: String,
    /// Mass properties, if the file gives them.
    pub inertial: Option<RawInertial>,
    /// Collision geometry.
    pub collisions: Vec<RawCollision>,
}

/// Mass properties of a link.
#[derive(Clone, Debug)]
pub(super) struct RawInertial {
    /// Where it is, for errors.
    pub at: String,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the link's axes (kg m^2).
    pub inertia: [[f64; 3]; 3],
}

/// A collision element.
#[derive(Clone, Debug)]
pub(super) struct RawCollision {
    /// Name within its link.
    pub name: String,
    /// Where it is, for errors (`line 40: link "x" collision "y"`).
    pub at: String,
    /// Pose of the geometry frame in the link frame.
    pub pose: Pose<f64>,
    /// Shape.
    pub geometry: RawGeometry,
    /// Friction coefficient, if the file gives one.
    pub friction: Option<f64>,
}

/// A collision shape as written.
#[derive(Clone, Debug)]
pub(super) enum RawGeometry {
    /// Sphere of this radius (m).
    Sphere(f64),
    /// Box with these side lengths (m).
    Box([f64; 3]),
    /// Capsule: radius and core length (m), along the geometry frame's z axis.
    Capsule(f64, f64),
    /// Anything else (the element name).
    Unsupported(String),
}

/// Joint types.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum RawJointKind {
    /// Revolute.
    Revolute,
    /// Prismatic.
    Prismatic,
    /// Fixed.
    Fixed,
    /// Continuous (revolute without limits).
    Continuous,
    /// Anything else (the type as written).
    Other(String),
}

/// A joint.
#[derive(Clone, Debug)]
pub(super) struct RawJoint {
    /// Name.
    pub name: String,
    /// Where it is, for errors.
    pub at: String,
    /// Type.
    pub kind: RawJointKind,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// Pose of the child link frame (= the joint frame) in the parent link frame at `q = 0`.
    pub parent_to_child: Pose<f64>,
    /// Axis in the child link frame at `q = 0` (not normalized).
    pub axis: [f64; 3],
    /// Limits `[lower, upper]` if the file gives them.
    pub limits: Option<[f64; 2]>,
}

// ---------------------------------------------------------------------------------------------
// Small 3D helpers.

/// The inverse of a rigid transform.
pub(super) fn pose_inverse(p: &Pose<f64>) -> Pose<f64> {
    let rt = transpose(&p.rot);
    Pose { rot: rt, pos: -rt.mul_v(&p.pos) }
}

/// The transpose of a matrix.
pub(super) fn transpose(m: &M3<f64>) -> M3<f64> {
    M3 { r: [m.col(0), m.col(1), m.col(2)] }
}

/// The pose of `xyz` and roll-pitch-yaw angles (rad).
pub(super) fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose<f64> {
    Pose { rot: M3::cst(rot_from_rpy(rpy)), pos: V3::cst(xyz) }
}

/// Roll, pitch, yaw (rad) of a rotation, `R = Rz(yaw) Ry(pitch) Rx(roll)`, pitch in
/// `[-pi/2, pi/2]` (yaw 0 at gimbal lock).
pub(super) fn rpy_from_rot(m: &M3<f64>) -> [f64; 3] {
    let r = |i: usize, j: usize| m.r[i].get(j);
    let c = (r(0, 0) * r(0, 0) + r(1, 0) * r(1, 0)).sqrt();
    let pitch = (-r(2, 0)).atan2(c);
    if c > 1e-10 {
        [r(2, 1).atan2(r(2, 2)), pitch, r(1, 0).atan2(r(0, 0))]
    } else {
        // cos(pitch) = 0: only roll - yaw (pitch > 0) or roll + yaw (pitch < 0) is defined.
        [(-r(1, 2)).atan2(r(1, 1)), pitch, 0.0]
    }
}

/// `R I R'`.
fn rotate_inertia(rot: &M3<f64>, i: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let ri = rot.mul_m(&M3::cst(*i));
    let out = ri.mul_m(&transpose(rot));
    [out.r[0].re(), out.r[1].re(), out.r[2].re()]
}

/// The inertia matrix of the six components.
pub(super) fn inertia_matrix(ixx: f64, ixy: f64, ixz: f64, iyy: f64, iyz: f64, izz: f64) -> [[f64; 3]; 3] {
    [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
}

/// The inertia about the centre of mass in the link's axes from one given in a frame rotated by
/// `rot` relative to the link.
pub(super) fn inertia_in_link(rot: &M3<f64>, i: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    rotate_inertia(rot, i)
}

// ---------------------------------------------------------------------------------------------
// Loading.

impl ModelFileSpec {
    /// The model file's path: `file` joined to `base_dir` (the task file's directory) unless
    /// it is absolute.
    pub fn resolve(&self, base_dir: &Path) -> PathBuf {
        let p = Path::new(&self.file);
        if p.is_absolute() { p.to_path_buf() } else { base_dir.join(p) }
    }

    /// Reads and converts the model file of entry `index` (for error field names
    /// `models[index].*`), resolving `file` against `base_dir`.
    pub fn load(&self, index: usize, base_dir: &Path) -> Result<LoadedModel, FieldError> {
        let path = self.resolve(base_dir);
        let field = format!("models[{index}].file");
        let fail =
            |reason: String| FieldError::new(&field, &self.file, format!("{}: {reason}", path.display()));
        let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
        let kind = match ext.as_deref() {
            Some("sdf") => "sdf",
            Some("urdf") => "urdf",
            _ => return Err(fail("unknown model file type (expected the extension .sdf or .urdf)".into())),
        };
        let text = std::fs::read_to_string(&path).map_err(|e| fail(format!("cannot read: {e}")))?;
        let raw = match kind {
            "sdf" => super::sdf::parse(&text),
            _ => super::urdf::parse(&text),
        }
        .map_err(fail)?;
        convert(self, index, &raw)
            .map_err(|e| match e {
                Fail::File(reason) => fail(reason),
                Fail::Field(e) => e,
            })
            .and_then(|(bodies, skipped)| match &self.prefix {
                None => Ok(LoadedModel { path, bodies, skipped }),
                Some(prefix) => {
                    let ok = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
                    if prefix.is_empty() || !prefix.chars().all(ok) {
                        return Err(FieldError::new(
                            format!("models[{index}].prefix"),
                            prefix,
                            "must be non-empty ASCII letters, digits, `_` or `-`",
                        ));
                    }
                    let skipped = skipped.iter().map(|n| format!("{prefix}{n}")).collect();
                    Ok(LoadedModel { path, bodies: with_prefix(prefix, bodies), skipped })
                }
            })
    }

    /// The bodies of entry `index` (see [`ModelFileSpec::load`]).
    pub fn bodies(&self, index: usize, base_dir: &Path) -> Result<Vec<BodySpec>, FieldError> {
        Ok(self.load(index, base_dir)?.bodies)
    }
}

/// Loads every `[[models]]` entry (paths relative to `base_dir`) and appends its bodies to
/// `bodies`, checking that body and joint names do not clash with those already there or of
/// other entries. In a planar task the bodies are expressed in its plane (see
/// `planar_projection`: the model must already move in that plane).
pub fn append_model_bodies(
    models: &[ModelFileSpec],
    base_dir: &Path,
    plane: Plane,
    bodies: &mut Vec<BodySpec>,
) -> Result<Vec<LoadedModel>, FieldError> {
    let mut names: HashMap<String, String> = HashMap::new();
    let mut joints: HashMap<String, String> = HashMap::new();
    for (i, b) in bodies.iter().enumerate() {
        names.insert(b.name.clone(), format!("bodies[{i}]"));
        for (j, js) in b.joints.iter().enumerate() {
            joints.insert(js.name.clone(), format!("bodies[{i}].joints[{j}]"));
        }
    }
    let mut out = Vec::new();
    for (m, spec) in models.iter().enumerate() {
        let mut loaded = spec.load(m, base_dir)?;
        if plane.normal().is_some() {
            loaded.bodies = super::planar_projection::to_plane(plane, &loaded.bodies).map_err(|reason| {
                FieldError::new(format!("models[{m}].file"), &spec.file, {
                    let a = plane.axis_names();
                    format!("{}: {reason} (task.plane = \"{}{}\")", loaded.path.display(), a[0], a[1])
                })
            })?;
        }
        let clash = |what: &str, name: &str, other: &str| {
            FieldError::new(
                format!("models[{m}].file"),
                &spec.file,
                format!(
                    "{}: {what} \"{name}\" clashes with {other} of the same name (names must be unique in the task)",
                    loaded.path.display()
                ),
            )
        };
        for b in &loaded.bodies {
            if let Some(other) = names.insert(b.name.clone(), format!("models[{m}]")) {
                return Err(clash("link", &b.name, &other));
            }
            for js in &b.joints {
                if let Some(other) = joints.insert(js.name.clone(), format!("models[{m}]")) {
                    return Err(clash("joint", &js.name, &other));
                }
            }
        }
        bodies.extend(loaded.bodies.iter().cloned());
        out.push(loaded);
    }
    Ok(out)
}

/// The bodies with `prefix` before every link, joint and geometry name.
fn with_prefix(prefix: &str, bodies: Vec<BodySpec>) -> Vec<BodySpec> {
    let p = |n: &str| format!("{prefix}{n}");
    bodies
        .into_iter()
        .map(|mut b| {
            b.name = p(&b.name);
            b.parent = b.parent.as_deref().map(p);
            for j in &mut b.joints {
                j.name = p(&j.name);
            }
            for s in &mut b.shapes {
                let (ShapeSpec::Sphere { name, .. }
                | ShapeSpec::Box { name, .. }
                | ShapeSpec::Capsule { name, .. }) = s;
                *name = name.as_deref().map(p);
            }
            b
        })
        .collect()
}

enum Fail {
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

fn weld_pose(index: usize, w: &WeldSpec) -> Result<(Vec<f64>, Option<Vec<f64>>), Fail> {
    let f = |k: &str| format!("models[{index}].weld.{k}");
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
fn tree(raw: &RawModel) -> Result<(usize, Vec<Option<usize>>), Fail> {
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
        if joint.parent == "world" {
            return Err(Fail::File(format!(
                "{}: parent `world`: joints to the world are not supported (weld the root link with the entry's `weld`)",
                joint.at
            )));
        }
        let p = *index.get(joint.parent.as_str()).ok_or_else(|| {
            Fail::File(format!("{}: parent link \"{}\": no link with this name", joint.at, joint.parent))
        })?;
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
    let roots: Vec<usize> = (0..raw.links.len()).filter(|&i| parent_joint[i].is_none()).collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(Fail::File(
                "the joints form a cycle: every link has a parent joint (no root link)".into(),
            ));
        }
        _ => {
            let names: Vec<&str> = roots.iter().map(|&r| raw.links[r].name.as_str()).collect();
            return Err(Fail::File(format!(
                "several root links (links that are no joint's child): {names:?}; the links must form one tree"
            )));
        }
    };
    // Every link must reach the root (else there is a cycle among the others).
    for start in 0..raw.links.len() {
        let mut l = start;
        let mut steps = 0;
        while let Some(j) = parent_joint[l] {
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

fn convert(spec: &ModelFileSpec, index: usize, raw: &RawModel) -> Result<(Vec<BodySpec>, Vec<String>), Fail> {
    let field = |k: &str| format!("models[{index}].{k}");
    let (root, parent_joint) = tree(raw)?;
    let welded = spec.weld.is_some();
    let movable = raw.joints.iter().any(|j| j.kind != RawJointKind::Fixed);
    match (welded, &spec.kp) {
        (true, Some(KpSpec::Uniform(kp))) => super::check_positive(&field("kp"), *kp).map_err(Fail::Field)?,
        (true, Some(KpSpec::PerJoint(map))) => {
            for (name, kp) in map {
                super::check_positive(&field(&format!("kp.{name}")), *kp).map_err(Fail::Field)?;
                if !raw.joints.iter().any(|j| j.name == *name && j.kind != RawJointKind::Fixed) {
                    let known: Vec<&str> = raw
                        .joints
                        .iter()
                        .filter(|j| j.kind != RawJointKind::Fixed)
                        .map(|j| j.name.as_str())
                        .collect();
                    return Err(Fail::Field(FieldError::new(
                        field(&format!("kp.{name}")),
                        kp,
                        format!("the file has no movable joint \"{name}\" (its movable joints: {known:?})"),
                    )));
                }
            }
            if let Some(j) =
                raw.joints.iter().find(|j| j.kind != RawJointKind::Fixed && !map.contains_key(&j.name))
            {
                return Err(Fail::Field(FieldError::missing(
                    field(&format!("kp.{}", j.name)),
                    "a per-joint kp table must give every movable joint's stiffness",
                )));
            }
        }
        (true, None) if movable => {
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
    if !welded && raw.links.len() != 1 {
        let names: Vec<&str> = raw.links.iter().map(|l| l.name.as_str()).collect();
        return Err(Fail::File(format!(
            "a model without `weld` becomes a free object and must have exactly one link; this one has {} ({names:?}); weld it to make it a robot",
            raw.links.len()
        )));
    }
    let default_friction = match spec.friction {
        Some(mu) => {
            super::check_nonnegative(&field("friction"), mu).map_err(Fail::Field)?;
            mu
        }
        None => 1.0,
    };
    if let Some(l) = spec.continuous_limits {
        super::check_finite(&field("continuous_limits"), &l).map_err(Fail::Field)?;
        if l[0] >= l[1] {
            return Err(Fail::Field(FieldError::new(
                field("continuous_limits"),
                l,
                "lower limit must be below upper limit",
            )));
        }
    }
    // Root first, then links in the order of their joints in the file.
    let mut order = vec![root];
    order.extend(raw.joints.iter().map(|j| raw.links.iter().position(|l| l.name == j.child).unwrap_or(root)));
    let mut bodies = Vec::new();
    let mut skipped = Vec::new();
    for &li in &order {
        let link = &raw.links[li];
        let role = if welded { Role::Robot } else { Role::Object };
        // Centre of mass offset (objects only: the body frame is at the centre of mass).
        let (com, mass, inertia) = if role == Role::Object {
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
            (
                inertial.com,
                Some(inertial.mass),
                Some(InertiaSpec::Matrix(inertial.inertia.iter().map(|r| r.to_vec()).collect())),
            )
        } else {
            ([0.0; 3], None, None)
        };
        let mut shapes = Vec::new();
        let mut friction: Option<(f64, &str)> = None;
        let mut seen: HashMap<&str, ()> = HashMap::new();
        for c in &link.collisions {
            let name = format!("{}/{}", link.name, c.name);
            if seen.insert(c.name.as_str(), ()).is_some() {
                return Err(Fail::File(format!(
                    "{}: duplicate collision name in link \"{}\"",
                    c.at, link.name
                )));
            }
            pose_finite(&c.at, "pose", &c.pose)?;
            let pos = (c.pose.pos - V3::cst(com)).re().to_vec();
            let positive = |what: &str, v: &[f64]| -> Result<(), Fail> {
                finite(&format!("{} geometry", c.at), what, v)?;
                if v.iter().any(|x| *x <= 0.0) {
                    return Err(Fail::File(format!("{} geometry {what} = {v:?}: must be > 0", c.at)));
                }
                Ok(())
            };
            let shape = match &c.geometry {
                RawGeometry::Sphere(r) => {
                    positive("radius", &[*r])?;
                    ShapeSpec::Sphere { name: Some(name.clone()), radius: *r, position: Some(pos) }
                }
                RawGeometry::Box(size) => {
                    positive("size", size)?;
                    ShapeSpec::Box {
                        name: Some(name.clone()),
                        size: size.to_vec(),
                        position: Some(pos),
                        angle: None,
                        rpy: Some(rpy_from_rot(&c.pose.rot).to_vec()),
                    }
                }
                RawGeometry::Capsule(r, length) => {
                    positive("radius", &[*r])?;
                    positive("length", &[*length])?;
                    let rot = c.pose.rot.mul_m(&M3::cst(X_TO_Z));
                    ShapeSpec::Capsule {
                        name: Some(name.clone()),
                        radius: *r,
                        length: *length,
                        position: Some(pos),
                        angle: None,
                        rpy: Some(rpy_from_rot(&rot).to_vec()),
                    }
                }
                RawGeometry::Unsupported(kind) => {
                    if spec.skip_unsupported_geometry {
                        skipped.push(name);
                        continue;
                    }
                    return Err(Fail::File(format!(
                        "{} geometry: `{kind}` is not supported (sphere, box, capsule); set {} = true to skip such geometry",
                        c.at,
                        field("skip_unsupported_geometry")
                    )));
                }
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
        let friction = friction.map_or(default_friction, |(mu, _)| mu);
        let body = match parent_joint[li] {
            None if welded => {
                let (xyz, rpy) = weld_pose(index, spec.weld.as_ref().unwrap_or(&WeldSpec::default()))?;
                BodySpec {
                    name: link.name.clone(),
                    role,
                    parent: None,
                    origin: Some(xyz),
                    rpy,
                    angle: None,
                    joint: None,
                    joints: Vec::new(),
                    mass: None,
                    inertia: None,
                    friction,
                    shapes,
                }
            }
            None => BodySpec {
                name: link.name.clone(),
                role,
                parent: None,
                origin: None,
                rpy: None,
                angle: None,
                joint: Some("free".into()),
                joints: Vec::new(),
                mass,
                inertia,
                friction,
                shapes,
            },
            Some(j) => {
                let joint = &raw.joints[j];
                pose_finite(&joint.at, "pose", &joint.parent_to_child)?;
                let kind = match &joint.kind {
                    RawJointKind::Revolute | RawJointKind::Continuous => Some(JointType::Revolute),
                    RawJointKind::Prismatic => Some(JointType::Prismatic),
                    RawJointKind::Fixed => None,
                    RawJointKind::Other(t) => {
                        return Err(Fail::File(format!(
                            "{} type = \"{t}\": not supported (revolute, prismatic, fixed; continuous with {})",
                            joint.at,
                            field("continuous_limits")
                        )));
                    }
                };
                let mut joints = Vec::new();
                if let Some(kind) = kind {
                    finite(&joint.at, "axis", &joint.axis)?;
                    let n = joint.axis.iter().map(|x| x * x).sum::<f64>().sqrt();
                    if n < 1e-12 {
                        return Err(Fail::File(format!(
                            "{} axis = {:?}: must be non-zero",
                            joint.at, joint.axis
                        )));
                    }
                    let limits = if joint.kind == RawJointKind::Continuous {
                        spec.continuous_limits.ok_or_else(|| {
                            Fail::File(format!(
                                "{} type = \"continuous\": robot joints need limits; give {} = [lower, upper] (rad)",
                                joint.at,
                                field("continuous_limits")
                            ))
                        })?
                    } else {
                        let l = joint.limits.ok_or_else(|| {
                            Fail::File(format!(
                                "{} limit: missing (robot joints need lower and upper limits)",
                                joint.at
                            ))
                        })?;
                        if !l.iter().all(|x| x.is_finite()) {
                            return Err(Fail::File(format!(
                                "{} limit = {l:?}: every value must be finite (no NaN or inf)",
                                joint.at
                            )));
                        }
                        if l[0] >= l[1] {
                            return Err(Fail::File(format!(
                                "{} limit = {l:?}: lower limit must be below upper limit",
                                joint.at
                            )));
                        }
                        if l[0] <= -1e15 || l[1] >= 1e15 {
                            return Err(Fail::File(format!(
                                "{} limit = {l:?}: unlimited (robot joints need finite limits)",
                                joint.at
                            )));
                        }
                        l
                    };
                    joints.push(JointSpec {
                        name: joint.name.clone(),
                        kind,
                        axis: Some(joint.axis.iter().map(|x| x / n).collect()),
                        limits: Some(limits),
                        kp: match &spec.kp {
                            Some(KpSpec::Uniform(kp)) => Some(*kp),
                            Some(KpSpec::PerJoint(map)) => map.get(&joint.name).copied(),
                            None => None,
                        },
                    });
                }
                BodySpec {
                    name: link.name.clone(),
                    role,
                    parent: Some(joint.parent.clone()),
                    origin: Some(joint.parent_to_child.pos.re().to_vec()),
                    rpy: Some(rpy_from_rot(&joint.parent_to_child.rot).to_vec()),
                    angle: None,
                    joint: None,
                    joints,
                    mass: None,
                    inertia: None,
                    friction,
                    shapes,
                }
            }
        };
        bodies.push(body);
    }
    Ok((bodies, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_round_trip() {
        for rpy in [
            [0.1, -0.2, 0.3],
            [3.1, -1.48353, 1.57],
            [0.3, std::f64::consts::FRAC_PI_2, 0.0],
            [-0.7, -std::f64::consts::FRAC_PI_2, 0.0],
        ] {
            let m = M3::<f64>::cst(rot_from_rpy(rpy));
            let back = M3::<f64>::cst(rot_from_rpy(rpy_from_rot(&m)));
            for i in 0..3 {
                for j in 0..3 {
                    assert!((m.r[i].get(j) - back.r[i].get(j)).abs() < 1e-12, "{rpy:?}");
                }
            }
        }
    }
}
