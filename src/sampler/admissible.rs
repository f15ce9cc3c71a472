//! The admissible set `A(x)`: robot configurations within the workspace (joint limits) that
//! penetrate neither the object nor the robot itself.

use crate::dynamics::{Constraints, FrictionCone};
use crate::model::{Model, Role};
use rand::{Rng, RngExt};

/// Why a robot configuration is not admissible ([`Admissible::check`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Inadmissible {
    /// Robot coordinate `coordinate` (index into `q_a`) is `value`, outside `bounds`.
    OutOfBounds {
        /// Index into the robot coordinates `q_a`.
        coordinate: usize,
        /// Its value (m or rad).
        value: f64,
        /// The workspace bounds `[lower, upper]` it violates (m or rad).
        bounds: [f64; 2],
    },
    /// Pair `pair` (index into `Model::pairs`) is at signed distance `phi` (m), below the margin.
    Penetrating {
        /// Index into `Model::pairs`.
        pair: usize,
        /// Its signed distance (m, negative when penetrating).
        phi: f64,
    },
}

/// Admissibility checks for one model.
#[derive(Clone, Debug)]
pub struct Admissible<'m> {
    model: &'m Model,
    /// Workspace box of the robot coordinates.
    pub bounds: Vec<[f64; 2]>,
    /// Minimum signed distance (m).
    pub margin: f64,
    cons: Constraints<f64>,
    q: Vec<f64>,
}

impl<'m> Admissible<'m> {
    /// Checks for `model` within `bounds` (one per robot coordinate) with `margin`.
    pub fn new(model: &'m Model, bounds: Vec<[f64; 2]>, margin: f64) -> Self {
        Admissible { model, bounds, margin, cons: Constraints::default(), q: Vec::new() }
    }

    /// Smallest signed distance over every pair with the object at `x` and the robot at `q_a`.
    pub fn min_phi(&mut self, x: &[f64], q_a: &[f64]) -> f64 {
        self.q.clear();
        self.q.extend_from_slice(x);
        self.q.extend_from_slice(q_a);
        self.cons.build(self.model, FrictionCone::Pyramid, 2, 1.0, &self.q);
        self.cons.contacts.iter().map(|c| c.phi).fold(f64::INFINITY, f64::min)
    }

    /// The pair with the smallest signed distance and that distance (m), with the object at `x`
    /// and the robot at `q_a`; `None` when no pair is within the contact detection distance.
    pub fn deepest_pair(&mut self, x: &[f64], q_a: &[f64]) -> Option<(usize, f64)> {
        self.min_phi(x, q_a);
        self.cons.contacts.iter().map(|c| (c.pair, c.phi)).min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Smallest signed distance (m) between a robot geometry and an object geometry, with the
    /// object at `x` and the robot at `q_a`: how far the robot is from touching the object
    /// (`inf` when no such pair is within the contact detection distance).
    pub fn object_phi(&mut self, x: &[f64], q_a: &[f64]) -> f64 {
        self.object_phis(x, q_a).fold(f64::INFINITY, f64::min)
    }

    /// The signed distances (m) of the robot-object contacts within the contact detection
    /// distance, with the object at `x` and the robot at `q_a` (in the contacts' order).
    pub fn object_phis(&mut self, x: &[f64], q_a: &[f64]) -> impl Iterator<Item = f64> + '_ {
        self.robot_object_phis(x, q_a, false)
    }

    /// [`Self::object_phi`] over the robot geometries that a robot joint moves: what a lift-off
    /// can clear (a palm welded to the world, which the object may rest on, cannot move away).
    pub fn movable_object_phi(&mut self, x: &[f64], q_a: &[f64]) -> f64 {
        self.robot_object_phis(x, q_a, true).fold(f64::INFINITY, f64::min)
    }

    /// [`Self::object_phis`] over the robot geometries that a robot joint moves.
    pub fn movable_object_phis(&mut self, x: &[f64], q_a: &[f64]) -> impl Iterator<Item = f64> + '_ {
        self.robot_object_phis(x, q_a, true)
    }

    fn robot_object_phis(&mut self, x: &[f64], q_a: &[f64], movable: bool) -> impl Iterator<Item = f64> + '_ {
        self.min_phi(x, q_a);
        let m = self.model;
        // The role of geometry g's body, `None` for the world and, with `movable`, for robot
        // bodies that no joint moves.
        let role = move |g: usize| {
            m.geometries[g]
                .body
                .filter(|&b| !movable || m.bodies[b].role != Role::Robot || !m.chain(b).is_empty())
                .map(|b| m.bodies[b].role)
        };
        self.cons
            .contacts
            .iter()
            .filter(move |c| {
                let (a, b) = (role(m.pairs[c.pair].a), role(m.pairs[c.pair].b));
                matches!(
                    (a, b),
                    (Some(Role::Object), Some(Role::Robot)) | (Some(Role::Robot), Some(Role::Object))
                )
            })
            .map(|c| c.phi)
    }

    /// Checks that `q_a` is admissible with the object at `x`: every coordinate within the
    /// workspace (the first violation is reported), then every pair at least `margin` apart (the
    /// deepest pair is reported).
    pub fn check(&mut self, x: &[f64], q_a: &[f64]) -> Result<(), Inadmissible> {
        for (k, (v, b)) in q_a.iter().zip(&self.bounds).enumerate() {
            if !(*v >= b[0] && *v <= b[1]) {
                return Err(Inadmissible::OutOfBounds { coordinate: k, value: *v, bounds: *b });
            }
        }
        match self.deepest_pair(x, q_a) {
            Some((pair, phi)) if phi < self.margin => Err(Inadmissible::Penetrating { pair, phi }),
            _ => Ok(()),
        }
    }

    /// Whether `q_a` is inside the workspace.
    pub fn in_bounds(&self, q_a: &[f64]) -> bool {
        q_a.iter().zip(&self.bounds).all(|(q, b)| *q >= b[0] && *q <= b[1])
    }

    /// Whether `q_a` is admissible with the object at `x`.
    pub fn is_admissible(&mut self, x: &[f64], q_a: &[f64]) -> bool {
        self.in_bounds(q_a) && self.min_phi(x, q_a) >= self.margin
    }

    /// A uniform sample of the admissible set by rejection, or `None` after `max_attempts`. With
    /// `contact_distance`, only samples whose smallest signed distance is at most that count (a
    /// configuration in contact).
    pub fn sample<R: Rng>(
        &mut self,
        x: &[f64],
        rng: &mut R,
        max_attempts: usize,
        contact_distance: Option<f64>,
    ) -> Option<Vec<f64>> {
        self.sample_with(x, rng, max_attempts, contact_distance, false)
    }

    /// [`Self::sample`], optionally with repair (`SamplerSettings::repair`): after a draw whose
    /// deepest pair penetrates, only the robot coordinates that move that pair are drawn again
    /// (every coordinate again every 64 attempts, and after a draw that is admissible but not in
    /// contact).
    pub fn sample_with<R: Rng>(
        &mut self,
        x: &[f64],
        rng: &mut R,
        max_attempts: usize,
        contact_distance: Option<f64>,
        repair: bool,
    ) -> Option<Vec<f64>> {
        // An empty box (a workspace relative to an object that has moved beyond the joint
        // limits) has no sample.
        if self.bounds.iter().any(|b| b[0].partial_cmp(&b[1]).is_none_or(|o| o.is_gt())) {
            return None;
        }
        let mut q = vec![0.0; self.bounds.len()];
        let mut redraw: Option<Vec<usize>> = None;
        let nvo = self.model.n_v_obj;
        for attempt in 0..max_attempts {
            match redraw.take() {
                Some(ks) if attempt % 64 != 0 => {
                    for k in ks {
                        let b = self.bounds[k];
                        q[k] = rng.random_range(b[0]..=b[1]);
                    }
                }
                _ => {
                    for (qi, b) in q.iter_mut().zip(&self.bounds) {
                        *qi = rng.random_range(b[0]..=b[1]);
                    }
                }
            }
            match self.deepest_pair(x, &q) {
                Some((pair, phi)) if phi < self.margin => {
                    if repair {
                        let ks: Vec<usize> = self
                            .model
                            .pair_columns(pair)
                            .iter()
                            .filter(|&&c| c >= nvo)
                            .map(|&c| c - nvo)
                            .collect();
                        redraw = (!ks.is_empty()).then_some(ks);
                    }
                }
                deepest => {
                    let phi = deepest.map_or(f64::INFINITY, |d| d.1);
                    if contact_distance.is_none_or(|d| phi <= d) {
                        return Some(q);
                    }
                }
            }
        }
        None
    }

    /// Moves from the admissible `q_a` by `-step`: clipped to the workspace, halved up to
    /// `max_backtracks` times while inadmissible; stays at `q_a` if nothing works. Returns whether
    /// it moved.
    pub fn descend(&mut self, x: &[f64], q_a: &mut [f64], step: &[f64], max_backtracks: usize) -> bool {
        let mut scale = 1.0;
        let mut trial = vec![0.0; q_a.len()];
        for _ in 0..=max_backtracks {
            for i in 0..q_a.len() {
                trial[i] = (q_a[i] - scale * step[i]).clamp(self.bounds[i][0], self.bounds[i][1]);
            }
            if self.min_phi(x, &trial) >= self.margin {
                q_a.copy_from_slice(&trial);
                return true;
            }
            scale *= 0.5;
        }
        false
    }
}
