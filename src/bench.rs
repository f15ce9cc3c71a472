//! Representative in-contact states of the reference tasks, shared by `contactplan bench` and the
//! criterion benchmarks in `tests/benches/`.
//!
//! The states are built from the model, not typed in: a base configuration is moved along one
//! robot coordinate (bisection) until the robot is a small gap away from the object, and the
//! command pushes on into it.

use crate::dynamics::{Constraints, DynamicsSettings, FrictionCone};
use crate::model::{Model, Role};
use crate::task::Task;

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
