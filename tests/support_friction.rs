//! `[world] support`: Coulomb friction of planar objects with the table under the plane. A box on
//! an inclined table (in-plane gravity) sticks or slides as Coulomb's law says, in closed form
//! against the frictionless step; a bent elastic rope keeps its shape on a rough table and
//! springs back on a smooth one; the smoothed step tends to the exact one as kappa grows; A and
//! B against finite differences; bad settings are errors.

mod common;

use common::check_gradients;
use contactplan::dynamics::{Simulator, StepRequest};
use contactplan::task::Task;
use proptest::prelude::*;
use std::path::Path;

/// Planar pushing on a table tilted so that gravity pulls the box along +x with `g_plane`
/// (m/s^2), with support friction `support` (TOML, or none).
fn tilted_box(g_plane: f64, support: &str) -> Task {
    let text = contactplan::task::PLANAR_PUSHING
        .replace("gravity = [0.0, 0.0]", &format!("gravity = [{g_plane}, 0.0]"))
        .replace("[contacts]", &format!("[world]\n{support}\n\n[contacts]"));
    Task::parse(&text, "tilted_box").unwrap_or_else(|e| panic!("{e}"))
}

fn rope(support: &str) -> Task {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rope.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("[contacts]", &format!("[world]\n{support}\n\n[contacts]"));
    Task::parse(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"))
}

fn exact_v(task: &Task, q: &[f64], u: &[f64]) -> Vec<f64> {
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let out = sim.step(q, u, &StepRequest::exact()).unwrap();
    assert!(out.status().is_ok(), "{:?}", out.status());
    out.v
}

#[test]
fn a_box_on_an_inclined_table_sticks_or_slides_as_coulomb_says() {
    // Pusher far away: only gravity along the table and the table's friction act on the box.
    let q = [0.0, 0.0, 0.0, -1.5, 1.5];
    let u = [-1.5, 1.5];
    let free = exact_v(&tilted_box(2.0, ""), &q, &u);
    assert!(free[0] > 1e-3, "{free:?}");
    // mu g_s = 0.5 * 2 = 1 < 2: it slides, at half the frictionless speed (the friction impulse
    // h mu m g_s against the gravity impulse h m g_plane in the same quadratic program).
    let slides = exact_v(&tilted_box(2.0, "support = { friction = 0.5, gravity = 2.0 }"), &q, &u);
    assert!((slides[0] / free[0] - 0.5).abs() < 1e-6, "{} vs {}", slides[0], free[0]);
    assert!(slides[1].abs() < 1e-6 * slides[0] && slides[2].abs() < 1e-6 * slides[0], "{slides:?}");
    // mu g_s = 0.5 * 9.81 > 2: it sticks.
    let sticks = exact_v(&tilted_box(2.0, "support = { friction = 0.5 }"), &q, &u);
    assert!(sticks[..3].iter().all(|v| v.abs() < 1e-7), "{sticks:?}");
}

#[test]
fn a_bent_rope_keeps_its_shape_on_a_rough_table_and_springs_back_on_a_smooth_one() {
    // Every hinge bent by 0.1 rad: the springs (0.02 N m/rad) turn only the end links (2e-3 N m),
    // which the table holds on the link's two capsule end centres (half its weight each, about
    // 1 and 4 cm from the hinge): mu m g / 2 (0.01 + 0.04) = 2.45e-3 N m at mu = 0.5.
    let mut q = vec![0.0; 16];
    q[3..12].iter_mut().for_each(|b| *b = 0.1);
    q[12..].copy_from_slice(&[0.15, 0.3, 0.35, 0.3]); // fingers clear of the rope
    let u = q[12..].to_vec();
    let rough = exact_v(&rope("support = { friction = 0.5 }"), &q, &u);
    assert!(rough[..12].iter().all(|v| v.abs() < 1e-6), "{rough:?}");
    let smooth = exact_v(&rope(""), &q, &u);
    assert!(smooth[3..12].iter().any(|v| v.abs() > 1e-2), "{smooth:?}");
    // A smaller friction lets the ends unbend partly: the end hinges move, the middle ones less.
    let slippery = exact_v(&rope("support = { friction = 0.1 }"), &q, &u);
    assert!(slippery[11].abs() > 1e-4, "{slippery:?}");
}

#[test]
fn the_smoothed_step_tends_to_the_exact_one() {
    let task = tilted_box(2.0, "support = { friction = 0.5, gravity = 2.0 }");
    let (q, u) = ([0.0, 0.0, 0.0, -1.5, 1.5], [-1.5, 1.5]);
    let exact = exact_v(&task, &q, &u);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let mut last = f64::INFINITY;
    for kappa in [1e2, 1e4, 1e6] {
        let out =
            sim.step(&q, &u, &StepRequest::smoothed(kappa, contactplan::dynamics::Gradients::None)).unwrap();
        assert!(out.status().is_ok());
        let err = (out.v[0] - exact[0]).abs();
        assert!(err < last, "kappa {kappa}: {err} (before {last})");
        last = err;
    }
    assert!(last < 1e-3 * exact[0].abs(), "{last}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn gradients_with_support_friction_match_finite_differences(
        bends in prop::collection::vec(-0.3f64..0.3, 9),
        fy in 0.03f64..0.06,
        du in prop::collection::vec(-0.02f64..0.02, 4),
    ) {
        // The rope bent, finger 1 touching it from above near link 2: A through J_b(q).
        let task = rope("support = { friction = 0.4 }");
        let mut q = vec![0.0; 16];
        q[3..12].copy_from_slice(&bends);
        q[12..].copy_from_slice(&[0.12, fy, 0.35, 0.3]);
        let u: Vec<f64> = q[12..].iter().zip(&du).map(|(a, b)| a + b).collect();
        check_gradients(&task, &q, &u, 100.0, 1e-4)?;
    }
}

#[test]
fn bad_support_settings_are_errors() {
    let err = |support: &str| {
        let text = contactplan::task::PLANAR_PUSHING
            .replace("[contacts]", &format!("[world]\n{support}\n\n[contacts]"));
        Task::parse(&text, "t").unwrap_err().to_string()
    };
    let e = err("support = { friction = -0.1 }");
    assert!(e.contains("world.support.friction") && e.contains(">= 0"), "{e}");
    let e = err("support = { friction = 0.3, gravity = 0.0 }");
    assert!(e.contains("world.support.gravity"), "{e}");
    let e = err("support = { friction = 0.3, grip = 1.0 }");
    assert!(e.contains("unknown field `grip`"), "{e}");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ball_push_3d.toml");
    let text =
        std::fs::read_to_string(&path).unwrap().replace("[world]", "[world]\nsupport = { friction = 0.3 }");
    let e = Task::parse(&text, "ball").unwrap_err().to_string();
    assert!(e.contains("world.support") && e.contains("planar"), "{e}");
}
