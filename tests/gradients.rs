//! Every analytic derivative against central finite differences of the smoothed step
//! (argmin-style: proptest over random non-penetrating states of both reference tasks).

mod common;

use common::{check_gradients, hand, min_phi, pushing};
use contactplan::task::Task;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn pushing_a_and_b_match_finite_differences(
        bx in -0.3f64..0.3, by in -0.3f64..0.3, th in -1.0f64..1.0,
        ang in 0.0f64..std::f64::consts::TAU, dist in 0.52f64..1.2,
        du in prop::array::uniform2(-0.4f64..0.4), log_kappa in 1.0f64..3.0,
    ) {
        let task = pushing();
        let q = vec![bx, by, th, bx + dist * ang.cos(), by + dist * ang.sin()];
        prop_assume!(min_phi(&task.model, &q) > 0.01);
        let u = vec![q[3] + du[0], q[4] + du[1]];
        check_gradients(&task, &q, &u, 10f64.powf(log_kappa), 1e-6)?;
    }

    #[test]
    fn hand_a_and_b_match_finite_differences(
        by in -0.05f64..0.05, bz in 0.3f64..0.45, th in -3.0f64..3.0,
        l1 in -1.5f64..-0.1, l2 in -2.3f64..-0.1, r1 in 0.1f64..1.5, r2 in 0.1f64..2.3,
        du in prop::array::uniform4(-0.3f64..0.3), log_kappa in 1.0f64..3.0,
    ) {
        let task = hand();
        let q = vec![by, bz, th, l1, l2, r1, r2];
        prop_assume!(min_phi(&task.model, &q) > 0.01);
        let u = vec![l1 + du[0], l2 + du[1], r1 + du[2], r2 + du[3]];
        check_gradients(&task, &q, &u, 10f64.powf(log_kappa), 1e-6)?;
    }
}

#[test]
fn icecream_gradients_match_finite_differences() {
    // The cone barrier has its own derivative code: check it on the pushing task with the cone.
    let text = contactplan::task::PLANAR_PUSHING
        .replace("friction_cone = \"pyramid\"", "friction_cone = \"icecream\"");
    let task = Task::parse(&text, "icecream").unwrap();
    for (q, u) in [
        (vec![0.0, 0.0, 0.2, -0.62, 0.1], vec![-0.4, 0.2]),
        (vec![0.1, -0.2, -0.4, 0.3, 0.5], vec![0.25, 0.2]),
    ] {
        check_gradients(&task, &q, &u, 100.0, 1e-6).unwrap();
    }
}
