//! The global planner: exact nearest-node search, determinism, replayable paths, statuses.

mod common;

use common::{hand, pushing};
use contactplan::dynamics::{Simulator, StepRequest};
use contactplan::math::DenseMat;
use contactplan::planner::{
    Edge, NearestIndex, NearestMetric, PACKING_RADIUS, PACKING_SAMPLES, PlanProblem, PlanResult, PlanStatus,
    PlannerSettings, Reachability, RegraspMode, check_start, packing_metric, packing_ratio, plan,
};
use contactplan::task::Task;
use proptest::prelude::*;
use rand::SeedableRng;
use std::sync::atomic::AtomicBool;

fn run(
    task: &Task,
    settings: &PlannerSettings,
    goal: &[f64],
    seed: u64,
    interrupt: Option<&AtomicBool>,
) -> PlanResult {
    let g = task.goal_cost(goal);
    let p = PlanProblem { settings, ..task.plan_problem(&g) };
    plan(&p, seed, interrupt, &mut ()).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    #[test]
    fn kd_tree_nearest_equals_brute_force(seed in 0u64..1000, n in 1usize..600, dupes in 0usize..80) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut index = NearestIndex::new(contactplan::model::ObjectLayout::scalar(3));
        let shared: Vec<f64> = vec![0.1, -0.2, 0.3];
        for i in 0..n + dupes {
            // Some nodes share one prediction exactly (more than a KD-tree bucket holds).
            let c: Vec<f64> = if i < dupes { shared.clone() } else { (0..3).map(|_| rng.random_range(-2.0..2.0)).collect() };
            let b = DenseMat { rows: 3, cols: 2, data: (0..6).map(|_| rng.random_range(-0.5..0.5)).collect() };
            index.push(Reachability::new(&c, &b, 1e-2));
        }
        for _ in 0..50 {
            let x: Vec<f64> = (0..3).map(|_| rng.random_range(-2.5..2.5)).collect();
            let fast = index.nearest(&x).unwrap();
            let slow = index.nearest_brute_force(&x).unwrap();
            prop_assert_eq!(fast.0, slow.0, "at {:?}: {:?} vs {:?}", x, fast, slow);
            prop_assert_eq!(fast.1, slow.1);
            let keep = |i: usize| !i.is_multiple_of(3);
            let fast = index.nearest_where(&x, keep);
            let slow = index.nearest_brute_force_where(&x, keep);
            prop_assert_eq!(fast.map(|f| f.0), slow.map(|s| s.0));
        }
    }
}

#[test]
fn a_deterministic_plan_reaches_its_goal_and_the_same_seed_gives_the_same_path() {
    let t = pushing();
    let s = t.planner.clone();
    let a = run(&t, &s, &[0.0, -1.0, 0.0], 3, None);
    assert_eq!(a.status, PlanStatus::Reached);
    assert!(a.final_distance <= s.tolerance);
    let b = run(&t, &s, &[0.0, -1.0, 0.0], 3, None);
    let qa: Vec<&Vec<f64>> = a.path.iter().map(|&i| &a.nodes[i].q).collect();
    let qb: Vec<&Vec<f64>> = b.path.iter().map(|&i| &b.nodes[i].q).collect();
    assert_eq!(qa, qb);
    assert_eq!(a.nodes.len(), b.nodes.len());
    let other = run(&t, &s, &[0.0, -1.0, 0.0], 4, None);
    assert_ne!(other.nodes.len(), 0);
    // Thread count does not matter (the regrasp sampler runs in parallel).
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let c = pool.install(|| run(&t, &s, &[0.0, -1.0, 0.0], 3, None));
    assert_eq!(c.path, a.path);
    assert_eq!(
        c.nodes.iter().map(|n| n.q.clone()).collect::<Vec<_>>(),
        a.nodes.iter().map(|n| n.q.clone()).collect::<Vec<_>>()
    );
}

#[test]
fn every_path_step_replays_through_the_dynamics() {
    for (t, goal) in [(pushing(), vec![-1.5, -1.5, 1.0]), (pushing(), vec![0.0, -1.0, 0.0])] {
        let r = run(&t, &t.planner, &goal, 1, None);
        assert_eq!(r.status, PlanStatus::Reached);
        let regrasps = common::replay_path(&t, &r, None);
        for &i in &r.path {
            if matches!(r.nodes[i].edge, Edge::Regrasp) {
                assert!(
                    check_start(&t.model, &t.query.object_bounds, &r.nodes[i].q, 0.0, "q").is_ok(),
                    "regrasp configurations are admissible"
                );
            }
        }
        assert!(regrasps >= 1, "the pusher starts on the wrong side: the path regrasps");
    }
}

#[test]
fn limits_interrupts_and_invalid_starts_are_statuses() {
    let t = pushing();
    let goal = [-1.5, -1.5, 1.0];
    let s = PlannerSettings { max_iterations: 5, ..t.planner.clone() };
    assert_eq!(run(&t, &s, &goal, 0, None).status, PlanStatus::IterationLimit);
    let s = PlannerSettings { max_nodes: 6, ..t.planner.clone() };
    let r = run(&t, &s, &goal, 0, None);
    assert_eq!(r.status, PlanStatus::NodeLimit);
    assert!(r.nodes.len() >= 6);
    let s = PlannerSettings { time_limit: Some(1e-6), ..t.planner.clone() };
    assert_eq!(run(&t, &s, &goal, 0, None).status, PlanStatus::TimeLimit);
    let stop = AtomicBool::new(true);
    let r = run(&t, &t.planner, &goal, 0, Some(&stop));
    assert_eq!(r.status, PlanStatus::Interrupted);
    assert_eq!(r.path, vec![0], "the root is always there");
    let mut bad = t.clone();
    bad.query.start = vec![0.0, 0.0, 0.0, -0.55, 0.0]; // the pusher inside the box
    let r = run(&bad, &t.planner, &goal, 0, None);
    assert_eq!(r.status, PlanStatus::InvalidStart);
    assert!(r.nodes.is_empty());
}

#[test]
fn goal_conditioned_regrasps_need_fewer_nodes_than_random_and_none() {
    // A smaller version of the 20-seed comparison in the issue note: 6 seeds, the 1 m push.
    let t = pushing();
    let median = |mode: RegraspMode| {
        let s = PlannerSettings { regrasp: mode, ..t.planner.clone() };
        let mut n: Vec<usize> = (0..6)
            .map(|seed| {
                let r = run(&t, &s, &[0.0, -1.0, 0.0], seed, None);
                if r.status == PlanStatus::Reached { r.nodes.len() } else { usize::MAX }
            })
            .collect();
        n.sort();
        n[3]
    };
    let (goal, random, none) =
        (median(RegraspMode::Goal), median(RegraspMode::Random), median(RegraspMode::None));
    assert!(goal < random && goal < none, "median nodes: goal {goal}, random {random}, none {none}");
}

#[test]
fn the_planar_hand_turns_the_ball_to_pi_through_the_same_code() {
    let t = hand();
    let r = run(&t, &t.planner, &t.query.goal.clone(), 19, None);
    assert_eq!(r.status, PlanStatus::Reached, "final distance {}", r.final_distance);
    assert!(r.nodes.len() <= t.planner.max_nodes);
    let end = &r.nodes[*r.path.last().unwrap()].q;
    assert!((end[2] - std::f64::consts::PI).abs() <= t.planner.tolerance, "theta {}", end[2]);
    // Every step replays, and the fingers stay within their joint limits.
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let lim = t.model.robot_limits();
    for w in r.path.windows(2) {
        let (a, b) = (&r.nodes[w[0]], &r.nodes[w[1]]);
        if let Edge::Command(u) = &b.edge {
            assert_eq!(sim.step(&a.q, u, &StepRequest::exact()).unwrap().q_next, b.q);
        }
        assert!(b.q[3..].iter().zip(&lim).all(|(v, l)| *v >= l[0] - 1e-9 && *v <= l[1] + 1e-9));
    }
    assert!(r.regrasps > 0, "turning the ball by pi takes regrasps");
}

#[test]
fn plan_validates_its_problem_and_check_start_names_what_is_wrong() {
    let t = pushing();
    let g = t.goal_cost(&[0.0, -1.0, 0.0]);
    let bad = PlannerSettings { p_goal: 2.0, ..t.planner.clone() };
    let p = PlanProblem { settings: &bad, ..t.plan_problem(&g) };
    let e = plan(&p, 0, None, &mut ()).unwrap_err();
    assert_eq!((e.field.as_str(), e.value.as_str()), ("planner.p_goal", "2.0"), "{e}");
    let short = contactplan::goal::GoalCost::scalar(vec![0.0, -1.0], vec![1.0; 2]);
    let e = plan(&PlanProblem { settings: &t.planner, goal: &short, ..p }, 0, None, &mut ()).unwrap_err();
    assert_eq!(e.field, "goal", "{e}");

    let b = &t.query.object_bounds;
    assert!(check_start(&t.model, b, &t.query.start, 0.0, "start").is_ok());
    let e = check_start(&t.model, b, &[0.0, 0.0, 0.0, -0.55, 0.0], 0.0, "start").unwrap_err();
    assert!(e.reason.contains("penetrates: box - pusher at signed distance -0.05"), "{e}");
    let e = check_start(&t.model, b, &[0.0, 0.0, 0.0, -3.5, 0.0], 0.0, "start").unwrap_err();
    assert!(
        e.field == "start[3]" && e.reason.contains("pusher_x") && e.reason.contains("joint limits"),
        "{e}"
    );
    let e = check_start(&t.model, b, &[0.0, 2.5, 0.0, -0.7, 0.0], 0.0, "start").unwrap_err();
    assert!(e.field == "start[1]" && e.reason.contains("box_y") && e.reason.contains("object bounds"), "{e}");
    let e = check_start(&t.model, b, &[0.0, 0.0, 0.0, -0.7], 0.0, "start").unwrap_err();
    assert!(e.reason.contains("expected 5 values"), "{e}");
}

#[test]
fn the_euclidean_nearest_metric_plans_and_grows_a_different_tree() {
    // Pang et al.'s "global metric" ablation: the nearest node by the weighted object-pose
    // distance instead of the reachability metric.
    let t = pushing();
    let goal = [0.0, -1.0, 0.0];
    let reach = run(&t, &t.planner, &goal, 2, None);
    let s = PlannerSettings { metric: NearestMetric::Euclidean, ..t.planner.clone() };
    let euclid = run(&t, &s, &goal, 2, None);
    assert!(matches!(euclid.status, PlanStatus::Reached | PlanStatus::NodeLimit), "{:?}", euclid.status);
    assert!(euclid.nodes.len() > 1);
    let qs = |r: &PlanResult| r.nodes.iter().map(|n| n.q.clone()).collect::<Vec<_>>();
    assert_ne!(qs(&reach), qs(&euclid), "the metric must change which nodes are extended");
    // Deterministic too.
    assert_eq!(qs(&euclid), qs(&run(&t, &s, &goal, 2, None)));
    // The default is the reachability metric: setting it explicitly changes nothing.
    let explicit = PlannerSettings { metric: NearestMetric::Reachability, ..t.planner.clone() };
    assert_eq!(qs(&reach), qs(&run(&t, &explicit, &goal, 2, None)));
}

#[test]
fn the_packing_ratio_counts_samples_near_nodes_under_the_box_scaled_reachability_metric() {
    let t = pushing();
    let r = run(&t, &t.planner, &[0.0, -1.0, 0.0], 1, None);
    let layout = t.model.object_layout();
    let b = &t.query.object_bounds;
    let eps = t.planner.eps;
    let ratio = |nodes: &[contactplan::planner::Node], radius: f64| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        packing_ratio(nodes, &layout, b, PACKING_SAMPLES, radius, eps, &mut rng)
    };
    let p = ratio(&r.nodes, PACKING_RADIUS);
    assert!((0.0..=1.0).contains(&p));
    // Recomputed by hand with the same draws: Sigma = B B' + eps diag(w^2), w the bound widths.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut covered = 0;
    for _ in 0..PACKING_SAMPLES {
        use rand::RngExt;
        let x: Vec<f64> = b.iter().map(|c| rng.random_range(c[0]..=c[1])).collect();
        let near = |n: &contactplan::planner::Node| {
            let m = packing_metric(n, b, eps);
            let e: Vec<f64> = x.iter().zip(&n.reach.c_u).map(|(a, c)| a - c).collect();
            let bb = &n.b_tan;
            let mut sigma = nalgebra::DMatrix::from_fn(3, 3, |i, j| {
                (0..bb.cols).map(|k| bb.data[i * bb.cols + k] * bb.data[j * bb.cols + k]).sum::<f64>()
            });
            for k in 0..3 {
                sigma[(k, k)] += eps * (b[k][1] - b[k][0]).powi(2);
            }
            let ev = nalgebra::DVector::from_column_slice(&e);
            let d = (ev.transpose() * sigma.try_inverse().unwrap() * &ev)[(0, 0)];
            let dm = m.distance(&layout, &x);
            assert!((d - dm).abs() <= 1e-9 * d.abs().max(1.0), "{d} vs {dm}");
            dm <= PACKING_RADIUS
        };
        if r.nodes.iter().any(near) {
            covered += 1;
        }
    }
    assert_eq!(p, covered as f64 / PACKING_SAMPLES as f64);
    // Monotone in the radius and in the tree: an infinite radius covers everything, the root
    // alone covers no more than the whole tree.
    assert_eq!(ratio(&r.nodes, f64::INFINITY), 1.0);
    assert!(ratio(&r.nodes[..1], PACKING_RADIUS) <= p);
    assert!(ratio(&[], PACKING_RADIUS).is_nan());
}

/// A node of a planar (x, y, theta) object at the prediction `c_u` whose command moves the object
/// by `b` (3 x 1: one actuated coordinate).
fn packing_node(c_u: [f64; 3], b: [f64; 3], eps: f64) -> contactplan::planner::Node {
    let b_tan = DenseMat { rows: 3, cols: 1, data: b.to_vec() };
    contactplan::planner::Node {
        q: c_u.to_vec(),
        parent: None,
        edge: Edge::Root,
        c: c_u.to_vec(),
        b: b_tan.clone(),
        reach: Reachability::new(&c_u, &b_tan, eps),
        b_tan,
        iteration: 0,
        motion: Vec::new(),
    }
}

#[test]
fn the_packing_ratio_of_a_small_tree_on_a_small_task_is_not_1_and_does_not_depend_on_the_scale() {
    let layout = contactplan::model::ObjectLayout::scalar(3);
    let eps = 1e-2;
    // A box 2 cm wide (and 0.1 rad): three nodes in one corner whose commands push along x.
    let bounds = [[0.0, 0.02], [0.0, 0.02], [0.0, 0.1]];
    let nodes: Vec<_> = [[0.0, 0.0, 0.0], [0.002, 0.001, 0.005], [0.001, 0.003, 0.01]]
        .iter()
        .map(|c| packing_node(*c, [0.004, 0.0, 0.0], eps))
        .collect();
    let ratio = |nodes: &[contactplan::planner::Node], bounds: &[[f64; 2]], seed: u64| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        packing_ratio(nodes, &layout, bounds, 2000, PACKING_RADIUS, eps, &mut rng)
    };
    let p = ratio(&nodes, &bounds, 3);
    // The planner's own metric (regularization eps in m^2 and rad^2) puts every sample of the box
    // within the radius of every node: the fixed radius read 1 here.
    {
        use rand::RngExt;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..2000 {
            let x: Vec<f64> = bounds.iter().map(|c| rng.random_range(c[0]..=c[1])).collect();
            assert!(nodes.iter().all(|n| n.reach.distance(&layout, &x) <= PACKING_RADIUS));
        }
    }
    assert!(p < 0.3, "a corner of the box covers {p}");
    assert!(p > 0.0, "the nodes' corner covers {p}");
    // Scaling each object coordinate (bounds, predictions, rows of B) leaves it unchanged; by
    // powers of two the draws scale exactly, so the ratio is identical.
    for s in [[4.0, 4.0, 4.0], [256.0, 0.5, 8.0], [1.0 / 64.0, 2.0, 1.0]] {
        let scaled_bounds: Vec<[f64; 2]> = bounds.iter().zip(s).map(|(b, k)| [b[0] * k, b[1] * k]).collect();
        let scaled: Vec<_> = nodes
            .iter()
            .map(|n| {
                let c = [n.reach.c_u[0] * s[0], n.reach.c_u[1] * s[1], n.reach.c_u[2] * s[2]];
                let b = [n.b_tan.data[0] * s[0], n.b_tan.data[1] * s[1], n.b_tan.data[2] * s[2]];
                packing_node(c, b, eps)
            })
            .collect();
        assert_eq!(ratio(&scaled, &scaled_bounds, 3), p, "scaled by {s:?}");
    }
    // More nodes spread over the box cover more of it.
    let mut spread = nodes.clone();
    for i in 0..5 {
        for j in 0..5 {
            let c = [0.004 * i as f64 + 0.002, 0.004 * j as f64 + 0.002, 0.05];
            spread.push(packing_node(c, [0.004, 0.0, 0.0], eps));
        }
    }
    assert!(ratio(&spread, &bounds, 3) > p);
}
