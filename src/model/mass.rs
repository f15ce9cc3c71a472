//! Mass properties: each body's mass and inertia as written (objects only: robots are
//! position-controlled and massless), the object mass matrix `M_u(q)` (the sum over the object
//! bodies of their Jacobians' mass-weighted products, `sum_b J_v' m_b J_v + J_w' I_b,W J_w`,
//! which is what the composite-rigid-body algorithm computes, written out) and the object forces
//! `tau_u_ext(q)` (gravity and the springs of elastic joints).

use super::{
    BodySpec, FieldError, Frames, InertiaSpec, JointKind, Model, Plane, Role, check_positive, check_vec,
};
use crate::math::{M3, Real, V3};

/// Mass (kg) and inertia about the centre of mass (body axes, kg m^2) of body spec `b` (field
/// path `f`).
pub(super) fn body_mass(f: &str, b: &BodySpec, plane: Plane) -> Result<(f64, [[f64; 3]; 3]), FieldError> {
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

/// What [`object_mass`] derives: the object mass matrix `M_u` at the neutral configuration
/// (row-major, `n_v_obj` square), the generalized gravity force there, whether `M_u` depends on
/// `q` and whether the object forces (gravity, springs) do.
pub(super) struct ObjectMass {
    pub mass_matrix: Vec<f64>,
    pub gravity_force: Vec<f64>,
    pub mass_varies: bool,
    pub gravity_varies: bool,
    pub force_varies: bool,
}

/// The object mass terms of `model` (whose `gravity` is set): see [`ObjectMass`]. `M_u` is
/// constant when every object body moves by prismatic joints and at most one rotation (revolute
/// or ball) acting last, about its centre of mass, with an isotropic inertia if that rotation is
/// a ball joint; otherwise (articulated objects, offset centres of mass) the dynamics evaluate it
/// at every step. The gravity force is constant under the same rule but for the inertia, and the
/// springs of elastic joints always depend on `q`.
pub(super) fn object_mass(model: &Model) -> Result<ObjectMass, FieldError> {
    let n = model.n_v_obj;
    let q0 = model.neutral_q();
    let mut frames = Frames::default();
    let mut mm = Vec::new();
    model.object_mass_matrix_at(&q0, &mut frames, &mut mm);
    let mut gf = Vec::new();
    model.gravity_force_at(&frames, &mut gf);
    let (mut mass_varies, mut gravity_varies) = (false, false);
    for (k, b) in model.bodies.iter().enumerate() {
        if b.role != Role::Object {
            continue;
        }
        let acting = acting_joints(model, k);
        let first_rot = acting
            .iter()
            .position(|&j| matches!(model.joints[j].kind, JointKind::Revolute { .. } | JointKind::Ball))
            .unwrap_or(acting.len());
        let moves_com = acting.len() > first_rot + 1 || (first_rot < acting.len() && b.com != [0.0; 3]);
        let i = b.inertia;
        let isotropic = (0..3).all(|r| (0..3).all(|c| i[r][c] == if r == c { i[0][0] } else { 0.0 }));
        let has_ball = acting.iter().any(|&j| model.joints[j].kind == JointKind::Ball);
        mass_varies |= moves_com || (has_ball && !isotropic);
        gravity_varies |= moves_com && model.gravity != [0.0; 3];
    }
    let elastic = model.joints.iter().any(|j| j.stiffness != 0.0);
    let mut chol = mm.clone();
    if !crate::math::cholesky_in_place(&mut chol, n) {
        return Err(FieldError::new(
            "bodies",
            format!("mass matrix {mm:?}"),
            "the object joints are not independent (e.g. two prismatic joints along one axis): the object mass matrix is singular",
        ));
    }
    Ok(ObjectMass {
        mass_matrix: mm,
        gravity_force: gf,
        mass_varies,
        gravity_varies,
        force_varies: gravity_varies || elastic,
    })
}

/// The joints that move body `k`, in the order they act: its root ancestor's first, its own last.
fn acting_joints(model: &Model, k: usize) -> Vec<usize> {
    let mut lineage = vec![k];
    while let Some(p) = model.bodies[*lineage.last().unwrap_or(&k)].parent {
        lineage.push(p);
    }
    lineage.iter().rev().flat_map(|&b| model.bodies[b].joints.iter().copied()).collect()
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
            let com = self.com_position(frames, k);
            self.add_point_jacobian(frames, Some(k), &com, 1.0, &mut jv);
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

    /// The world position of body `k`'s centre of mass.
    pub fn com_position<T: Real>(&self, frames: &Frames<T>, k: usize) -> V3<T> {
        let b = &self.bodies[k];
        if b.com == [0.0; 3] { frames.body[k].pos } else { frames.body[k].apply(&V3::cst(b.com)) }
    }

    /// The generalized gravity force on the object velocity coordinates at the frames `frames`
    /// (`sum_b m_b J_v,b' g` over the object bodies, `J_v,b` the translational Jacobian of the
    /// centre of mass; N, N m) into `out`.
    pub fn gravity_force_at<T: Real>(&self, frames: &Frames<T>, out: &mut Vec<T>) {
        let n = self.n_v_obj;
        out.clear();
        out.resize(n, T::zero());
        if self.gravity == [0.0; 3] {
            return;
        }
        let g = V3::cst(self.gravity);
        let mut jv = vec![V3::<T>::zero(); self.n_v];
        for (k, b) in self.bodies.iter().enumerate() {
            if b.role != Role::Object {
                continue;
            }
            jv.iter_mut().for_each(|x| *x = V3::zero());
            let com = self.com_position(frames, k);
            self.add_point_jacobian(frames, Some(k), &com, 1.0, &mut jv);
            for r in 0..n {
                out[r] += jv[r].dot(&g) * b.mass;
            }
        }
    }

    /// The generalized object force at `q` (`tau_u_ext`: gravity `tau_g(q)` minus the springs of
    /// elastic joints, `k (q_j - rest_j)`; N, N m) into `out` (`n_v_obj` values), with `frames` the
    /// frames at `q`. Generic over the scalar so that `A` can differentiate it.
    pub fn object_force_at<T: Real>(&self, q: &[T], frames: &Frames<T>, out: &mut Vec<T>) {
        if self.gravity_varies() {
            self.gravity_force_at(frames, out);
        } else {
            out.clear();
            out.extend(self.gravity_force.iter().map(|&g| T::cst(g)));
        }
        for j in self.joints.iter().filter(|j| j.stiffness != 0.0) {
            out[j.v_index] -= (q[j.q_index] - T::cst(j.rest)) * j.stiffness;
        }
    }

    /// Pang et al.'s scale `eps` of the object mass matrix in the cost for time step `h`
    /// (`min(Kp) h^2 / max(diag M_u) / s` at the neutral configuration), or 1 without
    /// `unactuated_mass_scale`.
    pub fn mass_scale(&self, h: f64) -> f64 {
        self.mass_scale_for(&self.mass_matrix, h)
    }

    /// [`Model::mass_scale`] with `max(diag M_u)` taken from the mass matrix `m_u` (row-major,
    /// `n_v_obj` square): the scale at the configuration `m_u` was evaluated at.
    pub fn mass_scale_for<T: Real>(&self, m_u: &[T], h: f64) -> T {
        match self.unactuated_mass_scale {
            Some(s) => {
                let n = self.n_v_obj;
                let mut max_diag = m_u[0];
                for i in 1..n {
                    if m_u[i * n + i].re() > max_diag.re() {
                        max_diag = m_u[i * n + i];
                    }
                }
                let min_kp = self.kp.iter().copied().fold(f64::INFINITY, f64::min);
                T::cst(min_kp * h * h) / max_diag / s
            }
            None => T::cst(1.0),
        }
    }
}
