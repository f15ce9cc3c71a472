//! The contact constraints of one step, `G v + c >= 0` (pyramid rows) or `C v + c` in a Lorentz
//! cone per contact, evaluated at a configuration: the signed distances and contact Jacobians of
//! every active pair, turned into rows by [`Friction`], then the limits of object joints near
//! them (a block of the same shape per limit: `+-v_j + (q_j - bound) / h >= 0`, the other rows
//! of the block zero for the cone, repeated for the pyramid). Generic over the scalar: with dual numbers the
//! rows and offsets carry their exact derivatives with respect to `q` (moving normals and witness
//! points included), which the gradient `A` needs.

use super::friction::Friction;
use super::settings::FrictionCone;
use crate::geometry::signed_distance;
use crate::math::{Pose, Real, V3};
use crate::model::{Frames, JointKind, Model, Role};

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

/// An object joint limit near which a step starts: a constraint block after the contacts'.
#[derive(Clone, Copy, Debug)]
pub struct LimitRow<T> {
    /// Index of the joint in `Model::joints`.
    pub joint: usize,
    /// `+1` for the lower limit (`q_j + h v_j >= lower`), `-1` for the upper one.
    pub side: f64,
    /// Distance from the limit at the configuration, `side (q_j - bound)` (m or rad; negative
    /// beyond it).
    pub gap: T,
}

/// Constraint rows of one step.
#[derive(Clone, Debug, Default)]
pub struct Constraints<T> {
    /// Number of velocity coordinates.
    pub n_v: usize,
    /// The friction model the rows were built for (rows per contact, cone).
    pub friction: Friction,
    /// Active contacts.
    pub contacts: Vec<Contact<T>>,
    /// Active object joint limits (their blocks follow the contacts').
    pub limits: Vec<LimitRow<T>>,
    /// Row-major `n_rows x n_v` matrix (`G` or `C`).
    pub rows: Vec<T>,
    /// Offsets `c` (`phi / h` on the rows, or `[phi / (mu h), 0, ...]` per cone).
    pub offsets: Vec<T>,
    frames: Frames<T>,
    /// World pose of every geometry (computed once per build, shared by its pairs).
    poses: Vec<Pose<T>>,
    cols: Vec<V3<T>>,
}

/// The normal a pair takes when its signed distance gives none (coincident centres): the
/// plane's first axis in planar tasks, `z` in 3D.
pub(super) fn fallback_normal(model: &Model) -> [f64; 3] {
    model.plane.axes().map(|(a, _)| a).unwrap_or([0.0, 0.0, 1.0])
}

impl<T: Real> Constraints<T> {
    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.offsets.len()
    }

    /// Rows per contact.
    pub fn rows_per_contact(&self) -> usize {
        self.friction.rows_per_contact()
    }

    /// Number of constraint blocks (`rows_per_contact` rows each): the contacts, then the limits.
    pub fn n_blocks(&self) -> usize {
        self.contacts.len() + self.limits.len()
    }

    /// The friction coefficient of block `k` (1 for a limit: its rows carry no friction).
    pub fn block_mu(&self, k: usize) -> f64 {
        self.contacts.get(k).map_or(1.0, |c| c.mu)
    }

    /// Whether block `k` starts violated (a penetrating contact, a joint beyond its limit).
    pub fn block_violated(&self, k: usize) -> bool {
        match self.contacts.get(k) {
            Some(c) => c.phi.re() < 0.0,
            None => self.limits[k - self.contacts.len()].gap.re() < 0.0,
        }
    }

    /// The world frames at the `q` of the last [`Constraints::build`].
    pub fn frames(&self) -> &Frames<T> {
        &self.frames
    }

    /// The velocity coordinates block `k`'s rows can involve (sorted).
    pub fn block_columns<'m>(&self, model: &'m Model, k: usize) -> &'m [usize] {
        match self.contacts.get(k) {
            Some(c) => model.pair_columns(c.pair),
            None => std::slice::from_ref(&model.joints[self.limits[k - self.contacts.len()].joint].v_index),
        }
    }

    /// Evaluates the constraints of `model` at `q` (length `n_q`) for the friction model.
    pub fn build(&mut self, model: &Model, cone: FrictionCone, n_d: usize, h: f64, q: &[T]) {
        let n_v = model.n_v;
        model.frames_into(q, &mut self.frames);
        self.n_v = n_v;
        let friction = Friction::new(cone, n_d, model.plane);
        self.friction = friction;
        let rows_per_contact = friction.rows_per_contact();
        self.contacts.clear();
        self.rows.clear();
        self.offsets.clear();
        // Zero once; after each contact only the columns its Jacobian can touch are reset.
        self.cols.clear();
        self.cols.resize(n_v, V3::zero());
        let fallback = fallback_normal(model);
        self.poses.clear();
        self.poses.extend((0..model.geometries.len()).map(|g| model.geometry_pose(&self.frames, g)));
        for (ip, pair) in model.pairs.iter().enumerate() {
            let (ga, gb) = (&model.geometries[pair.a], &model.geometries[pair.b]);
            let sd =
                signed_distance(&ga.shape, &self.poses[pair.a], &gb.shape, &self.poses[pair.b], fallback);
            if !sd.phi.re().is_finite() || sd.phi.re() > model.max_distance {
                continue;
            }
            model.add_point_jacobian(&self.frames, ga.body, &sd.p_a, 1.0, &mut self.cols);
            model.add_point_jacobian(&self.frames, gb.body, &sd.p_b, -1.0, &mut self.cols);
            let n = sd.normal;
            let tangents = friction.tangents(&n);
            let mu = pair.mu;
            let phi_h = sd.phi * (1.0 / h);
            for r in 0..rows_per_contact {
                let row = friction.row(&n, &tangents, mu, r);
                for col in &self.cols {
                    self.rows.push(row.dir.dot(col));
                }
                self.offsets.push(phi_h * row.phi_weight);
            }
            for &j in model.pair_columns(ip) {
                // Component-wise: a whole dual-number vector would be copied from a constant.
                let (c, z) = (&mut self.cols[j], T::zero());
                (c.x, c.y, c.z) = (z, z, z);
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
        self.build_limits(model, h, q);
    }

    /// The blocks of the object joint limits within `model.limit_tolerance` at `q`.
    fn build_limits(&mut self, model: &Model, h: f64, q: &[T]) {
        self.limits.clear();
        if !model.has_object_limits() {
            return;
        }
        let (n_v, per) = (model.n_v, self.friction.rows_per_contact());
        // Nonnegative rows all carry the limit (repeated); a Lorentz block carries it on its
        // first row (`w0 >= |0|`).
        let all_rows = self.friction.constraint_cone() == super::friction::Cone::Nonnegative;
        for (ji, j) in model.joints.iter().enumerate() {
            if model.bodies[j.body].role != Role::Object || j.kind == JointKind::Ball {
                continue;
            }
            for (side, bound) in [(1.0, j.limits[0]), (-1.0, j.limits[1])] {
                let gap = (q[j.q_index] - bound) * side;
                if !bound.is_finite() || gap.re() > model.limit_tolerance {
                    continue;
                }
                for r in 0..per {
                    let live = r == 0 || all_rows;
                    self.rows
                        .extend((0..n_v).map(|c| T::cst(if live && c == j.v_index { side } else { 0.0 })));
                    self.offsets.push(if live { gap * (1.0 / h) } else { T::zero() });
                }
                self.limits.push(LimitRow { joint: ji, side, gap });
            }
        }
    }
}
