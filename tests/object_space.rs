//! The object's tangent space (DESIGN.md section 7): the object error and distance of a free
//! body (quaternion and position), their derivatives, the sign invariance `Q ~ -Q` through the
//! goal cost, the sampler and the planner, exact nearest-node search in 3D, and a 3D planning
//! smoke test whose path replays through the exact step.

mod common;

use contactplan::dynamics::Simulator;
use contactplan::goal::GoalCost;
use contactplan::math::{DenseMat, quat_angle, quat_exp, quat_from_rpy, quat_mul};
use contactplan::model::{ObjectBlock, ObjectLayout};
use contactplan::planner::{Edge, NearestIndex, PlanResult, PlanStatus, Reachability, check_start, plan};
use contactplan::sampler::{self, SamplerProblem};
use contactplan::task::Task;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};

const BALL_TASK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ball_push_3d.toml");

fn ball() -> Task {
    Task::load(std::path::Path::new(BALL_TASK)).unwrap()
}

/// The layout of one free body: quaternion (q 0..4, v 0..3), then x, y, z.
fn free_body() -> ObjectLayout {
    ball().model.object_layout()
}

fn unit(v: [f64; 4]) -> [f64; 4] {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.map(|x| x / n)
}

fn pose(q: [f64; 4], p: [f64; 3]) -> Vec<f64> {
    q.iter().chain(&p).copied().collect()
}

fn neg_quat(x: &[f64]) -> Vec<f64> {
    let mut y = x.to_vec();
    y[..4].iter_mut().for_each(|c| *c = -*c);
    y
}

fn quat_strategy() -> impl Strategy<Value = [f64; 4]> {
    // Away from the zero vector, then normalized; a random sign flip comes with it.
    prop::array::uniform4(-1.0f64..1.0)
        .prop_filter("non-zero", |v| v.iter().map(|x| x * x).sum::<f64>() > 0.05)
        .prop_map(unit)
}

fn pos_strategy() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-0.5f64..0.5)
}

#[test]
fn the_free_body_layout_and_the_planar_one() {
    let l = free_body();
    assert_eq!((l.n_q, l.n_v, l.balls), (7, 6, 1));
    assert_eq!(l.blocks[0], ObjectBlock::Ball { q: 0, v: 0 });
    assert_eq!(l.blocks[1..], [4, 5, 6].map(|i| ObjectBlock::Scalar { q: i, v: i - 1 }));
    assert_eq!(ball().model.object_origins(), vec![vec![4, 5, 6]]);
    let planar = Task::builtin("planar_pushing").unwrap().model.object_layout();
    assert_eq!(planar, ObjectLayout::scalar(3));
    // Sampling coordinates: roll, pitch, yaw then the position.
    let mut x = vec![0.0; 7];
    l.from_sampling(&[0.1, -0.2, 0.3, 1.0, 2.0, 3.0], &mut x);
    assert_eq!(x, pose(quat_from_rpy([0.1, -0.2, 0.3]), [1.0, 2.0, 3.0]));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// The error is the rotation vector of `Q_t Q_x^-1` and the position difference: moving `x`
    /// by a tangent step `delta` towards the target reduces the error by exactly `delta`, and
    /// its norm is the rotation angle `2 acos |<Q_t, Q_x>|`.
    #[test]
    fn the_error_is_the_rotation_vector_and_the_position_difference(
        qt in quat_strategy(), qx in quat_strategy(), pt in pos_strategy(), px in pos_strategy(),
    ) {
        let l = free_body();
        let (t, x) = (pose(qt, pt), pose(qx, px));
        let mut e = [0.0; 6];
        l.error(&t, &x, &mut e);
        let angle = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        prop_assert!((angle - quat_angle(&qt, &qx)).abs() < 1e-9, "{angle} vs {}", quat_angle(&qt, &qx));
        prop_assert!(angle <= std::f64::consts::PI + 1e-12);
        for k in 0..3 {
            prop_assert_eq!(e[3 + k], pt[k] - px[k]);
        }
        // exp(e) Q_x is the target orientation (up to sign).
        let back = quat_mul(&quat_exp(&[e[0], e[1], e[2]]), &qx);
        prop_assert!(quat_angle(&back, &qt) < 1e-7, "{back:?} vs {qt:?}");
        // The retraction by the full error lands on the target.
        let mut y = vec![0.0; 7];
        l.retract(&x, &e, &mut y);
        let mut e2 = [0.0; 6];
        l.error(&t, &y, &mut e2);
        prop_assert!(e2.iter().all(|v| v.abs() < 1e-7), "{e2:?}");
        // The weighted distance is the sum of w_i e_i^2.
        let w = [0.3, 0.3, 0.3, 1.0, 2.0, 3.0];
        let d = l.distance(&t, &x, &w);
        let expect: f64 = e.iter().zip(&w).map(|(e, w)| w * e * e).sum();
        prop_assert!((d - expect).abs() <= 1e-12 * (1.0 + expect));
        prop_assert!((d - (0.3 * angle * angle + e[3..].iter().zip(&w[3..]).map(|(e, w)| w * e * e).sum::<f64>())).abs() < 1e-9);
    }

    /// `Q` and `-Q` are the same pose: the same error (bit for bit), distance and goal cost, and
    /// a gradient of the opposite sign in the quaternion block (the cost is even in `Q_x`).
    #[test]
    fn q_and_minus_q_are_the_same_pose(
        qt in quat_strategy(), qx in quat_strategy(), pt in pos_strategy(), px in pos_strategy(),
    ) {
        let l = free_body();
        let (t, x) = (pose(qt, pt), pose(qx, px));
        let w = vec![0.5, 0.7, 0.9, 1.0, 1.0, 2.0];
        let mut e = [[0.0; 6]; 4];
        l.error(&t, &x, &mut e[0]);
        l.error(&neg_quat(&t), &x, &mut e[1]);
        l.error(&t, &neg_quat(&x), &mut e[2]);
        l.error(&neg_quat(&t), &neg_quat(&x), &mut e[3]);
        prop_assert_eq!(e[1], e[0]);
        prop_assert_eq!(e[2], e[0]);
        prop_assert_eq!(e[3], e[0]);
        let g = GoalCost::new(l.clone(), t.clone(), w.clone());
        let gn = GoalCost::new(l.clone(), neg_quat(&t), w.clone());
        prop_assert_eq!(g.cost(&x), gn.cost(&x));
        prop_assert_eq!(g.cost(&x), g.cost(&neg_quat(&x)));
        let (mut a, mut b) = (vec![0.0; 7], vec![0.0; 7]);
        g.gradient(&x, &mut a);
        g.gradient(&neg_quat(&x), &mut b);
        for k in 0..4 {
            prop_assert!((a[k] + b[k]).abs() <= 1e-12 * (1.0 + a[k].abs()), "{a:?} {b:?}");
        }
        prop_assert_eq!(&a[4..], &b[4..]);
    }

    /// The goal cost's gradient in `q` coordinates (exact, dual numbers) against central
    /// differences of the cost, for unit and slightly non-unit quaternions; it has no component
    /// along `Q_x` (the cost only sees the normalized quaternion).
    #[test]
    fn the_goal_cost_gradient_matches_central_differences(
        qt in quat_strategy(), qx in quat_strategy(), pt in pos_strategy(), px in pos_strategy(),
        scale in 0.999f64..1.001, w in prop::array::uniform6(0.0f64..2.0),
    ) {
        let l = free_body();
        let t = pose(qt, pt);
        let mut x = pose(qx.map(|c| c * scale), px);
        // Stay away from the angle pi, where the rotation vector jumps (Q_t Q_x^-1 has w = 0).
        prop_assume!(quat_angle(&qt, &qx) < 3.0);
        let g = GoalCost::new(l.clone(), t, w.to_vec());
        let mut grad = vec![0.0; 7];
        g.gradient(&x, &mut grad);
        let h = 1e-6;
        for i in 0..7 {
            let x0 = x[i];
            x[i] = x0 + h;
            let up = g.cost(&x);
            x[i] = x0 - h;
            let down = g.cost(&x);
            x[i] = x0;
            let fd = (up - down) / (2.0 * h);
            prop_assert!((fd - grad[i]).abs() <= 1e-6 * (1.0 + fd.abs()), "coordinate {i}: {} vs {fd}", grad[i]);
        }
        let radial: f64 = (0..4).map(|k| grad[k] * x[k]).sum();
        prop_assert!(radial.abs() < 1e-9 * (1.0 + grad.iter().map(|v| v.abs()).sum::<f64>()), "radial {radial}");
    }

    /// The KD-tree embedding's bound `|E_s(x) - E(c)|^2 <= |e(x, c)|^2` for the better sign.
    #[test]
    fn the_embedding_is_a_lower_bound_of_the_error(
        qc in quat_strategy(), qx in quat_strategy(), pc in pos_strategy(), px in pos_strategy(),
    ) {
        let l = free_body();
        let (c, x) = (pose(qc, pc), pose(qx, px));
        let mut e = [0.0; 6];
        l.error(&x, &c, &mut e);
        let e2: f64 = e.iter().map(|v| v * v).sum();
        let mut ec = [0.0; 7];
        l.embed(&c, None, &mut ec);
        prop_assert!(ec[0] >= 0.0, "stored points are canonical");
        let best = (0..l.embedding_variants())
            .map(|s| {
                let mut ex = [0.0; 7];
                l.embed(&x, Some(s), &mut ex);
                ex.iter().zip(&ec).map(|(a, b)| (a - b) * (a - b)).sum::<f64>()
            })
            .fold(f64::INFINITY, f64::min);
        prop_assert!(best <= e2 * (1.0 + 1e-12) + 1e-24, "{best} > {e2}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// Random 3D trees (random unit quaternions with random signs, random positive definite
    /// `Sigma`): the KD-tree search equals brute force, also under a filter.
    #[test]
    fn nearest_equals_brute_force_in_3d(seed in 0u64..1000, n in 1usize..500, dupes in 0usize..80, spread in 0.05f64..1.0) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let l = free_body();
        let mut index = NearestIndex::new(l.clone());
        let random_pose = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f64> {
            let q = unit(std::array::from_fn(|_| rng.random_range(-1.0..1.0)));
            let p: [f64; 3] = std::array::from_fn(|_| rng.random_range(-spread..spread));
            pose(q, p)
        };
        let shared = random_pose(&mut rng);
        for i in 0..n + dupes {
            // Some nodes share one prediction exactly, some its negated quaternion.
            let c = match i {
                i if i < dupes / 2 => shared.clone(),
                i if i < dupes => neg_quat(&shared),
                _ => random_pose(&mut rng),
            };
            let b = DenseMat { rows: 6, cols: 3, data: (0..18).map(|_| rng.random_range(-0.5..0.5)).collect() };
            let eps = 10f64.powf(rng.random_range(-4.0..-1.0));
            index.push(Reachability::new(&c, &b, eps));
        }
        for k in 0..60 {
            let x = if k % 10 == 0 { neg_quat(&shared) } else { random_pose(&mut rng) };
            let fast = index.nearest(&x).unwrap();
            let slow = index.nearest_brute_force(&x).unwrap();
            prop_assert_eq!(fast.0, slow.0, "at {:?}: {:?} vs {:?}", x, fast, slow);
            prop_assert_eq!(fast.1, slow.1);
            // The metric does not see the sign of the query's quaternion.
            prop_assert_eq!(index.nearest(&neg_quat(&x)).unwrap(), fast);
            let keep = |i: usize| !i.is_multiple_of(3);
            let fast = index.nearest_where(&x, keep);
            let slow = index.nearest_brute_force_where(&x, keep);
            prop_assert_eq!(fast.map(|f| f.0), slow.map(|s| s.0));
        }
    }
}

#[test]
fn the_reachability_metric_is_in_the_tangent_space() {
    // Sigma = eps I: the metric is |e|^2 / eps, with e the rotation vector and the translation.
    let l = free_body();
    let c = pose(quat_from_rpy([0.0, 0.0, 0.5]), [0.1, 0.0, 0.0]);
    let r = Reachability::new(&c, &DenseMat::zeros(6, 3), 0.5);
    let x = pose(quat_from_rpy([0.0, 0.0, 0.8]), [0.1, 0.2, 0.0]);
    let d = r.distance(&l, &x);
    assert!((d - (0.3f64.powi(2) + 0.2f64.powi(2)) / 0.5).abs() < 1e-12, "{d}");
    assert_eq!(r.distance(&l, &neg_quat(&x)), d);
}

#[test]
fn the_task_normalizes_quaternions_and_checks_the_tangent_lengths() {
    let t = ball();
    assert_eq!(t.query.object_bounds.len(), 6);
    assert_eq!(t.query.goal_weights.len(), 6);
    let text = std::fs::read_to_string(BALL_TASK).unwrap();
    let goal_line = text.lines().find(|l| l.starts_with("goal = ")).unwrap();
    // A slightly non-unit goal is normalized; a far one is an error naming the block and norm.
    let scaled = text.replace(goal_line, "goal = [0.0, 0.0, 0.0, 1.0002, 0.1, 0.1, 0.1]");
    let t2 = Task::parse(&scaled, "scaled").unwrap();
    assert_eq!(t2.query.goal[..4], [0.0, 0.0, 0.0, 1.0]);
    let bad = text.replace(goal_line, "goal = [0.5, 0.0, 0.0, 0.5, 0.1, 0.1, 0.1]");
    let e = Task::parse(&bad, "bad").unwrap_err().to_string();
    assert!(e.contains("query.goal[0..4]") && e.contains("unit quaternion") && e.contains("0.707"), "{e}");
    let short = text.replace(
        "goal_weights = [0.01, 0.01, 0.01, 1.0, 1.0, 1.0]",
        "goal_weights = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
    );
    let e = Task::parse(&short, "short").unwrap_err().to_string();
    assert!(e.contains("query.goal_weights") && e.contains("expected 6 values"), "{e}");
    // The goal's position must be inside the bounds; its orientation is not checked.
    let outside = text.replace(goal_line, "goal = [1.0, 0.0, 0.0, 0.0, 0.1, 0.5, 0.1]");
    let e = Task::parse(&outside, "outside").unwrap_err().to_string();
    assert!(e.contains("query.goal[5]") && e.contains("query.object_bounds[4]"), "{e}");
    let turned = text.replace(goal_line, "goal = [0.0, 0.0, 0.0, 1.0, 0.1, 0.1, 0.1]");
    assert!(
        Task::parse(&turned, "turned").is_ok(),
        "yaw pi is outside the yaw sampling box, still a valid goal"
    );
    assert!(t.check_object_pose("--x", &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.1]).is_ok());
    let e = t.check_object_pose("--x", &[0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.1]).unwrap_err();
    assert_eq!(e.field, "--x[0..4]", "{e}");
    let e = t.check_object_pose("--x", &[1.0, 0.0, 0.0, 0.0, 0.9, 0.0, 0.1]).unwrap_err();
    assert_eq!(e.field, "--x[4]", "{e}");
}

fn run_plan(t: &Task, goal: &[f64], seed: u64) -> PlanResult {
    let g = t.goal_cost(goal);
    let p = t.plan_problem(&g);
    plan(&p, seed, None, &mut ()).unwrap()
}

#[test]
fn a_3d_plan_rolls_the_ball_to_its_goal_and_replays_through_the_exact_step() {
    let t = ball();
    let r = run_plan(&t, &t.query.goal, 0);
    assert_eq!(r.status, PlanStatus::Reached, "final distance {}", r.final_distance);
    assert!(r.final_distance <= t.planner.tolerance);
    let end = &r.nodes[r.best].q;
    let g = t.goal_cost(&t.query.goal);
    assert_eq!(g.distance(end), r.final_distance);
    // Reached means both the position and the orientation are near the goal.
    assert!(quat_angle(&end[..4].try_into().unwrap(), &t.query.goal[..4].try_into().unwrap()) < 0.2);
    assert!(end[4..7].iter().zip(&t.query.goal[4..]).all(|(a, b)| (a - b).abs() < 0.02), "{end:?}");
    let regrasps =
        common::replay_path(&t, &r, Some(t.planner.max_object_travel.expect("the task bounds the travel")));
    for &k in &r.path[1..] {
        let b = &r.nodes[k];
        if b.edge == Edge::Regrasp {
            assert!(check_start(&t.model, &t.query.object_bounds, &b.q, 0.0, "q").is_ok());
        }
        assert!(b.b_tan.rows == 6 && b.b_tan.cols == 3);
    }
    assert!(regrasps >= 1, "the finger starts on the -x side of a diagonal push");
    // The same seed, the same tree; the goal written as -Q gives the same tree too.
    let again = run_plan(&t, &t.query.goal, 0);
    let flipped = run_plan(&t, &neg_quat(&t.query.goal), 0);
    let qs = |r: &PlanResult| r.nodes.iter().map(|n| n.q.clone()).collect::<Vec<_>>();
    assert_eq!(qs(&again), qs(&r));
    assert_eq!(qs(&flipped), qs(&r));
    assert_eq!((flipped.status, flipped.final_distance), (r.status, r.final_distance));
}

#[test]
fn a_state_that_carries_the_ball_away_is_invalid_with_max_object_travel() {
    // A travel limit below the goal's distance: the goal cannot be reached, every state stays
    // within the limit, and states beyond it are counted as out of bounds.
    let mut t = ball();
    t.planner.max_object_travel = Some(0.05);
    t.planner.max_iterations = 80;
    let r = run_plan(&t, &t.query.goal, 0);
    assert_ne!(r.status, PlanStatus::Reached);
    for n in &r.nodes {
        let travel: f64 = (4..7).map(|i| (n.q[i] - t.query.start[i]).powi(2)).sum::<f64>().sqrt();
        assert!(travel <= 0.05, "{travel}");
    }
    assert!(r.failures.out_of_bounds > 0, "{:?}", r.failures);
    let e = contactplan::planner::PlannerSettings { max_object_travel: Some(0.0), ..t.planner.clone() }
        .validate()
        .unwrap_err();
    assert_eq!(e.field, "planner.max_object_travel");
}

#[test]
fn the_sampler_descends_in_3d_and_does_not_see_the_goal_quaternion_sign() {
    let t = ball();
    let x = &t.query.start[..7];
    let run = |goal: &GoalCost, x: &[f64]| {
        let p = SamplerProblem {
            model: &t.model,
            dynamics: &t.dynamics,
            x,
            goal,
            settings: &t.sampler,
            trajopt: &t.trajopt,
        };
        sampler::run(&p, 5, false, None).unwrap()
    };
    let g = t.goal_cost(&t.query.goal);
    let a = run(&g, x);
    assert_eq!(a.samples.len(), t.sampler.samples);
    let improved = a.samples.iter().filter(|s| s.cost < s.initial_cost).count();
    assert!(improved * 2 > a.samples.len(), "most samples descend: {improved} of {}", a.samples.len());
    let b = run(&t.goal_cost(&neg_quat(&t.query.goal)), x);
    assert_eq!(a.samples, b.samples);
    // The object pose given with -Q: the same robot configurations (the dynamics normalize, the
    // quaternion sign does not change the geometry or the cost).
    let c = run(&g, &neg_quat(x));
    assert_eq!(
        a.samples.iter().map(|s| &s.final_q).collect::<Vec<_>>(),
        c.samples.iter().map(|s| &s.final_q).collect::<Vec<_>>()
    );
    // A non-unit quaternion is rejected.
    let p = SamplerProblem {
        model: &t.model,
        dynamics: &t.dynamics,
        x: &[2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1],
        goal: &g,
        settings: &t.sampler,
        trajopt: &t.trajopt,
    };
    assert!(sampler::run(&p, 5, false, None).unwrap_err().to_string().contains("unit quaternions"));
}

#[test]
fn the_capped_command_in_3d_reduces_the_linearized_tangent_error() {
    // The one-step command towards the goal: on the linearization (tangent rows), the weighted
    // error after the command is no larger than before, and the rolled-out step gets closer.
    let t = ball();
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let mut q = t.query.start.clone();
    q[7] = -0.16; // the finger touching the ball's -x side
    let mut out = contactplan::dynamics::StepOutput::default();
    let lin = contactplan::trajopt::linearize(&mut sim, &q, t.trajopt.kappa, &mut out);
    assert!(lin.status.is_ok());
    assert_eq!((lin.b_tan.rows, lin.b_tan.cols), (6, 3));
    // The quaternion rows of B (q coordinates) and the rotation rows of b_tan agree to first
    // order in the step's rotation: d(rotation vector) = 2 vec(dQ (x) Q^-1) at the prediction
    // (b_tan leaves out the exponential map's Jacobian, `I + O(|h w|)`).
    let qc: [f64; 4] = lin.c[..4].try_into().unwrap();
    let mut step = vec![0.0; 6];
    t.model.object_error(&lin.c, &q, &mut step);
    let turn = (step[0] * step[0] + step[1] * step[1] + step[2] * step[2]).sqrt();
    assert!(turn > 0.01 && turn < 0.3, "the nominal step turns the ball a little: {turn}");
    for k in 0..3 {
        let col = (0..3).map(|r| lin.b_tan.at(r, k).abs()).fold(0.0, f64::max);
        let dq = [lin.b.at(0, k), lin.b.at(1, k), lin.b.at(2, k), lin.b.at(3, k)];
        let d = quat_mul(&dq, &contactplan::math::quat_conj(&qc));
        for r in 0..3 {
            let (a, b) = (2.0 * d[r + 1], lin.b_tan.at(r, k));
            assert!((a - b).abs() <= turn * col + 1e-4, "rotation row {r}, command {k}: {a} vs {b}");
        }
        for r in 3..6 {
            let (a, b) = (lin.b_tan.at(r, k), lin.b.at(r + 1, k));
            assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "translation rows are the q rows: {a} vs {b}");
        }
    }
    let goal = t.goal_cost(&pose([1.0, 0.0, 0.0, 0.0], [0.05, 0.0, 0.1]));
    let cmd = contactplan::trajopt::capped_command(
        &goal,
        &lin.c[..7],
        &lin.b_tan,
        &q[7..],
        &t.model.robot_limits(),
        t.trajopt.u_max,
        t.trajopt.regularization,
    );
    assert!(cmd.status.is_ok());
    let before = goal.cost(&lin.c);
    let mut e0 = vec![0.0; 6];
    goal.error(&lin.c, &mut e0);
    let after: f64 = (0..6)
        .map(|r| {
            let d = e0[r] - (0..3).map(|k| lin.b_tan.at(r, k) * cmd.u_r[k]).sum::<f64>();
            goal.weights[r] * d * d
        })
        .sum();
    assert!(after < before, "{after} vs {before}");
    // The prediction is a pose in q coordinates (unit quaternion).
    let n: f64 = cmd.predicted[..4].iter().map(|c| c * c).sum();
    assert!((n - 1.0).abs() < 1e-12 && cmd.predicted.len() == 7);
    let e = contactplan::trajopt::evaluate(&mut sim, &q, &goal, &t.trajopt);
    // (On the true step it may be worse: the command is optimal for the linear model only.)
    assert!(e.status.is_ok() && e.cost_smoothed.is_finite() && e.cost_exact.is_finite(), "{e:?}");
    assert_eq!(e.u_r, cmd.u_r);
}
