//! The second-order simulator against closed forms: free fall, a resting contact, the joint PD's
//! critically damped response, effort limits, momentum and the gyroscopic term of a free body,
//! and bad input.

mod common;

use contactplan::dynamics::{SecondOrder, SecondOrderOutput, SecondOrderSettings};
use contactplan::task::Task;

fn ball_task(edit: impl Fn(String) -> String) -> Task {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ball_push_3d.toml");
    let text = edit(std::fs::read_to_string(path).unwrap());
    Task::parse(&text, "ball_push_3d").unwrap()
}

/// Runs `n` steps from `(q, v)` with the robot reference held at `r`; returns the last output
/// and the states.
fn run(
    sim: &mut SecondOrder,
    q: &[f64],
    v: &[f64],
    r: &[f64],
    n: usize,
) -> (SecondOrderOutput, Vec<Vec<f64>>) {
    let (mut q, mut v) = (q.to_vec(), v.to_vec());
    let mut out = SecondOrderOutput::default();
    let mut states = Vec::new();
    let zero = vec![0.0; r.len()];
    for _ in 0..n {
        sim.step_into(&q, &v, r, &zero, &mut out).unwrap();
        assert!(out.status().is_ok(), "{:?}", out.status);
        q.clone_from(&out.q_next);
        v.clone_from(&out.v_next);
        states.push(q.clone());
    }
    (out, states)
}

/// Out of contact, a ball falls as semi-implicit Euler says: `z_n = z_0 - g dt^2 n (n + 1) / 2`.
#[test]
fn a_free_ball_falls_with_its_true_mass_and_gravity() {
    let t = ball_task(|s| s);
    let mut sim = SecondOrder::new(&t.model, &t.dynamics, SecondOrderSettings::default());
    // The ball 0.5 m above the floor (beyond the contact range), the finger aside.
    let q = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.6, -0.5, 0.0, 0.1];
    let r = [-0.5, 0.0, 0.1];
    let n = 100;
    let (out, _) = run(&mut sim, &q, &[0.0; 9], &r, n);
    let dt = 1e-3;
    let expected = 0.6 - 10.0 * dt * dt * (n * (n + 1)) as f64 / 2.0;
    assert!((out.q_next[6] - expected).abs() < 1e-12, "{} vs {expected}", out.q_next[6]);
    assert!((out.v_next[5] + 10.0 * dt * n as f64).abs() < 1e-12);
    // No quasi-dynamic scaling, no drift sideways, no spin.
    assert!(out.q_next[4].abs() < 1e-15 && out.v_next[..3].iter().all(|w| w.abs() < 1e-15));
}

/// A ball resting on the floor stays: the floor carries its weight (m g = 10 N), and it neither
/// sinks nor bounces.
#[test]
fn a_ball_on_the_floor_rests_with_its_weight_carried() {
    let t = ball_task(|s| s);
    let mut sim = SecondOrder::new(&t.model, &t.dynamics, SecondOrderSettings::default());
    let q = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, -0.5, 0.0, 0.1];
    let (out, states) = run(&mut sim, &q, &[0.0; 9], &[-0.5, 0.0, 0.1], 500);
    let z_range = states
        .iter()
        .map(|s| s[6])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| (a.min(z), b.max(z)));
    assert!(z_range.0 > 0.1 - 1e-6 && z_range.1 < 0.1 + 1e-6, "{z_range:?}");
    let floor: f64 = out.contacts.iter().map(|c| c.force[2].abs()).sum();
    assert!((floor - 10.0).abs() < 1e-6, "floor force {floor}");
}

/// A robot joint under PD with critical damping (zeta = 1) tracks a step of its reference without
/// overshoot and settles; with zeta = 0.2 it overshoots. Both against the implicit-Euler
/// recurrence of `m q'' = Kp (r - q) - Kd q'` computed here.
#[test]
fn the_joint_pd_tracks_as_its_implicit_recurrence_says() {
    let t = ball_task(|s| s);
    for zeta in [1.0, 0.2] {
        let settings = SecondOrderSettings { damping_ratio: zeta, ..Default::default() };
        let mut sim = SecondOrder::new(&t.model, &t.dynamics, settings.clone());
        let q = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.6, -0.5, 0.0, 0.3];
        let r = [-0.4, 0.0, 0.3];
        let (_, states) = run(&mut sim, &q, &[0.0; 9], &r, 1000);
        let (m, kp, dt) = (settings.joint_mass, 100.0, settings.dt);
        let kd = 2.0 * zeta * (kp * m).sqrt();
        assert!((sim.damping()[0] - kd).abs() < 1e-12);
        let (mut x, mut v) = (-0.5, 0.0);
        let mut peak = f64::NEG_INFINITY;
        for s in &states {
            v = (m * v + dt * kp * (r[0] - x)) / (m + dt * kd + dt * dt * kp);
            x += dt * v;
            assert!((s[7] - x).abs() < 1e-12, "zeta {zeta}: {} vs {x}", s[7]);
            peak = peak.max(s[7]);
        }
        if zeta == 1.0 {
            assert!(peak <= r[0] + 1e-9 && (x - r[0]).abs() < 1e-6, "peak {peak}, end {x}");
        } else {
            assert!(peak > r[0] + 0.01, "an underdamped joint overshoots (peak {peak})");
        }
    }
}

/// A joint with an effort limit of 2 N pushes with exactly 2 N: its velocity after one step from
/// rest is `dt tau_max / m`, and the step reports the clamp; without limits it pushes harder.
#[test]
fn effort_limits_clamp_the_joint_force() {
    let t = ball_task(|s| {
        s.replace(
            "limits = [-1.0, 1.0], kp = 100.0 },\n  { name = \"finger_y\"",
            "limits = [-1.0, 1.0], kp = 100.0, effort = 2.0 },\n  { name = \"finger_y\"",
        )
    });
    assert_eq!(t.model.robot_joints()[0].effort, Some(2.0));
    let q = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.6, -0.5, 0.0, 0.3];
    let r = [0.0, 0.0, 0.3];
    for limits in [true, false] {
        let settings = SecondOrderSettings { effort_limits: limits, ..Default::default() };
        let mut sim = SecondOrder::new(&t.model, &t.dynamics, settings.clone());
        let (out, _) = run(&mut sim, &q, &[0.0; 9], &r, 1);
        if limits {
            assert_eq!(out.saturated, 1);
            assert!((out.torque[0] - 2.0).abs() < 1e-12, "{:?}", out.torque);
            assert!((out.v_next[6] - settings.dt * 2.0 / settings.joint_mass).abs() < 1e-12);
        } else {
            assert_eq!(out.saturated, 0);
            assert!(out.torque[0] > 10.0, "{:?}", out.torque);
        }
    }
}

/// A free ball spinning about a non-principal axis, out of contact and without gravity, keeps
/// its world angular momentum `R I R' w` (the gyroscopic term turns `w`): with the term's sign
/// flipped or left out, the momentum would change at first order.
#[test]
fn a_spinning_free_body_keeps_its_angular_momentum() {
    let t = ball_task(|s| {
        s.replace("inertia = [0.004, 0.004, 0.004]", "inertia = [0.002, 0.004, 0.008]")
            .replace("gravity = [0.0, 0.0, -10.0]", "gravity = [0.0, 0.0, 0.0]")
    });
    let mut sim = SecondOrder::new(&t.model, &t.dynamics, SecondOrderSettings::default());
    let q = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.6, -0.5, 0.0, 0.3];
    let w0 = [3.0, 2.0, 1.0];
    let v = [w0[0], w0[1], w0[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let momentum = |q: &[f64], w: &[f64]| -> [f64; 3] {
        let m = contactplan::math::quat_to_rot(&[q[0], q[1], q[2], q[3]]);
        let r = [m.r[0].re(), m.r[1].re(), m.r[2].re()];
        let i = [0.002, 0.004, 0.008];
        // R I R' w
        let wb: Vec<f64> = (0..3).map(|c| (0..3).map(|k| r[k][c] * w[k]).sum()).collect();
        let lb: Vec<f64> = (0..3).map(|c| i[c] * wb[c]).collect();
        [0, 1, 2].map(|k| (0..3).map(|c| r[k][c] * lb[c]).sum())
    };
    let l0 = momentum(&q, &w0);
    let (out, _) = run(&mut sim, &q, &v, &[-0.5, 0.0, 0.3], 200);
    let l1 = momentum(&out.q_next, &out.v_next[..3]);
    let change: f64 = (0..3).map(|k| (l1[k] - l0[k]).powi(2)).sum::<f64>().sqrt();
    let norm: f64 = l0.iter().map(|x| x * x).sum::<f64>().sqrt();
    let turned: f64 = (0..3).map(|k| (out.v_next[k] - w0[k]).powi(2)).sum::<f64>().sqrt();
    assert!(change / norm < 2e-3, "momentum changed by {}", change / norm);
    assert!(turned > 0.05, "the angular velocity turns about the momentum ({turned})");
}

/// Bad settings name their field; bad vectors their argument.
#[test]
fn bad_second_order_input_is_named() {
    let e = Task::parse(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ball_push_3d.toml"),
        )
        .unwrap()
        .replacen("kappa = 100.0\n", "kappa = 100.0\n\n[dynamics.second_order]\ndt = 0.5\n", 1),
        "bad",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("dynamics.second_order.dt") && e.contains("0.5"), "{e}");
    let t = ball_task(|s| s);
    let mut sim = SecondOrder::new(&t.model, &t.dynamics, SecondOrderSettings::default());
    let mut out = SecondOrderOutput::default();
    let q = t.query.start.clone();
    let e = sim.step_into(&q, &[0.0; 8], &[0.0; 3], &[0.0; 3], &mut out).unwrap_err();
    assert_eq!(e.field, "v");
    let e = sim.step_into(&q, &[f64::NAN; 9], &[0.0; 3], &[0.0; 3], &mut out).unwrap_err();
    assert!(e.reason.contains("finite"), "{e}");
    assert_eq!(SecondOrderSettings::default().substeps(0.1), Ok(100));
    assert!(SecondOrderSettings { dt: 0.03, ..Default::default() }.substeps(0.1).is_err());
}
