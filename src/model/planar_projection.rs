//! Model files in planar tasks: the 3D bodies a model file gives, expressed in a task plane.
//!
//! SDF and URDF files are 3D. A planar task (`task.plane = xy | yz | xz`) takes one when the
//! model already moves in that plane; nothing is guessed or rotated into place:
//!
//! - every link frame (the weld, each joint's pose) may rotate only about the plane normal
//!   `n`, and becomes a planar `origin` and `angle`;
//! - revolute joint axes must be `+n` (a planar revolute joint turns about `+n`; with an axis
//!   of `-n` the coordinate would turn the other way, so flip the axis and the limits in the
//!   file); prismatic axes must lie in the plane;
//! - collision spheres become disks, boxes rotated only about `n` become rectangles (the side
//!   along `n` is dropped), capsules whose segment lies in the plane become stadiums;
//! - an object (a model without `weld`, a free body in 3D) gets the `planar` joint, with its
//!   inertia about the normal through its centre of mass;
//! - positions are projected onto the plane: offsets along `n` (links stacked at different
//!   heights above a table, say) are dropped, since a planar model sees only the projection.
//!
//! Anything else is an error naming the link, joint or collision and the offending value.

use super::{BodySpec, InertiaSpec, JointSpec, JointType, Plane, ShapeSpec};
use crate::math::{M3, rot_from_rpy};

/// Tolerance on `|R n - n|` and on axis components (unit vectors), well above the rounding of
/// file values written with 6 to 9 digits and far below any intended tilt.
const TOL: f64 = 1e-6;

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The rotation of roll, pitch, yaw `rpy` (identity when absent) as its rows.
fn rotation(rpy: &Option<Vec<f64>>) -> [[f64; 3]; 3] {
    match rpy.as_deref() {
        Some([r, p, y]) => rot_from_rpy([*r, *p, *y]),
        _ => M3::<f64>::identity().r.map(|row| row.re()),
    }
}

fn mul(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// The angle of a rotation about `n` (from the plane's first axis towards its second), or an
/// error when the rotation also tilts the plane.
fn planar_angle(plane: Plane, m: &[[f64; 3]; 3], what: &str) -> Result<f64, String> {
    let ((e1, e2), n) = axes(plane);
    let rn = mul(m, n);
    let tilt = ((rn[0] - n[0]).powi(2) + (rn[1] - n[1]).powi(2) + (rn[2] - n[2]).powi(2)).sqrt();
    if tilt > TOL {
        return Err(format!(
            "{what}: rotates the plane normal {n:?} to {rn:.6?}; in a planar task every link frame may rotate only about the normal"
        ));
    }
    let r1 = mul(m, e1);
    Ok(dot(e2, r1).atan2(dot(e1, r1)))
}

fn axes(plane: Plane) -> (([f64; 3], [f64; 3]), [f64; 3]) {
    match (plane.axes(), plane.normal()) {
        (Some(a), Some(n)) => (a, n),
        // Only called for planar tasks; 3D keeps the bodies as they are.
        _ => (([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]),
    }
}

/// Plane coordinates of a 3D point or direction (the normal component dropped).
fn project(plane: Plane, v: &Option<Vec<f64>>) -> Option<Vec<f64>> {
    v.as_deref().map(|v| plane.project([v[0], v[1], v[2]]))
}

/// The index of the 3D coordinate axis that a unit coordinate axis `e` is.
fn index_of(e: [f64; 3]) -> usize {
    e.iter().position(|x| *x != 0.0).unwrap_or(0)
}

/// Expresses the 3D bodies of one model file (as [`super::ModelFileSpec::load`] gives them) in
/// the task plane `plane` (which must be planar), or says which link, joint or collision does
/// not move in it.
pub(super) fn to_plane(plane: Plane, bodies: &[BodySpec]) -> Result<Vec<BodySpec>, String> {
    let (_, n) = axes(plane);
    let mut out = Vec::with_capacity(bodies.len());
    for b in bodies {
        let link = format!("link \"{}\"", b.name);
        let frame = if b.parent.is_none() {
            format!("{link}: the weld")
        } else {
            format!("{link}: its joint's pose")
        };
        let angle = planar_angle(plane, &rotation(&b.rpy), &frame)?;
        let joints = b.joints.iter().map(|js| planar_joint(plane, js)).collect::<Result<Vec<_>, _>>()?;
        let shapes = b.shapes.iter().map(|s| planar_shape(plane, b, s)).collect::<Result<Vec<_>, _>>()?;
        // An object (a free body in 3D) moves in the plane: x, y and the angle about n, with
        // the inertia about n through its centre of mass.
        // The links of an articulated object keep their joints, with the inertia about n.
        let about_n = |i: &Vec<Vec<f64>>| -> f64 {
            (0..3).map(|r| n[r] * (0..3).map(|c| i[r][c] * n[c]).sum::<f64>()).sum()
        };
        let (joint, inertia) = match (&b.joint, &b.inertia) {
            (Some(j), Some(InertiaSpec::Matrix(i))) if j == "free" => {
                (Some("planar".to_string()), Some(InertiaSpec::Scalar(about_n(i))))
            }
            (_, Some(InertiaSpec::Matrix(i))) => (b.joint.clone(), Some(InertiaSpec::Scalar(about_n(i)))),
            _ => (b.joint.clone(), b.inertia.clone()),
        };
        out.push(BodySpec {
            joint,
            inertia,
            origin: project(plane, &b.origin),
            com: project(plane, &b.com),
            rpy: None,
            angle: (angle != 0.0).then_some(angle),
            joints,
            shapes,
            ..b.clone()
        });
    }
    Ok(out)
}

/// A joint in the plane: a revolute joint about `+n` (its axis left out), a prismatic one
/// along an in-plane axis.
fn planar_joint(plane: Plane, js: &JointSpec) -> Result<JointSpec, String> {
    let (_, n) = axes(plane);
    let a = js.axis.as_deref().map_or([0.0; 3], |a| [a[0], a[1], a[2]]);
    let mut planar = js.clone();
    match js.kind {
        JointType::Revolute => {
            let along = dot(a, n);
            if along < 1.0 - TOL {
                let fix = if along <= -1.0 + TOL {
                    "; flip the axis and swap and negate the limits in the file"
                } else {
                    ""
                };
                return Err(format!(
                    "joint \"{}\" axis = {a:?} (in the child link frame): a planar task's revolute joints turn about the plane normal +{n:?}{fix}",
                    js.name
                ));
            }
            planar.axis = None;
        }
        JointType::Prismatic => {
            if dot(a, n).abs() > TOL {
                return Err(format!(
                    "joint \"{}\" axis = {a:?} (in the child link frame): a planar task's prismatic joints move in the plane (normal {n:?})",
                    js.name
                ));
            }
            planar.axis = Some(plane.project(a));
        }
    }
    Ok(planar)
}

/// A collision shape of body `b` in the plane: a disk, a rectangle (a box rotated only about
/// `n`) or a stadium (a capsule in the plane).
fn planar_shape(plane: Plane, b: &BodySpec, s: &ShapeSpec) -> Result<ShapeSpec, String> {
    let ((e1, e2), n) = axes(plane);
    Ok(match s {
        ShapeSpec::Sphere { name, radius, origin } => {
            ShapeSpec::Sphere { name: name.clone(), radius: *radius, origin: project(plane, origin) }
        }
        ShapeSpec::Box { name, size, origin, rpy, .. } => {
            let what = format!("collision \"{}\"", name.as_deref().unwrap_or(&b.name));
            let angle = planar_angle(plane, &rotation(rpy), &what)?;
            ShapeSpec::Box {
                name: name.clone(),
                size: vec![size[index_of(e1)], size[index_of(e2)]],
                origin: project(plane, origin),
                angle: Some(angle),
                rpy: None,
            }
        }
        ShapeSpec::Capsule { name, radius, length, origin, rpy, .. } => {
            // The segment runs along the shape frame's first axis.
            let d = mul(&rotation(rpy), [1.0, 0.0, 0.0]);
            if dot(d, n).abs() > TOL {
                return Err(format!(
                    "collision \"{}\": the capsule's axis {d:.6?} leaves the plane (normal {n:?}); in a planar task a capsule lies in the plane",
                    name.as_deref().unwrap_or(&b.name)
                ));
            }
            ShapeSpec::Capsule {
                name: name.clone(),
                radius: *radius,
                length: *length,
                origin: project(plane, origin),
                angle: Some(dot(e2, d).atan2(dot(e1, d))),
                rpy: None,
            }
        }
    })
}
