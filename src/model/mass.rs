//! Mass properties: each body's mass and inertia as written (objects only: robots are
//! position-controlled and massless), and the object mass matrix `M_u` and gravity force
//! `tau_u_ext`, constant for the allowed object joints (prismatic joints, then at most one
//! revolute).

use super::{
    BodySpec, FieldError, Frames, InertiaSpec, JointKind, Model, Plane, Role, check_positive, check_vec,
};
use crate::math::{M3, Real, V3};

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
                (Some(InertiaSpec::Matrix(rows)), None) => {
                    let mut m3 = [[0.0; 3]; 3];
                    if rows.len() != 3 {
                        return Err(FieldError::new(inf, rows, "expected 3 rows of 3 values"));
                    }
                    for (r, row) in rows.iter().enumerate() {
                        check_vec(&format!("{inf}[{r}]"), row, 3)?;
                        m3[r].copy_from_slice(row);
                    }
                    let sym = (0..3).all(|r| {
                        (0..3).all(|c| (m3[r][c] - m3[c][r]).abs() <= 1e-12 * m3[r][r].abs().max(1e-300))
                    });
                    let mut chol: Vec<f64> = m3.iter().flatten().copied().collect();
                    if !sym || !crate::math::cholesky_in_place(&mut chol, 3) {
                        return Err(FieldError::new(inf, rows, "must be symmetric positive definite"));
                    }
                    m3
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
            // Constant gravity force: prismatic joints followed by at most one rotation.
            let first_rot = kinds
                .iter()
                .position(|k| matches!(k, JointKind::Revolute { .. } | JointKind::Ball))
                .unwrap_or(kinds.len());
            if kinds.len() > first_rot + 1 {
                return Err(FieldError::new(
                    format!("{f}.joints"),
                    kinds.len(),
                    "object joints: prismatic joints, then at most one revolute or ball joint last",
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

/// The object mass matrix `M_u` at the neutral configuration (row-major, `n_v_obj` square), the
/// generalized gravity force on the object velocity coordinates for world gravity `gravity`
/// (m/s^2), and whether `M_u` depends on `q` (a ball joint with an anisotropic inertia). The
/// gravity force never depends on `q`: objects are attached to the world, prismatic joints come
/// before rotations, and the body origin is the centre of mass.
pub(super) fn object_mass(
    model: &Model,
    gravity: [f64; 3],
) -> Result<(Vec<f64>, Vec<f64>, bool), FieldError> {
    let n = model.n_v_obj;
    let q0 = model.neutral_q();
    let mut frames = Frames::default();
    let mut mm = Vec::new();
    model.object_mass_matrix_at(&q0, &mut frames, &mut mm);
    let mut gf = vec![0.0; n];
    let mut varies = false;
    for (k, b) in model.bodies.iter().enumerate() {
        if b.role != Role::Object {
            continue;
        }
        let mut jv = vec![V3::<f64>::zero(); model.n_v];
        let origin = frames.body[k].pos;
        model.add_point_jacobian(&frames, Some(k), &origin, 1.0, &mut jv);
        for r in 0..n {
            gf[r] += b.mass * jv[r].dot(&V3::cst(gravity));
        }
        let i = b.inertia;
        let isotropic = (0..3).all(|r| (0..3).all(|c| i[r][c] == if r == c { i[0][0] } else { 0.0 }));
        let has_ball = model.chains[k].iter().any(|&j| model.joints[j].kind == JointKind::Ball);
        varies |= has_ball && !isotropic;
    }
    let mut chol = mm.clone();
    if !crate::math::cholesky_in_place(&mut chol, n) {
        return Err(FieldError::new(
            "bodies",
            format!("mass matrix {mm:?}"),
            "the object joints are not independent (e.g. two prismatic joints along one axis): the object mass matrix is singular",
        ));
    }
    Ok((mm, gf, varies))
}

impl Model {
    /// The neutral configuration: zero coordinates, identity quaternions.
    pub fn neutral_q(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.n_q];
        for j in self.joints.iter().filter(|j| j.kind == JointKind::Ball) {
            q[j.q_index] = 1.0;
        }
        q
    }

    /// The true object mass matrix `M_u(q)` (row-major, `n_v_obj` square; kg, kg m^2) into
    /// `out`: `sum_b m_b J_v' J_v + J_w' R I_b R' J_w` over the objects, with `J_v` the
    /// translational Jacobian of the body origin and `J_w` the angular one. Generic over the
    /// scalar so that the dynamics can differentiate it; `frames` is a buffer.
    pub fn object_mass_matrix_at<T: Real>(&self, q: &[T], frames: &mut Frames<T>, out: &mut Vec<T>) {
        let n = self.n_v_obj;
        self.frames_into(q, frames);
        out.clear();
        out.resize(n * n, T::zero());
        for (k, b) in self.bodies.iter().enumerate() {
            if b.role != Role::Object {
                continue;
            }
            let mut jv = vec![V3::<T>::zero(); self.n_v];
            let origin = frames.body[k].pos;
            self.add_point_jacobian(frames, Some(k), &origin, 1.0, &mut jv);
            let mut jw = vec![V3::<T>::zero(); self.n_v];
            for &j in &self.chains[k] {
                let joint = &self.joints[j];
                match joint.kind {
                    JointKind::Revolute { .. } => jw[joint.v_index] = frames.joint_axis[j],
                    JointKind::Ball => {
                        for c in 0..3 {
                            jw[joint.v_index + c] = frames.joint_frame[j].col(c);
                        }
                    }
                    JointKind::Prismatic { .. } => {}
                }
            }
            let rot = frames.body[k].rot;
            let inertia = M3::cst(b.inertia);
            let iw = |w: &V3<T>| -> V3<T> { rot.mul_v(&inertia.mul_v(&rot.tr_mul_v(w))) };
            for r in 0..n {
                for c in 0..n {
                    out[r * n + c] += jv[r].dot(&jv[c]) * b.mass + jw[r].dot(&iw(&jw[c]));
                }
            }
        }
    }

    /// Pang et al.'s scale `eps` of the object mass matrix in the cost for time step `h`
    /// (`min(Kp) h^2 / max(diag M_u) / s` at the neutral configuration), or 1 without
    /// `unactuated_mass_scale`.
    pub fn mass_scale(&self, h: f64) -> f64 {
        match self.unactuated_mass_scale {
            Some(s) => {
                let n = self.n_v_obj;
                let max_diag = (0..n).map(|i| self.mass_matrix[i * n + i]).fold(0.0, f64::max);
                let min_kp = self.kp.iter().copied().fold(f64::INFINITY, f64::min);
                min_kp * h * h / max_diag / s
            }
            None => 1.0,
        }
    }
}
