//! Mass properties: each body's mass and inertia as written (objects only: robots are
//! position-controlled and massless), and the object mass matrix `M_u` and gravity force
//! `tau_u_ext`, constant for the allowed object joints (prismatic joints, then at most one
//! revolute).

use super::{
    BodySpec, FieldError, Frames, InertiaSpec, JointKind, Model, Plane, Role, check_positive, check_vec,
};
use crate::math::V3;

/// Mass (kg) and body-frame inertia (kg m^2) of body spec `b` (field path `f`); `attached` when
/// it has a parent body, `kinds` its joints' kinds.
pub(super) fn body_mass(
    f: &str,
    b: &BodySpec,
    plane: Plane,
    attached: bool,
    kinds: &[JointKind],
) -> Result<(f64, [[f64; 3]; 3]), FieldError> {
    Ok(match b.role {
        Role::Object => {
            let m =
                b.mass.ok_or_else(|| FieldError::missing(format!("{f}.mass"), "objects need a mass (kg)"))?;
            check_positive(&format!("{f}.mass"), m)?;
            let inf = format!("{f}.inertia");
            let inertia = match (&b.inertia, plane.normal()) {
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
            if attached {
                return Err(FieldError::new(
                    format!("{f}.parent"),
                    &b.parent,
                    "objects must be attached to the world",
                ));
            }
            // Constant mass matrix: prismatic joints followed by at most one revolute.
            let first_rev =
                kinds.iter().position(|k| matches!(k, JointKind::Revolute { .. })).unwrap_or(kinds.len());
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
    })
}

/// The object mass matrix `M_u` (row-major, `n_u_obj` square) and the generalized gravity force
/// on the object coordinates, for world gravity `gravity` (m/s^2). They do not depend on `q` for
/// the allowed object joints, so they are evaluated at `q = 0`.
pub(super) fn object_mass(model: &Model, gravity: [f64; 3]) -> Result<(Vec<f64>, Vec<f64>), FieldError> {
    let n_u_obj = model.n_u_obj;
    let q0 = vec![0.0; model.n_q];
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
    Ok((mm, gf))
}
