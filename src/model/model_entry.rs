//! The `[[models]]` entry of a task file as written: which SDF or URDF file, welded where, with
//! which stiffness, prefix and friction. `model_file` loads the file it names, and the
//! conversion of the file's links into bodies reads these settings (see `model_file` for the
//! rules of the import).

use serde::{Deserialize, Serialize};

/// One `[[models]]` entry of a task file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFileSpec {
    /// Path of the model file, relative to the task file's directory (or absolute). The type
    /// comes from the extension: `.sdf` (SDF, the subset used by Drake's models: one `<model>`,
    /// SDF 1.7 frame semantics) or `.urdf`.
    pub file: String,
    /// Weld of the root link to the world. Given: the model is a robot fixed to the world at this
    /// pose. Omitted: the model is an object: a free body (one link), or an articulated object
    /// (several links, or a joint to the world; massless links fold into their only child).
    #[serde(default)]
    pub weld: Option<WeldSpec>,
    /// One weld per root link, for a file with several (Drake's `planar_gripper.sdf` has three
    /// finger bases): a table from the file's root link names to poses, naming every root link;
    /// the model is a robot. Excludes `weld`.
    #[serde(default)]
    pub welds: Option<std::collections::BTreeMap<String, WeldSpec>>,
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
    /// failing; default false. Skipped geometries are listed in
    /// [`LoadedModel::skipped`](crate::model::LoadedModel::skipped) and
    /// [`crate::task::Task::skipped_geometry`], and the commands name each on stderr.
    #[serde(default)]
    pub skip_unsupported_geometry: bool,
    /// Limits `[lower, upper]` (rad, lower < upper, finite) given to `continuous` joints, which
    /// the file leaves unlimited; without it a continuous joint is an error (robot joints need
    /// limits).
    #[serde(default)]
    pub continuous_limits: Option<[f64; 2]>,
    /// Joint limits `[lower, upper]` by the file's movable joint names (m or rad, finite,
    /// lower < upper), replacing the file's or giving them where it has none (the sliders of a
    /// floating hand: Pang et al.'s `allegro_hand_floating.sdf` has no limits on them):
    /// `limits = { x_slider = [-0.1, 0.1] }`; robots and articulated objects alike.
    #[serde(default)]
    pub limits: Option<std::collections::BTreeMap<String, [f64; 2]>>,
    /// Springs and dampers of an articulated object's joints, overriding the file's `<dynamics>`:
    /// a table from the file's joint names (or `"*"`, every movable joint of the object) to
    /// `{ stiffness, rest, damping }` (each optional; N m/rad or N/m >= 0, rad or m, N m s/rad
    /// or N s/m >= 0), a joint's own entry before `"*"`; objects only.
    #[serde(default)]
    pub joint_dynamics: Option<std::collections::BTreeMap<String, JointDynamicsSpec>>,
}

/// The spring and damper of an object joint, as a `joint_dynamics` entry gives them.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointDynamicsSpec {
    /// Spring stiffness (N m/rad or N/m), >= 0.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// Rest position of the spring (rad or m).
    #[serde(default)]
    pub rest: Option<f64>,
    /// Viscous damping (N m s/rad or N s/m), >= 0.
    #[serde(default)]
    pub damping: Option<f64>,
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
