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
//! - Without `weld`, the model is an object. With one link and no joint, it becomes a free body
//!   (`joint = "free"`: unit quaternion and position in the world frame); it needs an inertial
//!   (mass and inertia). The body frame is at the centre of mass with the link's axes: the
//!   collision shapes are shifted when the inertial pose has an offset, and the inertia is
//!   rotated into the link's axes.
//! - An object with several links, or with a joint to the world, is articulated
//!   (`convert/articulated.rs`): each link with mass becomes an object body on its parent link
//!   (or the world) with its joint, its centre of mass where the inertial pose puts it, and the
//!   spring and damper of the joint's `<dynamics>`; massless links (Drake's dummy links) fold
//!   into their only child; a root with mass and no joint to the world is free.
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

use super::convert::{Fail, Skipped, convert};
use super::model_entry::ModelFileSpec;
use super::{BodySpec, FieldError, Plane, ShapeSpec};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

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
    /// The same geometries, one line each for a person: the model file, the link (as the task
    /// names it), the collision and its geometry type (`models/x.sdf: link finger1, collision
    /// 'c1': cylinder`).
    pub skipped_geometry: Vec<String>,
}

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
        let (bodies, skipped) = convert(self, index, &raw).map_err(|e| match e {
            Fail::File(reason) => fail(reason),
            Fail::Field(e) => e,
        })?;
        let prefix = match &self.prefix {
            None => "",
            Some(prefix) => {
                super::check_identifier(&format!("models[{index}].prefix"), prefix)?;
                prefix.as_str()
            }
        };
        let skipped_geometry = skipped
            .iter()
            .map(|s: &Skipped| {
                format!(
                    "{}: link {prefix}{}, collision '{}': {}",
                    path.display(),
                    s.link,
                    s.collision,
                    s.kind
                )
            })
            .collect();
        let skipped = skipped.iter().map(|s| format!("{prefix}{}/{}", s.link, s.collision)).collect();
        let bodies = if prefix.is_empty() { bodies } else { with_prefix(prefix, bodies) };
        Ok(LoadedModel { path, bodies, skipped, skipped_geometry })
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
