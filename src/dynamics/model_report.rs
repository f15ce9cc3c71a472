//! What the dynamics sees of a model at one configuration, for `contactplan model`: the
//! coordinates, the bodies, the contact pairs with their signed distances, the object mass matrix
//! (true and as the step's cost scales it) and the object forces (gravity, springs).

use crate::geometry::signed_distance;
use crate::model::{Frames, JointKind, Model, Role};
use serde::Serialize;

/// One coordinate of `q`.
#[derive(Clone, Debug, Serialize)]
pub struct CoordinateReport {
    /// Name.
    pub name: String,
    /// `prismatic`, `revolute` or `quaternion` (one of a ball joint's four).
    pub kind: &'static str,
    /// The body its joint moves.
    pub body: String,
    /// `object` or `robot`.
    pub role: Role,
    /// Limits `[lower, upper]` (m or rad), `null` when unlimited.
    pub limits: Option<[f64; 2]>,
    /// Robot stiffness (N/m or N m/rad); 0 for objects.
    pub kp: f64,
    /// Spring stiffness of an elastic object joint (N/m or N m/rad).
    pub stiffness: f64,
    /// Rest position of the spring (m or rad).
    pub rest: f64,
    /// Damping (N s/m or N m s/rad).
    pub damping: f64,
}

/// One body.
#[derive(Clone, Debug, Serialize)]
pub struct BodyReport {
    /// Name.
    pub name: String,
    /// `object` or `robot`.
    pub role: Role,
    /// Parent body, `null` for the world.
    pub parent: Option<String>,
    /// Mass (kg; 0 for robot links).
    pub mass: f64,
    /// Centre of mass in the body frame (m, 3D).
    pub com: [f64; 3],
    /// Inertia about the centre of mass, body axes (kg m^2, rows).
    pub inertia: [[f64; 3]; 3],
    /// World position of the centre of mass at `q` (m, 3D).
    pub com_world: [f64; 3],
    /// Its collision geometries.
    pub geometries: Vec<String>,
}

/// One contact pair at `q`.
#[derive(Clone, Debug, Serialize)]
pub struct PairReport {
    /// Geometry A.
    pub a: String,
    /// Geometry B.
    pub b: String,
    /// Combined friction coefficient.
    pub mu: f64,
    /// Signed distance at `q` (m; negative in penetration).
    pub phi: f64,
}

/// The model at one configuration.
#[derive(Clone, Debug, Serialize)]
pub struct ModelReport {
    /// Task name.
    pub task: String,
    /// The configuration (`n_q` values).
    pub q: Vec<f64>,
    /// Position coordinates in `q` order.
    pub coordinates: Vec<CoordinateReport>,
    /// Bodies in model order.
    pub bodies: Vec<BodyReport>,
    /// Contact pairs.
    pub pairs: Vec<PairReport>,
    /// The true object mass matrix `M_u(q)` (rows, `n_v_obj` square; kg, kg m, kg m^2).
    pub mass_matrix: Vec<Vec<f64>>,
    /// Pang et al.'s scale `eps` at `q` (1 without `unactuated_mass_scale`).
    pub mass_scale: f64,
    /// The object block of the step's cost, `eps M_u(q) + h^2 K + h D` (rows).
    pub cost_matrix: Vec<Vec<f64>>,
    /// Generalized gravity force on the object velocity coordinates at `q` (N, N m).
    pub gravity_force: Vec<f64>,
    /// Spring forces of the elastic object joints, `-k (q - rest)` (N, N m).
    pub elastic_force: Vec<f64>,
    /// Whether `M_u` and the object forces depend on `q` (evaluated at every step).
    pub varies: [bool; 2],
    /// Support friction (`[world] support`), `None` without.
    pub support: Option<SupportReport>,
}

/// The table's friction of a planar task (`[world] support`).
#[derive(Clone, Debug, Serialize)]
pub struct SupportReport {
    /// Coefficient of friction.
    pub friction: f64,
    /// Gravity normal to the plane (m/s^2).
    pub gravity: f64,
    /// Per supported body: its name, its number of support points and the largest friction
    /// force the table gives it, `mu m g` (N).
    pub bodies: Vec<(String, usize, f64)>,
}

/// The report of `model` at `q` (`n_q` finite values, checked by the caller) for time step `h`.
pub fn model_report(model: &Model, h: f64, q: &[f64]) -> ModelReport {
    let mut frames = Frames::default();
    let mut mass = Vec::new();
    model.object_mass_matrix_at(q, &mut frames, &mut mass);
    let mut gravity = Vec::new();
    model.gravity_force_at(&frames, &mut gravity);
    let mut elastic = vec![0.0; model.n_v_obj];
    for j in model.joints.iter().filter(|j| j.stiffness != 0.0) {
        elastic[j.v_index] = -j.stiffness * (q[j.q_index] - j.rest);
    }
    let n = model.n_v_obj;
    let eps = model.mass_scale_for(&mass, h);
    let mut cost: Vec<f64> = mass.iter().map(|m| eps * m).collect();
    for (i, extra) in super::problem::elastic_diagonal(model, h) {
        cost[i * n + i] += extra;
    }
    let rows = |m: &[f64]| m.chunks(n.max(1)).map(<[f64]>::to_vec).collect();
    ModelReport {
        task: model.name.clone(),
        q: q.to_vec(),
        coordinates: coordinates(model),
        bodies: bodies(model, &frames),
        pairs: pairs(model, &frames),
        mass_matrix: rows(&mass),
        mass_scale: eps,
        cost_matrix: rows(&cost),
        gravity_force: gravity,
        elastic_force: elastic,
        varies: [model.mass_varies(), model.object_force_varies()],
        support: model.support.as_ref().map(|s| SupportReport {
            friction: s.mu,
            gravity: s.gravity,
            bodies: super::support::support_summary(model),
        }),
    }
}

fn coordinates(model: &Model) -> Vec<CoordinateReport> {
    let mut out = Vec::new();
    for j in &model.joints {
        let b = &model.bodies[j.body];
        let kind = match j.kind {
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Revolute { .. } => "revolute",
            JointKind::Ball => "quaternion",
        };
        let limits = j.limits.iter().all(|x| x.is_finite()).then_some(j.limits);
        for name in j.coordinate_names() {
            out.push(CoordinateReport {
                name,
                kind,
                body: b.name.clone(),
                role: b.role,
                limits,
                kp: j.kp,
                stiffness: j.stiffness,
                rest: j.rest,
                damping: j.damping,
            });
        }
    }
    out
}

fn bodies(model: &Model, frames: &Frames<f64>) -> Vec<BodyReport> {
    (0..model.bodies.len())
        .map(|k| {
            let b = &model.bodies[k];
            BodyReport {
                name: b.name.clone(),
                role: b.role,
                parent: b.parent.map(|p| model.bodies[p].name.clone()),
                mass: b.mass,
                com: b.com,
                inertia: b.inertia,
                com_world: model.com_position(frames, k).re(),
                geometries: b.geometries.iter().map(|&g| model.geometries[g].name.clone()).collect(),
            }
        })
        .collect()
}

fn pairs(model: &Model, frames: &Frames<f64>) -> Vec<PairReport> {
    model
        .pairs
        .iter()
        .map(|p| {
            let (ga, gb) = (&model.geometries[p.a], &model.geometries[p.b]);
            let d = signed_distance(
                &ga.shape,
                &model.geometry_pose(frames, p.a),
                &gb.shape,
                &model.geometry_pose(frames, p.b),
                [0.0, 0.0, 1.0],
            );
            PairReport { a: ga.name.clone(), b: gb.name.clone(), mu: p.mu, phi: d.phi }
        })
        .collect()
}
