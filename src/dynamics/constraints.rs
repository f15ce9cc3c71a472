//! The contact constraints of one step, `G v + c >= 0` (pyramid rows) or `C v + c` in a Lorentz
//! cone per contact, evaluated at a configuration. Generic over the scalar: with dual numbers the
//! rows and offsets carry their exact derivatives with respect to `q` (moving normals and witness
//! points included), which the gradient `A` needs.

use super::settings::FrictionCone;
use crate::geometry::signed_distance;
use crate::math::{Real, V3};
use crate::model::{Frames, Model};

/// One active contact.
#[derive(Clone, Copy, Debug)]
pub struct Contact<T> {
    /// Index of the pair in `Model::pairs`.
    pub pair: usize,
    /// Signed distance at the configuration (m).
    pub phi: T,
    /// Unit normal from B to A (world).
    pub normal: V3<T>,
    /// Tangent directions (world): `t1` and, in 3D, `t2`.
    pub tangents: [V3<T>; 2],
    /// Witness point on A (world).
    pub p_a: V3<T>,
    /// Witness point on B (world).
    pub p_b: V3<T>,
    /// Friction coefficient.
    pub mu: f64,
}

/// Constraint rows of one step.
#[derive(Clone, Debug, Default)]
pub struct Constraints<T> {
    /// Number of velocity coordinates.
    pub n_v: usize,
    /// Rows per contact: `n_d` (pyramid) or the cone dimension (icecream).
    pub rows_per_contact: usize,
    /// Whether each contact's rows form a Lorentz cone block (else each row is `>= 0`).
    pub cone: bool,
    /// Active contacts.
    pub contacts: Vec<Contact<T>>,
    /// Row-major `n_rows x n_v` matrix (`G` or `C`).
    pub rows: Vec<T>,
    /// Offsets `c` (`phi / h` on the rows, or `[phi / (mu h), 0, ...]` per cone).
    pub offsets: Vec<T>,
    frames: Frames<T>,
    cols: Vec<V3<T>>,
    dirs: Vec<(V3<T>, f64)>,
}

impl<T: Real> Constraints<T> {
    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.offsets.len()
    }

    /// Evaluates the constraints of `model` at `q` (length `n_q`) for the friction model.
    pub fn build(&mut self, model: &Model, cone: FrictionCone, n_d: usize, h: f64, q: &[T]) {
        let n_v = model.n_v;
        model.frames_into(q, &mut self.frames);
        self.n_v = n_v;
        self.cone = cone == FrictionCone::Icecream;
        let planar_normal = model.plane.normal();
        let n_t = if planar_normal.is_some() { 1 } else { 2 };
        self.rows_per_contact = if self.cone { 1 + n_t } else { n_d };
        self.contacts.clear();
        self.rows.clear();
        self.offsets.clear();
        self.cols.resize(n_v, V3::zero());
        let fallback = model.plane.axes().map(|(a, _)| a).unwrap_or([0.0, 0.0, 1.0]);
        for (ip, pair) in model.pairs.iter().enumerate() {
            let (ga, gb) = (&model.geometries[pair.a], &model.geometries[pair.b]);
            let pa = model.geometry_pose(&self.frames, pair.a);
            let pb = model.geometry_pose(&self.frames, pair.b);
            let sd = signed_distance(&ga.shape, &pa, &gb.shape, &pb, fallback);
            if !sd.phi.re().is_finite() || sd.phi.re() > model.max_distance {
                continue;
            }
            let n = sd.normal;
            let tangents = match planar_normal {
                Some(e3) => [V3::<T>::cst(e3).cross(&n), V3::zero()],
                None => {
                    let a = if n.x.re().abs() < 0.9 {
                        V3::cst([1.0, 0.0, 0.0])
                    } else {
                        V3::cst([0.0, 1.0, 0.0])
                    };
                    let t1 = n.cross(&a);
                    let t1 = t1.scale(T::one() / t1.norm());
                    [t1, n.cross(&t1)]
                }
            };
            for c in self.cols.iter_mut() {
                *c = V3::zero();
            }
            model.add_point_jacobian(&self.frames, ga.body, &sd.p_a, 1.0, &mut self.cols);
            model.add_point_jacobian(&self.frames, gb.body, &sd.p_b, -1.0, &mut self.cols);
            let mu = pair.mu;
            self.dirs.clear();
            let phi_h = sd.phi * (1.0 / h);
            if self.cone {
                self.dirs.push((n.scale(T::cst(1.0 / mu)), 1.0 / mu));
                for t in tangents.iter().take(n_t) {
                    self.dirs.push((*t, 0.0));
                }
            } else if n_t == 1 {
                self.dirs.push((n + tangents[0].scale(T::cst(mu)), 1.0));
                self.dirs.push((n - tangents[0].scale(T::cst(mu)), 1.0));
            } else {
                for j in 0..n_d {
                    let ang = 2.0 * std::f64::consts::PI * j as f64 / n_d as f64;
                    let d = tangents[0] * ang.cos() + tangents[1] * ang.sin();
                    self.dirs.push((n + d.scale(T::cst(mu)), 1.0));
                }
            }
            for (d, off) in &self.dirs {
                for col in &self.cols {
                    self.rows.push(d.dot(col));
                }
                self.offsets.push(phi_h * *off);
            }
            self.contacts.push(Contact {
                pair: ip,
                phi: sd.phi,
                normal: n,
                tangents,
                p_a: sd.p_a,
                p_b: sd.p_b,
                mu,
            });
        }
    }
}
