//! Golden values: reference steps computed independently of this project (Drake geometry,
//! Clarabel exact steps, tightly converged smoothed steps, A by central differences).

use contactplan::dynamics::{Gradients, Simulator, StepRequest};
use contactplan::task::Task;
use serde_json::Value;

fn load(name: &str) -> Value {
    let path = format!("{}/tests/data/{name}_steps.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn vecf(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn matf(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(vecf).collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

struct Errors {
    exact: f64,
    smoothed: f64,
    b: f64,
    a: f64,
}

fn compare(task_name: &str) -> Errors {
    let task = Task::builtin(task_name).unwrap();
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let data = load(task_name);
    let mut e = Errors { exact: 0.0, smoothed: 0.0, b: 0.0, a: 0.0 };
    for (i, st) in data["steps"].as_array().unwrap().iter().enumerate() {
        let q = vecf(&st["q"]);
        let u = vecf(&st["u"]);
        let ex = sim.step(&q, &u, &StepRequest::exact()).unwrap();
        assert!(ex.status().is_ok(), "step {i}: {:?}", ex.status);
        let d = max_abs_diff(&ex.q_next, &vecf(&st["exact"]["q_next"]));
        eprintln!("{task_name} step {i} exact err {d:.2e} iters {}", ex.iterations);
        e.exact = e.exact.max(d);
        for kappa in [10.0, 100.0, 1000.0] {
            let key = format!("smoothed_kappa_{}", kappa as i64);
            let r = &st[&key];
            let out = sim.step(&q, &u, &StepRequest::smoothed(kappa, Gradients::AB)).unwrap();
            assert!(out.status().is_ok(), "step {i} {key}: {:?}", out.status);
            let dq = max_abs_diff(&out.q_next, &vecf(&r["q_next"]));
            let b = out.b.as_ref().unwrap();
            let a = out.a.as_ref().unwrap();
            let rb = matf(&r["B"]);
            let ra = matf(&r["A"]);
            let db = (0..b.rows).map(|k| max_abs_diff(b.row(k), &rb[k])).fold(0.0, f64::max);
            let da = (0..a.rows).map(|k| max_abs_diff(a.row(k), &ra[k])).fold(0.0, f64::max);
            eprintln!("  {key}: q {dq:.2e} B {db:.2e} A {da:.2e} iters {}", out.iterations);
            e.smoothed = e.smoothed.max(dq);
            e.b = e.b.max(db);
            e.a = e.a.max(da);
        }
    }
    e
}

#[test]
fn planar_pushing_matches_reference_steps() {
    let e = compare("planar_pushing");
    assert!(e.exact < 1e-6, "exact {:.2e}", e.exact);
    assert!(e.smoothed < 1e-8, "smoothed {:.2e}", e.smoothed);
    assert!(e.b < 1e-7, "B {:.2e}", e.b);
    // The reference A is a central difference (step 1e-6) of solves converged to about 1e-10,
    // so its entries carry errors up to ~1e-4 (kappa 10) and ~2e-3 (kappa 1000, a stiffer
    // solve); tests/gradients.rs checks A tightly against differences of our own tight solves.
    assert!(e.a < 5e-3, "A {:.2e}", e.a);
}

#[test]
fn planar_hand_matches_reference_steps() {
    let e = compare("planar_hand");
    assert!(e.exact < 1e-6, "exact {:.2e}", e.exact);
    assert!(e.smoothed < 1e-8, "smoothed {:.2e}", e.smoothed);
    assert!(e.b < 1e-7, "B {:.2e}", e.b);
    // The reference A is a central difference (step 1e-6) of solves converged to about 1e-10,
    // so its entries carry errors up to ~1e-4 (kappa 10) and ~2e-3 (kappa 1000, a stiffer
    // solve); tests/gradients.rs checks A tightly against differences of our own tight solves.
    assert!(e.a < 5e-3, "A {:.2e}", e.a);
}

/// The Allegro task (DESIGN section 7): the hand and ball from their SDF files, the icecream
/// cone, the contact detection tolerance; the reference was computed with Drake's geometry,
/// Jacobians and quaternion map.
#[test]
fn allegro_hand_ball_matches_reference_steps() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/allegro_hand_ball.toml");
    let task = Task::load(&path).unwrap();
    let m = &task.model;
    assert_eq!((m.n_q, m.n_v, m.n_a), (23, 22, 16));
    let mut sim = Simulator::new(m, task.dynamics.clone());
    let data = load("allegro_hand_ball");
    let (mut e_exact, mut e_smoothed, mut e_b) = (0.0f64, 0.0f64, 0.0f64);
    for (i, st) in data["steps"].as_array().unwrap().iter().enumerate() {
        let q = vecf(&st["q"]);
        let u = vecf(&st["u"]);
        // The pairs within the tolerance, by body names, with their signed distances.
        let mut cons = contactplan::dynamics::Constraints::<f64>::default();
        cons.build(m, task.dynamics.friction_cone, task.dynamics.n_d, task.dynamics.h, &q);
        let key = |a: &str, b: &str| {
            if a <= b { (a.to_string(), b.to_string()) } else { (b.to_string(), a.to_string()) }
        };
        let mut ours: Vec<(String, String, f64)> = cons
            .contacts
            .iter()
            .map(|c| {
                let p = &m.pairs[c.pair];
                let (a, b) = key(m.geometry_body_name(p.a), m.geometry_body_name(p.b));
                (a, b, c.phi)
            })
            .collect();
        let mut theirs: Vec<(String, String, f64)> = st["pairs_within_tolerance"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let (a, b) = key(p[0].as_str().unwrap(), p[1].as_str().unwrap());
                (a, b, p[2].as_f64().unwrap())
            })
            .collect();
        let order = |x: &(String, String, f64), y: &(String, String, f64)| {
            (&x.0, &x.1).cmp(&(&y.0, &y.1)).then(x.2.total_cmp(&y.2))
        };
        ours.sort_by(order);
        theirs.sort_by(order);
        assert_eq!(ours.len(), theirs.len(), "step {i}: pairs {ours:?} vs {theirs:?}");
        for (o, t) in ours.iter().zip(&theirs) {
            assert_eq!((&o.0, &o.1), (&t.0, &t.1), "step {i}");
            assert!((o.2 - t.2).abs() < 1e-9, "step {i}: {o:?} vs {t:?}");
        }
        let ex = sim.step(&q, &u, &StepRequest::exact()).unwrap();
        assert!(ex.status().is_ok(), "step {i}: {:?}", ex.status);
        let d = max_abs_diff(&ex.q_next, &vecf(&st["exact"]["q_next"]));
        eprintln!("allegro step {i}: {} pairs, exact err {d:.2e} iters {}", ours.len(), ex.iterations);
        e_exact = e_exact.max(d);
        for kappa in [100.0, 1000.0] {
            let key = format!("smoothed_kappa_{}", kappa as i64);
            let r = &st[&key];
            let out = sim.step(&q, &u, &StepRequest::smoothed(kappa, Gradients::B)).unwrap();
            assert!(out.status().is_ok(), "step {i} {key}: {:?}", out.status);
            let dq = max_abs_diff(&out.q_next, &vecf(&r["q_next"]));
            let b = out.b.as_ref().unwrap();
            let rb = matf(&r["B"]);
            let db = (0..b.rows).map(|k| max_abs_diff(b.row(k), &rb[k])).fold(0.0, f64::max);
            eprintln!("  {key}: q {dq:.2e} B {db:.2e} iters {}", out.iterations);
            e_smoothed = e_smoothed.max(dq);
            e_b = e_b.max(db);
        }
    }
    // Targets of issue 7: q+ within 1e-6 (the reference's exact steps are accurate to about
    // 1e-7), B within 1e-4.
    assert!(e_exact < 1e-6, "exact {e_exact:.2e}");
    assert!(e_smoothed < 1e-6, "smoothed {e_smoothed:.2e}");
    assert!(e_b < 1e-4, "B {e_b:.2e}");
}
