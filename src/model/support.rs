//! Support friction of planar objects (`[world] support`): the table's coefficient and load, and
//! the points each object body rests on, fixed by its geometry. The dynamics
//! (`crate::dynamics::support`) turn them into the step's friction terms.

use super::{Model, Role, Shape};

/// Coulomb friction of the objects with the table under a planar task (`[world] support`).
#[derive(Clone, Debug, PartialEq)]
pub struct SupportFriction {
    /// Coefficient of friction (dimensionless, >= 0).
    pub mu: f64,
    /// Gravity normal to the plane (m/s^2, > 0).
    pub gravity: f64,
    /// The support points of every object body with mass, body by body.
    pub points: Vec<SupportPoint>,
}

/// A point a body rests on: its body, the geometry it is on (`None`: the body frame) and its
/// position in that frame, and its share of the body's weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportPoint {
    /// The body (index into `Model::bodies`).
    pub body: usize,
    /// The geometry the point is on (`None`: the body frame).
    pub geometry: Option<usize>,
    /// Its position in that frame (m).
    pub local: [f64; 3],
    /// Its share of the body's weight (the body's shares sum to 1).
    pub share: f64,
}

/// The support points of `model`: for each object body with mass, the end centres of its
/// capsules, the centres of its spheres and the corners of its boxes (in the plane), its weight
/// shared equally; a body without geometry rests on its centre of mass.
pub(super) fn support_points(model: &Model) -> Vec<SupportPoint> {
    let mut out = Vec::new();
    for (b, body) in model.bodies.iter().enumerate() {
        if body.role != Role::Object || body.mass <= 0.0 {
            continue;
        }
        let first = out.len();
        for (g, geom) in model.geometries.iter().enumerate().filter(|(_, g)| g.body == Some(b)) {
            let mut add =
                |local: [f64; 3]| out.push(SupportPoint { body: b, geometry: Some(g), local, share: 0.0 });
            match geom.shape {
                Shape::Sphere { .. } => add([0.0; 3]),
                Shape::Capsule { half_length, .. } => {
                    add([half_length, 0.0, 0.0]);
                    add([-half_length, 0.0, 0.0]);
                }
                Shape::Box { half } => {
                    let finite: Vec<usize> = (0..3).filter(|&k| half[k].is_finite()).collect();
                    let [i, j] = [finite[0], finite[finite.len().min(2) - 1]];
                    for (si, sj) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                        let mut p = [0.0; 3];
                        p[i] = si * half[i];
                        p[j] = sj * half[j];
                        add(p);
                    }
                }
            }
        }
        if out.len() == first {
            out.push(SupportPoint { body: b, geometry: None, local: body.com, share: 0.0 });
        }
        let share = 1.0 / (out.len() - first) as f64;
        out[first..].iter_mut().for_each(|p| p.share = share);
    }
    out
}
