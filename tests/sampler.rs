//! The goal-conditioned contact sampler, the one-step trajectory optimization and the n-best
//! metric.

mod common;

use common::{hand, min_phi, pushing};
use contactplan::dynamics::{Simulator, StepRequest, rollout};
use contactplan::goal::GoalCost;
use contactplan::sampler::{
    self, Admissible, Aggregation, Estimate, GradientEstimator, Inadmissible, Method, Optimizer, Randomized,
    SamplerProblem, SamplerRun, SamplerSettings, Schedule,
};
use contactplan::task::Task;
use contactplan::trajopt::{TrajoptSettings, evaluate, evaluate_all, metric, n_best};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn run(task: &Task, x: &[f64], goal: &GoalCost, s: &SamplerSettings, seed: u64) -> SamplerRun {
    let p = SamplerProblem {
        model: &task.model,
        dynamics: &task.dynamics,
        x,
        goal,
        settings: s,
        trajopt: &task.trajopt,
    };
    sampler::run(&p, seed, false, None).unwrap()
}

fn metrics(task: &Task, x: &[f64], goal: &GoalCost, r: &SamplerRun, n: usize) -> ((f64, f64), (f64, f64)) {
    let full = |qa: &[f64]| x.iter().chain(qa).copied().collect::<Vec<f64>>();
    let fin: Vec<_> = r.samples.iter().map(|s| full(&s.final_q)).collect();
    let ini: Vec<_> = r.samples.iter().map(|s| full(&s.initial)).collect();
    let f = evaluate_all(&task.model, &task.dynamics, goal, &task.trajopt, &fin);
    let i = evaluate_all(&task.model, &task.dynamics, goal, &task.trajopt, &ini);
    (metric(&i, n), metric(&f, n))
}

#[test]
fn analytic_samples_end_at_the_centre_of_the_left_face() {
    // Report Fig. 13: goal [2, 0, 0], kappa 100.
    let t = pushing();
    let x = [0.0, 0.0, 0.0];
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    let s = SamplerSettings { method: Method::Analytic, kappa: 100.0, ..t.sampler.clone() };
    let r = run(&t, &x, &goal, &s, 1);
    for &i in r.best(3) {
        let q = &r.samples[i].final_q;
        assert!((q[0] + 0.6).abs() < 0.03 && q[1].abs() < 0.15, "best sample at {q:?}");
    }
    for &i in r.best(s.best) {
        assert!((r.samples[i].final_q[0] + 0.6).abs() < 0.03, "on the left face: {:?}", r.samples[i].final_q);
    }
    let (initial, fin) = metrics(&t, &x, &goal, &r, s.best);
    assert!(fin.0 < initial.0 && fin.1 < initial.1, "metric improves: {initial:?} -> {fin:?}");
}

#[test]
fn randomized_sampler_improves_the_metric_with_mean_and_min() {
    let t = pushing();
    let x = [0.0, 0.0, 0.0];
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    for aggregation in [Aggregation::Mean, Aggregation::Min] {
        let s = SamplerSettings {
            method: Method::Randomized,
            samples: 30,
            iterations: 60,
            pairs: 50,
            aggregation,
            ..t.sampler.clone()
        };
        let r = run(&t, &x, &goal, &s, 3);
        let (initial, fin) = metrics(&t, &x, &goal, &r, s.best);
        assert!(fin.0 < initial.0, "{aggregation:?}: smoothed metric {initial:?} -> {fin:?}");
        assert!(fin.1 < initial.1, "{aggregation:?}: exact metric {initial:?} -> {fin:?}");
    }
}

#[test]
fn every_returned_configuration_is_admissible() {
    for (t, x, g) in [
        (pushing(), vec![0.0, 0.0, 0.0], vec![-1.5, -1.5, 1.0]),
        (hand(), vec![0.0, 0.35, 0.0], vec![0.0, 0.35, 3.0]),
    ] {
        let goal = t.goal_cost(&g);
        for method in [Method::Analytic, Method::Randomized] {
            let s = SamplerSettings {
                method,
                samples: 12,
                iterations: 40,
                pairs: 20,
                step_size: 0.05,
                ..t.sampler.clone()
            };
            let r = run(&t, &x, &goal, &s, 5);
            let lim = t.model.robot_limits();
            for smp in &r.samples {
                for q in [&smp.initial, &smp.final_q] {
                    assert!(
                        q.iter().zip(&lim).all(|(v, l)| *v >= l[0] && *v <= l[1]),
                        "{q:?} within {lim:?}"
                    );
                    let full: Vec<f64> = x.iter().chain(q.iter()).copied().collect();
                    assert!(min_phi(&t.model, &full) >= 0.0, "{} {method:?}: {q:?} penetrates", t.model.name);
                }
            }
        }
    }
}

#[test]
fn same_seed_same_result_with_one_and_two_threads() {
    let t = pushing();
    let x = [0.0, 0.0, 0.0];
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    for method in [Method::Analytic, Method::Randomized] {
        let s = SamplerSettings { method, samples: 8, iterations: 30, pairs: 20, ..t.sampler.clone() };
        let go = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| run(&t, &x, &goal, &s, 11))
        };
        let (a, b) = (go(1), go(2));
        assert_eq!(a.samples, b.samples, "{method:?}");
        assert_eq!(a.ranking, b.ranking);
        let c = go(2);
        assert_eq!(a.samples, c.samples);
        let other = {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
            pool.install(|| run(&t, &x, &goal, &s, 12))
        };
        assert_ne!(a.samples, other.samples, "another seed gives other samples");
    }
}

#[test]
fn zeroth_order_estimator_agrees_on_average_with_the_surrogate_gradient() {
    // Surrogate E_{v,w}[d(f(x, q + v, q + v + w))] on exact dynamics near the left face.
    let t = pushing();
    let x = [0.0, 0.0, 0.0];
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    let qa = [-0.72, 0.1];
    let s = SamplerSettings {
        method: Method::Randomized,
        sigma_q: 0.1,
        sigma_u: 0.1,
        pairs: 100,
        aggregation: Aggregation::Mean,
        ..t.sampler.clone()
    };
    let mut est = Randomized::new(&t.model, &t.dynamics, &goal, &s);
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let k = 400;
    let mut grads = Vec::new();
    let mut e = Estimate::default();
    for _ in 0..k {
        est.estimate(&x, &qa, 0, 1, &mut rng, &mut e);
        grads.push(e.grad.clone());
    }
    let mean: Vec<f64> = (0..2).map(|c| grads.iter().map(|g| g[c]).sum::<f64>() / k as f64).collect();
    let se: Vec<f64> = (0..2)
        .map(|c| {
            (grads.iter().map(|g| (g[c] - mean[c]).powi(2)).sum::<f64>() / (k - 1) as f64 / k as f64).sqrt()
        })
        .collect();
    // Finite differences of the same surrogate with common random numbers.
    use rand_distr::{Distribution, StandardNormal};
    let n = 40000;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let draws: Vec<[f64; 4]> = (0..n)
        .map(|_| std::array::from_fn(|_| Distribution::<f64>::sample(&StandardNormal, &mut rng) * 0.1))
        .collect();
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let mut out = Default::default();
    let mut surrogate = |q: [f64; 2]| {
        let mut acc = 0.0;
        for d in &draws {
            let qs = [x[0], x[1], x[2], q[0] + d[0], q[1] + d[1]];
            let u = [q[0] + d[0] + d[2], q[1] + d[1] + d[3]];
            acc += goal.cost(&rollout(&mut sim, &qs, &u, 1, &StepRequest::exact(), &mut out).unwrap().q);
        }
        acc / n as f64
    };
    let eps = 0.02;
    let fd = [
        (surrogate([qa[0] + eps, qa[1]]) - surrogate([qa[0] - eps, qa[1]])) / (2.0 * eps),
        (surrogate([qa[0], qa[1] + eps]) - surrogate([qa[0], qa[1] - eps])) / (2.0 * eps),
    ];
    assert!(fd[0] < -1e-3, "moving towards the face lowers the cost: {fd:?}");
    for c in 0..2 {
        let tol = 4.0 * se[c] + 0.05 * fd[c].abs() + 2e-4;
        assert!(
            (mean[c] - fd[c]).abs() < tol,
            "coordinate {c}: estimator {} +- {} vs finite differences {}",
            mean[c],
            se[c],
            fd[c]
        );
    }
}

#[test]
fn hand_samples_finger_configurations_that_rotate_the_ball_towards_pi() {
    let t = hand();
    let x = [0.0, 0.35, 0.0];
    let goal = t.goal_cost(&[0.0, 0.35, std::f64::consts::PI]);
    let s = SamplerSettings { samples: 24, iterations: 150, ..t.sampler.clone() };
    let r = run(&t, &x, &goal, &s, 4);
    let (initial, fin) = metrics(&t, &x, &goal, &r, s.best);
    assert!(fin.0 < initial.0 && fin.1 < initial.1, "metric {initial:?} -> {fin:?}");
    // The best configuration's capped command turns the ball in +theta.
    let best = &r.samples[r.best(1)[0]];
    let q: Vec<f64> = x.iter().chain(&best.final_q).copied().collect();
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let e = evaluate(&mut sim, &q, &goal, &t.trajopt);
    let u: Vec<f64> = best.final_q.iter().zip(&e.u_r).map(|(a, b)| a + b).collect();
    let next = sim.step(&q, &u, &StepRequest::exact()).unwrap();
    assert!(next.q_next[2] > 0.02, "the ball turns towards pi: theta {}", next.q_next[2]);
}

#[test]
fn optimizers_and_schedules_all_descend() {
    let t = pushing();
    let x = [0.0, 0.0, 0.0];
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    for (optimizer, schedule, step_size) in
        [(Optimizer::Gd, Schedule::None, 5.0), (Optimizer::Adam, Schedule::Geometric, 0.01)]
    {
        let s = SamplerSettings {
            samples: 10,
            iterations: 100,
            optimizer,
            schedule,
            step_size,
            kappa_final: 1000.0,
            ..t.sampler.clone()
        };
        let r = run(&t, &x, &goal, &s, 9);
        let improved = r.samples.iter().filter(|s| s.cost < s.initial_cost).count();
        assert!(improved >= 8, "{optimizer:?}/{schedule:?}: {improved} of 10 samples improved");
    }
    let s = SamplerSettings {
        schedule: Schedule::Geometric,
        kappa: 10.0,
        kappa_final: 1000.0,
        sigma_final_scale: 0.1,
        ..Default::default()
    };
    assert_eq!(s.kappa_at(0, 11), 10.0);
    assert!((s.kappa_at(5, 11) - 100.0).abs() < 1e-9 && (s.kappa_at(10, 11) - 1000.0).abs() < 1e-9);
    assert!((s.sigma_scale_at(10, 11) - 0.1).abs() < 1e-12);
}

#[test]
fn samples_without_an_admissible_start_are_counted_not_fatal() {
    let t = pushing();
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    let x = [0.0, 0.0, 0.0];
    // A workspace entirely inside the box grown by the pusher radius: nothing is admissible.
    let none = SamplerSettings {
        samples: 3,
        iterations: 1,
        workspace: Some(vec![[-0.1, 0.1], [-0.1, 0.1]]),
        max_attempts: 50,
        ..t.sampler.clone()
    };
    let r = run(&t, &x, &goal, &none, 1);
    assert_eq!((r.samples.len(), r.no_admissible_start), (0, 3));
    assert!(r.best(5).is_empty() && r.ranking.is_empty());
    // Admissible starts are rare: only pusher_x < -0.6, 1/8 of the workspace; with 3 tries a
    // sample finds none with probability (7/8)^3 = 0.67.
    let rare = SamplerSettings {
        samples: 24,
        iterations: 2,
        workspace: Some(vec![[-0.7, 0.1], [-0.1, 0.1]]),
        max_attempts: 3,
        ..none
    };
    let r = run(&t, &x, &goal, &rare, 2);
    assert!(r.no_admissible_start > 0 && !r.samples.is_empty(), "{} without a start", r.no_admissible_start);
    assert_eq!(r.samples.len() + r.no_admissible_start, 24);
    assert_eq!(r.ranking.len(), r.samples.len());
    for s in &r.samples {
        let q: Vec<f64> = x.iter().chain(&s.initial).copied().collect();
        assert!(min_phi(&t.model, &q) >= 0.0 && s.initial[0] < -0.6, "admissible start {:?}", s.initial);
    }
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let again = one_thread.install(|| run(&t, &x, &goal, &rare, 2));
    assert_eq!(again.samples, r.samples, "the same samples fail whatever the thread count");

    // The command line reports the count.
    let text = contactplan::task::PLANAR_PUSHING.replace(
        "workspace = [[-2.0, 2.0], [-2.0, 2.0]]",
        "workspace = [[-0.7, 0.1], [-0.1, 0.1]]\nmax_attempts = 3",
    );
    assert_ne!(text, contactplan::task::PLANAR_PUSHING);
    let path = std::env::temp_dir().join(format!("contactplan-rare-starts-{}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let out = assert_cmd::Command::cargo_bin("contactplan")
        .unwrap()
        .args([
            "sample",
            "--task",
            path.to_str().unwrap(),
            "--samples",
            "24",
            "--iterations",
            "2",
            "--seed",
            "2",
        ])
        .arg("--json")
        .output()
        .unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["no_admissible_start"], r.no_admissible_start, "same seed, same count");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn the_capped_command_never_exceeds_the_cap_or_the_limits(
        ang in 0.0f64..std::f64::consts::TAU, dist in 0.62f64..1.9, gx in -2.0f64..2.0, gy in -2.0f64..2.0,
        gt in -3.0f64..3.0, u_max in 0.05f64..0.5,
    ) {
        let t = pushing();
        let q = vec![0.0, 0.0, 0.0, (dist * ang.cos() * 1.55).clamp(-3.0, 3.0), (dist * ang.sin() * 1.55).clamp(-3.0, 3.0)];
        prop_assume!(min_phi(&t.model, &q) > 0.0);
        let goal = t.goal_cost(&[gx, gy, gt]);
        let settings = TrajoptSettings { u_max, ..t.trajopt.clone() };
        let mut sim = Simulator::new(&t.model, t.dynamics.clone());
        let e = evaluate(&mut sim, &q, &goal, &settings);
        prop_assert!(e.status.is_ok());
        for (k, u) in e.u_r.iter().enumerate() {
            prop_assert!(u.abs() <= u_max + 1e-12, "u_r = {:?} exceeds {u_max}", e.u_r);
            prop_assert!(q[3 + k] + u >= -3.0 - 1e-12 && q[3 + k] + u <= 3.0 + 1e-12, "within the joint limits");
        }
        // The optimized command is no worse on the linearization than doing nothing (on the true
        // smoothed step it may be: the command is optimal for the linear model only).
        let mut out = contactplan::dynamics::StepOutput::default();
        let lin = contactplan::trajopt::linearize(&mut sim, &q, settings.kappa, &mut out);
        prop_assert!(lin.status.is_ok());
        let bx = lin.b_object(3);
        let pred: Vec<f64> = (0..3).map(|i| lin.c[i] + (0..2).map(|k| bx.at(i, k) * e.u_r[k]).sum::<f64>()).collect();
        let reg = settings.regularization * e.u_r.iter().map(|u| u * u).sum::<f64>();
        prop_assert!(goal.cost(&pred) + reg <= goal.cost(&lin.c[..3]) + 1e-9);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn the_dense_capped_command_equals_clarabels(
        b in prop::collection::vec(-1.0f64..1.0, 12), c in prop::collection::vec(-1.0f64..1.0, 3),
        g in prop::collection::vec(-2.0f64..2.0, 3), qa in prop::collection::vec(-1.0f64..1.0, 4),
        u_max in 0.01f64..1.0, w in prop::collection::vec(0.1f64..2.0, 3),
    ) {
        use contactplan::math::DenseMat;
        use contactplan::trajopt::{capped_command, capped_command_clarabel};
        let goal = GoalCost::scalar(g, w);
        let bx = DenseMat { rows: 3, cols: 4, data: b };
        let limits = vec![[-1.2, 1.2]; 4];
        let d = capped_command(&goal, &c, &bx, &qa, &limits, u_max, 1e-6);
        let r = capped_command_clarabel(&goal, &c, &bx, &qa, &limits, u_max, 1e-6);
        prop_assert!(d.status.is_ok() && r.status.is_ok());
        let cost = |u: &[f64]| {
            let pred: Vec<f64> = (0..3).map(|i| c[i] + (0..4).map(|k| bx.at(i, k) * u[k]).sum::<f64>()).collect();
            goal.cost(&pred) + 1e-6 * u.iter().map(|x| x * x).sum::<f64>()
        };
        for (k, u) in d.u_r.iter().enumerate() {
            prop_assert!(u.abs() <= u_max + 1e-15 && qa[k] + u >= -1.2 - 1e-12 && qa[k] + u <= 1.2 + 1e-12);
        }
        // The dense solver is exact: never worse than Clarabel, and equal to its tolerance (the
        // minimizer itself is ill-determined along directions B cannot see).
        prop_assert!(cost(&d.u_r) <= cost(&r.u_r) + 1e-9, "dense {} vs clarabel {}", cost(&d.u_r), cost(&r.u_r));
        prop_assert!(cost(&r.u_r) - cost(&d.u_r) < 1e-7, "dense {} vs clarabel {}", cost(&d.u_r), cost(&r.u_r));
    }
}

#[test]
fn admissibility_check_names_the_coordinate_or_the_pair() {
    let t = pushing();
    let m = &t.model;
    let mut adm = Admissible::new(m, m.robot_limits(), 0.0);
    let x = [0.0, 0.0, 0.0];
    assert_eq!(
        adm.check(&x, &[-5.0, 0.0]),
        Err(Inadmissible::OutOfBounds { coordinate: 0, value: -5.0, bounds: [-3.0, 3.0] })
    );
    match adm.check(&x, &[-0.55, 0.0]) {
        Err(Inadmissible::Penetrating { pair, phi }) => {
            let p = &m.pairs[pair];
            let names = [m.geometries[p.a].name.as_str(), m.geometries[p.b].name.as_str()];
            assert!(names.contains(&"pusher") && names.contains(&"box"), "{names:?}");
            assert!((phi + 0.05).abs() < 1e-12, "{phi}");
        }
        other => panic!("expected a penetration, got {other:?}"),
    }
    assert_eq!(adm.check(&x, &[-0.61, 0.0]), Ok(()));
    // Touching exactly is within roundoff of 0: a margin of -1e-9 m accepts it.
    assert!(adm.min_phi(&x, &[-0.6, 0.0]).abs() < 1e-15);
    assert_eq!(Admissible::new(m, m.robot_limits(), -1e-9).check(&x, &[-0.6, 0.0]), Ok(()));
    assert!(adm.check(&x, &[f64::NAN, 0.0]).is_err());
    // The robot-object distance: 0.4 m from the left face.
    assert!((adm.object_phi(&x, &[-1.0, 0.0]) - 0.4).abs() < 1e-12);
}

#[test]
fn samples_are_marked_in_contact_by_their_final_distance() {
    let t = pushing();
    let x = [0.0, 0.0, 0.0];
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    let s = SamplerSettings { samples: 16, iterations: 300, ..t.sampler.clone() };
    let r = run(&t, &x, &goal, &s, 1);
    let mut adm = Admissible::new(&t.model, t.model.robot_limits(), 0.0);
    for smp in &r.samples {
        let phi = adm.object_phi(&x, &smp.final_q);
        assert_eq!(smp.signed_distance, phi);
        assert_eq!(smp.in_contact, phi <= s.contact_distance, "{phi}");
    }
    let k = r.samples.iter().filter(|s| s.in_contact).count();
    assert!(k > 0 && k < r.samples.len(), "both kinds occur here: {k} of {}", r.samples.len());
    assert_eq!(r.contact_fraction(), k as f64 / r.samples.len() as f64);
    // A larger contact distance counts at least as many.
    let wide = run(&t, &x, &goal, &SamplerSettings { contact_distance: 10.0, ..s.clone() }, 1);
    assert!(wide.samples.iter().all(|s| s.in_contact));
    let bad = SamplerSettings { contact_distance: 0.0, ..s };
    assert!(bad.validate(2).unwrap_err().to_string().contains("sampler.contact_distance"));
}

#[test]
fn the_metric_of_the_smoothed_best_is_the_metric_of_the_set() {
    // The n-best of a set and of its n best alone agree (what `metric` on `sample`'s output
    // relies on).
    let t = pushing();
    let x = [0.0, 0.0, 0.0];
    let goal = t.goal_cost(&[2.0, 0.0, 0.0]);
    let s = SamplerSettings { samples: 12, iterations: 100, ..t.sampler.clone() };
    let r = run(&t, &x, &goal, &s, 4);
    let full: Vec<Vec<f64>> =
        r.samples.iter().map(|s| x.iter().chain(&s.final_q).copied().collect()).collect();
    let all = evaluate_all(&t.model, &t.dynamics, &goal, &t.trajopt, &full);
    let m = n_best(&all, 5);
    let subset: Vec<Vec<f64>> = m.indices.iter().map(|&i| full[i].clone()).collect();
    let again = n_best(&evaluate_all(&t.model, &t.dynamics, &goal, &t.trajopt, &subset), 5);
    assert_eq!(again.indices, vec![0, 1, 2, 3, 4]);
    assert_eq!((again.smoothed, again.exact), (m.smoothed, m.exact));
    for &i in &m.indices {
        assert!(all.iter().filter(|e| e.cost_smoothed < all[i].cost_smoothed).count() < 5);
    }
}
