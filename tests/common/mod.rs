//! Helpers shared by the integration tests.
#![allow(dead_code)]

use contactplan::dynamics::{Constraints, FrictionCone};
use contactplan::model::Model;
use contactplan::task::Task;

/// The built-in reference tasks.
pub fn pushing() -> Task {
    Task::builtin("planar_pushing").unwrap()
}
pub fn hand() -> Task {
    Task::builtin("planar_hand").unwrap()
}

/// Smallest signed distance over every pair at `q`.
pub fn min_phi(model: &Model, q: &[f64]) -> f64 {
    let mut c = Constraints::<f64>::default();
    c.build(model, FrictionCone::Pyramid, 2, 1.0, q);
    c.contacts.iter().map(|c| c.phi).fold(f64::INFINITY, f64::min)
}

/// Largest absolute entry difference.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}
