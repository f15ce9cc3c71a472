//! Representative states of any task, shared by `contactplan bench` and the criterion benchmarks
//! in `tests/benches/`.
//!
//! The three reference tasks (`planar_pushing`, `planar_hand`, `allegro_hand_ball`) have states
//! built from the model, not typed in: a base configuration is moved along one robot coordinate
//! (bisection) until the robot is a small gap away from the object, and the command pushes on into
//! it ([`representative_states`]). Every other task gets states drawn from its sampler's admissible
//! set, seeded ([`drawn_states`]); [`states`] picks between the two.

use crate::dynamics::{Constraints, DynamicsSettings, FrictionCone, Simulator, StepOutput, StepRequest};
use crate::model::{Model, Role};
use crate::sampler::Admissible;
use crate::task::Task;
use crate::text::num;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How many states a task is benchmarked on.
pub const STATES: usize = 8;

/// Where a task's benchmark states came from ([`states`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateSource {
    /// The fixed in-contact states of a reference task ([`representative_states`]).
    Reference,
    /// Drawn from the task's admissible set with this seed ([`drawn_states`]); `in_contact` of
    /// them are within the sampler's `contact_distance` of contact.
    Drawn {
        /// The seed of the draw.
        seed: u64,
        /// How many of the states are in contact.
        in_contact: usize,
    },
}

/// The benchmark states of `task`: a reference task's own ([`representative_states`]), else
/// [`STATES`] states drawn with `seed` ([`drawn_states`]).
pub fn states(task: &Task, seed: u64) -> Result<(Vec<BenchState>, StateSource), String> {
    if has_reference_states(task) {
        return Ok((representative_states(task), StateSource::Reference));
    }
    let (states, in_contact) = drawn_states(task, seed)?;
    Ok((states, StateSource::Drawn { seed, in_contact }))
}

/// Whether `task` is a reference task whose states [`representative_states`] builds: its name and
/// its coordinates are those of `planar_pushing`, `planar_hand` or `allegro_hand_ball`.
pub fn has_reference_states(task: &Task) -> bool {
    let m = &task.model;
    let shape = (m.n_q, m.n_u_obj, m.n_a);
    match m.name.as_str() {
        "planar_pushing" => shape == (5, 3, 2),
        "planar_hand" => shape == (7, 3, 4),
        "allegro_hand_ball" => shape == (23, 7, 16),
        _ => false,
    }
}

/// [`STATES`] states of any task, deterministic in `seed`: the object at its start pose
/// (`query.start`), the robot drawn from the sampler's admissible set (its workspace, `margin`,
/// `max_attempts` and `repair`) within `contact_distance` of contact (anywhere admissible once
/// that fails as often as there are states), and a command that moves every robot coordinate by
/// up to `trajopt.u_max` (uniform, kept within the workspace). A state is kept when the exact step
/// solves it. Returns the states and how many are in contact; an error names the task file when
/// no state is found.
pub fn drawn_states(task: &Task, seed: u64) -> Result<(Vec<BenchState>, usize), String> {
    let m = &task.model;
    // `Task::parse` checked `query.start` (n_q values, a valid object pose).
    let mut x = task.query.start[..m.n_u_obj].to_vec();
    m.object_layout().normalize(&mut x);
    let bounds = task.sampler.bounds(m, &x);
    if let Some(k) = bounds.iter().position(|b| !(b[0].is_finite() && b[1].is_finite() && b[0] <= b[1])) {
        let name = &m.coordinate_names()[m.n_u_obj + k];
        return Err(format!(
            "{}: the sampler's workspace of {name} is [{}, {}]: benchmark states need a finite, non-empty range",
            task.origin,
            num(bounds[k][0]),
            num(bounds[k][1])
        ));
    }
    let s = &task.sampler;
    let mut adm = Admissible::new(m, bounds.clone(), s.margin);
    let mut sim = Simulator::new(m, task.dynamics.clone());
    let mut out = StepOutput::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut states, mut in_contact, mut misses) = (Vec::with_capacity(STATES), 0, 0);
    while states.len() < STATES && misses < 2 * STATES {
        let contact = misses < STATES;
        let Some(q_a) =
            adm.sample_with(&x, &mut rng, s.max_attempts, contact.then_some(s.contact_distance), s.repair)
        else {
            misses += 1;
            continue;
        };
        let u: Vec<f64> = q_a
            .iter()
            .zip(&bounds)
            .map(|(q, b)| (q + task.trajopt.u_max * rng.random_range(-1.0..=1.0)).clamp(b[0], b[1]))
            .collect();
        let q = [&x[..], &q_a].concat();
        if sim.step_into(&q, &u, &StepRequest::exact(), &mut out).is_ok() && out.status().is_ok() {
            states.push(BenchState { q, u });
            in_contact += usize::from(contact);
        } else {
            misses += 1;
        }
    }
    if states.is_empty() {
        return Err(format!(
            "{}: no benchmark state found: no admissible robot configuration (sampler workspace, margin {}) with the object at its start pose that the exact step solves, in {} draws (sampler.max_attempts = {} each)",
            task.origin,
            num(s.margin),
            2 * STATES,
            s.max_attempts
        ));
    }
    Ok((states, in_contact))
}

/// One benchmark state: configuration and command.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchState {
    /// Configuration.
    pub q: Vec<f64>,
    /// Command.
    pub u: Vec<f64>,
}

/// Smallest signed distance between an object geometry and a robot geometry at `q`.
pub fn min_object_robot_phi(model: &Model, q: &[f64]) -> f64 {
    let mut cons = Constraints::<f64>::default();
    cons.build(model, FrictionCone::Pyramid, 2, 1.0, q);
    let is_obj = |g: usize| model.geometries[g].body.is_some_and(|b| model.bodies[b].role == Role::Object);
    cons.contacts
        .iter()
        .filter(|c| {
            let p = &model.pairs[c.pair];
            is_obj(p.a) != is_obj(p.b)
        })
        .map(|c| c.phi)
        .fold(f64::INFINITY, f64::min)
}

/// The benchmark states of a reference task (`planar_pushing`, `planar_hand`,
/// `allegro_hand_ball`): eight states with the robot in or near contact with the object and a
/// command pressing into it (with some sliding).
pub fn representative_states(task: &Task) -> Vec<BenchState> {
    let m = &task.model;
    let gap = 0.005;
    match m.name.as_str() {
        "planar_pushing" => {
            // Box at various poses; the pusher approaches along a line through the box centre
            // offset sideways, and the command goes 0.25 m further with a sideways component.
            let mut out = Vec::new();
            let cases = [
                (0.0, 0.0, 0.0, 0.0),
                (0.0, 0.25, 0.0, 0.1),
                (0.3, -0.2, 1.2, -0.15),
                (-0.2, 0.1, 2.5, 0.0),
                (0.1, 0.0, 3.9, 0.3),
                (0.0, -0.3, 4.7, -0.05),
                (0.2, 0.2, 5.5, 0.2),
                (-0.1, -0.1, 0.8, 0.4),
            ];
            for (i, &(bx, by, dir, side)) in cases.iter().enumerate() {
                let theta = 0.15 * (i as f64) - 0.5;
                let (c, s) = (f64::cos(dir), f64::sin(dir));
                // Approach from distance 1.5 along -dir towards the centre, offset by `side`.
                let start = [bx - 1.5 * c - side * s, by - 1.5 * s + side * c];
                let mut q = vec![bx, by, theta, start[0], start[1]];
                // Parametrize the approach by t in [0, 1.5] along dir: bisect on t.
                let (mut lo, mut hi) = (0.0, 1.5);
                for _ in 0..60 {
                    let t = 0.5 * (lo + hi);
                    q[3] = start[0] + t * c;
                    q[4] = start[1] + t * s;
                    if min_object_robot_phi(m, &q) > gap { lo = t } else { hi = t }
                }
                q[3] = start[0] + lo * c;
                q[4] = start[1] + lo * s;
                let u = vec![
                    q[3] + 0.25 * c - 0.05 * s * side.signum(),
                    q[4] + 0.25 * s + 0.05 * c * side.signum(),
                ];
                out.push(BenchState { q, u });
            }
            out
        }
        "planar_hand" => {
            // Ball held at (0, 0.35) at several angles; each finger's second joint closes until a
            // fingertip is 5 mm from the ball, and the commands close further (one finger more).
            let mut out = Vec::new();
            for i in 0..8 {
                let f = i as f64 / 7.0;
                let mut q = vec![
                    0.02 * (f - 0.5),
                    0.35 + 0.04 * (f - 0.5),
                    3.0 * f,
                    -0.45 - 0.3 * f,
                    0.0,
                    0.45 + 0.3 * (1.0 - f),
                    0.0,
                ];
                // left j2 closes towards negative angles, right j2 towards positive.
                bisect_gap_hand(m, &mut q, 4, 0.0, -2.4, gap);
                bisect_gap_hand(m, &mut q, 6, 0.0, 2.4, gap);
                let u = vec![q[3] + 0.05 * (f - 0.5), q[4] - 0.12, q[5] - 0.05 * (f - 0.5), q[6] + 0.08];
                out.push(BenchState { q, u });
            }
            out
        }
        "allegro_hand_ball" => {
            // The ball held in the hand (the task's start grasp) turned about the vertical to
            // several yaws, every finger joint moved a little (deterministically), and commands
            // that close the fingers by 0.1 rad on their flexion joints and twist the others.
            let start = &task.query.start;
            let mut out = Vec::new();
            for i in 0..8 {
                let mut q = start.clone();
                let yaw = 0.4 * i as f64;
                q[..4].copy_from_slice(&[(0.5 * yaw).cos(), 0.0, 0.0, (0.5 * yaw).sin()]);
                let na = m.n_a;
                let mut u = Vec::with_capacity(na);
                for k in 0..na {
                    let qk = &mut q[m.n_u_obj + k];
                    *qk += 0.03 * (1.7 * i as f64 + k as f64).sin();
                    let close = if k % 4 == 0 { 0.05 * (0.9 * i as f64 + k as f64).cos() } else { 0.1 };
                    u.push(*qk + close);
                }
                out.push(BenchState { q, u });
            }
            out
        }
        _ => Vec::new(),
    }
}

/// Closes a finger joint from `open` towards `closed` until the object-robot gap is `gap` (the
/// gap shrinks monotonically along this range for the reference hand).
fn bisect_gap_hand(m: &Model, q: &mut [f64], k: usize, open: f64, closed: f64, gap: f64) {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let t = 0.5 * (lo + hi);
        q[k] = open + t * (closed - open);
        if min_object_robot_phi(m, q) > gap { lo = t } else { hi = t }
    }
    q[k] = open + lo * (closed - open);
}

/// Settings used by the benchmarks: the task's own.
pub fn settings(task: &Task) -> DynamicsSettings {
    task.dynamics.clone()
}
