//! Physical sanity of the steps, the kappa limit, and the exact solvers against each other.

mod common;

use common::{hand, max_diff, pushing};
use contactplan::dynamics::{DynamicsSettings, ExactSolver, Gradients, Simulator, StepRequest, StepStatus};
use contactplan::task::Task;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn exact(task: &Task, q: &[f64], u: &[f64]) -> Vec<f64> {
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let out = sim.step(q, u, &StepRequest::exact()).unwrap();
    assert_eq!(out.status(), StepStatus::Solved);
    out.q_next
}

fn smoothed(task: &Task, q: &[f64], u: &[f64], kappa: f64) -> Vec<f64> {
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let out = sim.step(q, u, &StepRequest::smoothed(kappa, Gradients::None)).unwrap();
    assert_eq!(out.status(), StepStatus::Solved, "kappa {kappa}");
    out.q_next
}

#[test]
fn face_on_centre_push_moves_the_box_straight() {
    let t = pushing();
    let q = [0.0, 0.0, 0.0, -0.61, 0.0];
    for next in [exact(&t, &q, &[-0.3, 0.0]), smoothed(&t, &q, &[-0.3, 0.0], 100.0)] {
        assert!(next[0] > 0.01, "box moves forward: {next:?}");
        assert!(next[1].abs() < 1e-9 && next[2].abs() < 1e-9, "no sideways motion or rotation: {next:?}");
    }
}

#[test]
fn off_centre_push_rotates_the_box_the_right_way() {
    let t = pushing();
    // Pushing +x on the left face above the centre: torque (-0.5, 0.3) x (F, 0) < 0.
    let above = [0.0, 0.0, 0.0, -0.61, 0.3];
    let below = [0.0, 0.0, 0.0, -0.61, -0.3];
    for (q, sign) in [(above, -1.0), (below, 1.0)] {
        let u = [-0.3, q[4]];
        for next in [exact(&t, &q, &u), smoothed(&t, &q, &u, 100.0)] {
            assert!(next[0] > 0.01);
            assert!(sign * next[2] > 1e-3, "theta {} should have sign {sign}", next[2]);
        }
    }
}

#[test]
fn out_of_reach_exact_leaves_the_box_still_smoothed_moves_it_a_little() {
    let t = pushing();
    let q = [0.0, 0.0, 0.0, -1.2, 0.0];
    let u = [-1.0, 0.0]; // the pusher stops 0.4 m short of the box
    let e = exact(&t, &q, &u);
    assert_eq!(&e[..3], &[0.0, 0.0, 0.0], "exact: box still");
    let s10 = smoothed(&t, &q, &u, 10.0);
    let s100 = smoothed(&t, &q, &u, 100.0);
    let s1000 = smoothed(&t, &q, &u, 1000.0);
    assert!(s100[0] > 1e-6, "smoothed: the box moves a little ({})", s100[0]);
    assert!(
        s10[0] > s100[0] && s100[0] > s1000[0],
        "more for smaller kappa: {} {} {}",
        s10[0],
        s100[0],
        s1000[0]
    );
    assert!(s10[0] < 0.05, "but only a little");
}

#[test]
fn smoothed_step_approaches_the_exact_step_as_kappa_grows() {
    for t in [pushing(), hand()] {
        let states = contactplan::bench::representative_states(&t);
        for s in &states {
            let e = exact(&t, &s.q, &s.u);
            let mut prev = f64::INFINITY;
            for kappa in [1e2, 1e4, 1e6] {
                let d = max_diff(&smoothed(&t, &s.q, &s.u, kappa), &e);
                assert!(
                    d < prev,
                    "{}: distance to exact must shrink with kappa ({d} at {kappa})",
                    t.model.name
                );
                prev = d;
            }
            assert!(prev < 1e-4, "{}: kappa 1e6 within 1e-4 of exact, got {prev:.2e}", t.model.name);
        }
    }
}

#[test]
fn both_tasks_load_and_step_with_the_documented_numbers() {
    let p = pushing();
    assert_eq!(p.model.coordinate_names(), ["box_x", "box_y", "box_theta", "pusher_x", "pusher_y"]);
    assert_eq!(p.model.pairs.len(), 1);
    assert!((p.model.pairs[0].mu - 2.0 / 3.0).abs() < 1e-15);
    assert_eq!(p.model.kp, vec![100.0, 100.0]);
    assert_eq!(p.model.mass_matrix(), vec![5.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.1667]);
    let h = hand();
    assert_eq!(
        h.model.coordinate_names(),
        ["ball_y", "ball_z", "ball_theta", "left_j1", "left_j2", "right_j1", "right_j2"]
    );
    assert_eq!(h.model.kp, vec![50.0, 25.0, 50.0, 25.0]);
    assert_eq!(h.model.mass_matrix(), vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.025]);
    assert!(h.model.pairs.iter().all(|p| (p.mu - 0.8).abs() < 1e-15));
    for t in [p, h] {
        let mut sim = Simulator::new(&t.model, t.dynamics.clone());
        let u = t.query.start[t.model.n_u_obj..].to_vec();
        for req in [StepRequest::exact(), StepRequest::smoothed(100.0, Gradients::AB)] {
            let out = sim.step(&t.query.start, &u, &req).unwrap();
            assert!(out.status().is_ok());
            assert_eq!(out.q_next.len(), t.model.n_q);
        }
    }
}

#[test]
fn hand_fingertips_follow_the_documented_kinematics() {
    // Right finger straight along +y at zero angles; left mirrored; rotations about +x.
    let h = hand();
    let m = &h.model;
    let mut frames = contactplan::model::Frames::default();
    let tip = |frames: &contactplan::model::Frames<f64>, name: &str| {
        let g = m.geometries.iter().position(|g| g.name == name).unwrap();
        m.geometry_pose(frames, g).pos.re()
    };
    m.frames_into(&[0.0; 7], &mut frames);
    let r = tip(&frames, "right_link2/1");
    assert!(max_diff(&r, &[0.0, 0.1 + 0.3 + 0.2, 0.0]) < 1e-15, "{r:?}");
    let l = tip(&frames, "left_link2/1");
    assert!(max_diff(&l, &[0.0, -0.6, 0.0]) < 1e-15, "{l:?}");
    // Right j1 = pi/2 points the finger up (+z); left j1 = -pi/2 too.
    let q = [0.0, 0.0, 0.0, -std::f64::consts::FRAC_PI_2, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    m.frames_into(&q, &mut frames);
    assert!(max_diff(&tip(&frames, "right_link2/1"), &[0.0, 0.1, 0.5]) < 1e-12);
    assert!(max_diff(&tip(&frames, "left_link2/1"), &[0.0, -0.1, 0.5]) < 1e-12);
}

/// A random state and command of the pushing or the hand task: the pusher around the box, the
/// fingers anywhere in their range (penetrations included), commands within 0.4 of the robot.
fn random_case(t: &Task, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let q: Vec<f64> = if t.model.name == "planar_pushing" {
        let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let d: f64 = rng.random_range(0.45..0.9);
        vec![
            rng.random_range(-0.2..0.2),
            rng.random_range(-0.2..0.2),
            rng.random_range(-1.0..1.0),
            d * a.cos(),
            d * a.sin(),
        ]
    } else {
        vec![
            rng.random_range(-0.05..0.05),
            rng.random_range(0.3..0.4),
            rng.random_range(-3.0..3.0),
            rng.random_range(-1.5..0.0),
            rng.random_range(-2.4..0.0),
            rng.random_range(0.0..1.5),
            rng.random_range(0.0..2.4),
        ]
    };
    let u: Vec<f64> = q[t.model.n_u_obj..].iter().map(|x| x + rng.random_range(-0.4..0.4)).collect();
    (q, u)
}

#[test]
fn dense_exact_solver_agrees_with_clarabel_on_random_cases() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for t in [pushing(), hand()] {
        let clarabel = DynamicsSettings { exact_solver: ExactSolver::Clarabel, ..t.dynamics.clone() };
        let mut dense = Simulator::new(&t.model, t.dynamics.clone());
        let mut reference = Simulator::new(&t.model, clarabel);
        let mut constrained = 0;
        let mut infeasible = 0;
        for _ in 0..300 {
            let (q, u) = random_case(&t, &mut rng);
            let a = dense.step(&q, &u, &StepRequest::exact()).unwrap();
            let b = reference.step(&q, &u, &StepRequest::exact()).unwrap();
            if !b.status().is_ok() {
                // Random deep penetrations can leave no feasible velocity: both must say so.
                assert_eq!(a.status(), b.status(), "q = {q:?} u = {u:?}");
                infeasible += 1;
                continue;
            }
            assert!(a.status().is_ok(), "{:?} {:?}", a.status, b.status);
            if a.iterations > 0 {
                constrained += 1;
            }
            assert!(
                max_diff(&a.q_next, &b.q_next) < 1e-7,
                "{}: q = {q:?} u = {u:?}: {:?} vs {:?}",
                t.model.name,
                a.q_next,
                b.q_next
            );
        }
        assert!(constrained > 50, "the random cases must exercise the interior point ({constrained})");
        assert!(infeasible < 100, "most random cases are feasible ({infeasible})");
    }
}

/// The fast exact step (contact subsets, looser tolerance; what the refinement's optimization
/// rolls out) lands where the exact step does, with the same status and contact forces.
#[test]
fn the_fast_exact_step_agrees_with_the_exact_step() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let exact = StepRequest { contacts: true, ..StepRequest::exact() };
    let fast = StepRequest { fast: true, ..exact };
    for t in [pushing(), hand()] {
        let mut sim = Simulator::new(&t.model, t.dynamics.clone());
        let (mut constrained, mut differ) = (0, 0);
        for _ in 0..300 {
            let (q, u) = random_case(&t, &mut rng);
            let a = sim.step(&q, &u, &exact).unwrap();
            let b = sim.step(&q, &u, &fast).unwrap();
            assert_eq!(a.status(), b.status(), "{}: q = {q:?} u = {u:?}", t.model.name);
            if !a.status().is_ok() {
                continue;
            }
            constrained += usize::from(a.iterations > 0);
            differ += usize::from(a.q_next != b.q_next);
            let what = format!("{}: q = {q:?} u = {u:?}", t.model.name);
            assert!(max_diff(&a.q_next, &b.q_next) < 1e-7, "{what}: {:?} vs {:?}", a.q_next, b.q_next);
            assert_eq!(a.contacts.len(), b.contacts.len(), "{what}");
            for (ca, cb) in a.contacts.iter().zip(&b.contacts) {
                assert!(
                    max_diff(&ca.force, &cb.force) < 1e-4 * (1.0 + max_diff(&ca.force, &[0.0; 3])),
                    "{what}"
                );
            }
        }
        assert!(constrained > 50, "{}: the cases must exercise the contacts ({constrained})", t.model.name);
        if t.model.name == "planar_hand" {
            assert!(differ > 0, "the fast step must be a different solve, not the exact one again");
        }
    }
}

#[test]
fn icecream_equals_the_two_ray_pyramid_in_the_plane() {
    let pyr = pushing();
    let text = contactplan::task::PLANAR_PUSHING
        .replace("friction_cone = \"pyramid\"", "friction_cone = \"icecream\"");
    let ice = Task::parse(&text, "icecream").unwrap();
    for s in contactplan::bench::representative_states(&pyr) {
        assert!(max_diff(&exact(&pyr, &s.q, &s.u), &exact(&ice, &s.q, &s.u)) < 1e-6);
        assert!(max_diff(&smoothed(&pyr, &s.q, &s.u, 100.0), &smoothed(&ice, &s.q, &s.u, 100.0)) < 1e-9);
    }
}

#[test]
fn a_penetrating_start_is_resolved_by_phase_one() {
    let t = pushing();
    let q = [0.0, 0.0, 0.0, -0.55, 0.1]; // the pusher is 5 cm inside the box
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    for kappa in [10.0, 100.0, 1000.0] {
        let mut req = StepRequest::smoothed(kappa, Gradients::AB);
        req.contacts = true;
        let out = sim.step(&q, &[-0.5, 0.1], &req).unwrap();
        assert_eq!(out.status(), StepStatus::Solved);
        assert!(out.contacts[0].phi < -0.04);
        // After the step the pair is apart again (the barrier keeps phi_next > 0).
        assert!(common::min_phi(&t.model, &out.q_next) > 0.0, "{:?}", out.q_next);
    }
    let e = sim.step(&q, &[-0.5, 0.1], &StepRequest::exact()).unwrap();
    assert_eq!(e.status(), StepStatus::Solved);
    assert!(common::min_phi(&t.model, &e.q_next) > -1e-8);
}

#[test]
fn a_start_no_step_can_resolve_is_reported_infeasible() {
    // A ball squeezed between two fixed walls closer than its diameter.
    let text = common::SQUEEZE_TASK;
    let t = Task::parse(text, "squeeze").unwrap();
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let out = sim.step(&t.query.start, &[0.0], &StepRequest::smoothed(100.0, Gradients::B)).unwrap();
    assert_eq!(out.status(), StepStatus::Infeasible);
    let out = sim.step(&t.query.start, &[0.0], &StepRequest::exact()).unwrap();
    assert_eq!(out.status(), StepStatus::Infeasible);
}

#[test]
fn contact_forces_balance_the_robot_spring() {
    // K_a (q_a+ - u) = sum J_a' f h ... for the pusher: K (u - q_a+) = force on the box (N).
    let t = pushing();
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let q = [0.0, 0.0, 0.0, -0.61, 0.2];
    let u = [-0.3, 0.25];
    for req in [StepRequest::exact(), StepRequest::smoothed(100.0, Gradients::None)] {
        let out = sim.step(&q, &u, &StepRequest { contacts: true, ..req }).unwrap();
        let f = out.contacts[0].force;
        for k in 0..2 {
            let spring = 100.0 * (u[k] - out.q_next[3 + k]);
            assert!((spring - f[k]).abs() < 1e-6 * (1.0 + f[k].abs()), "{spring} vs {}", f[k]);
        }
    }
}

#[test]
fn batched_steps_equal_single_steps_whatever_the_thread_count() {
    let t = hand();
    let states = contactplan::bench::representative_states(&t);
    let qs: Vec<Vec<f64>> = states.iter().map(|s| s.q.clone()).collect();
    let us: Vec<Vec<f64>> = states.iter().map(|s| s.u.clone()).collect();
    let req = StepRequest::smoothed(100.0, Gradients::AB);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| contactplan::dynamics::batch_steps(&t.model, &t.dynamics, &qs, &us, &req).unwrap())
    };
    let (one, two) = (run(1), run(2));
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    for (i, (a, b)) in one.iter().zip(&two).enumerate() {
        assert_eq!(a.q_next, b.q_next);
        assert_eq!(a.a, b.a);
        let single = sim.step(&qs[i], &us[i], &req).unwrap();
        assert_eq!(a.q_next, single.q_next);
    }
}

#[test]
fn rollout_with_increments_reaches_the_command() {
    let t = pushing();
    let mut sim = Simulator::new(&t.model, t.dynamics.clone());
    let q = [0.0, 0.0, 0.0, -1.5, 0.0];
    let mut out = Default::default();
    let r1 = contactplan::dynamics::rollout(&mut sim, &q, &[-1.0, 0.0], 1, &StepRequest::exact(), &mut out)
        .unwrap();
    let r10 = contactplan::dynamics::rollout(&mut sim, &q, &[-1.0, 0.0], 10, &StepRequest::exact(), &mut out)
        .unwrap();
    assert_eq!(r1.status, StepStatus::Solved);
    // Free motion: the spring reaches the command in one quasi-dynamic step.
    assert!((r1.q[3] + 1.0).abs() < 1e-12 && (r10.q[3] + 1.0).abs() < 1e-12);
    // Into the box: ten sub-steps push it as well, and the sub-steps add up differently.
    let r = contactplan::dynamics::rollout(
        &mut sim,
        &[0.0, 0.0, 0.0, -0.61, 0.0],
        &[0.0, 0.0],
        10,
        &StepRequest::exact(),
        &mut out,
    )
    .unwrap();
    assert!(r.q[0] > 0.3, "{:?}", r.q);
}

/// A ball on a floor (no gravity), pushed by a finger towards a wall 1 mm away: at the
/// unconstrained minimizer the ball stays, so the wall is not among the first contacts of the
/// dense cone step; its solution pushes the ball into the wall, which a second round adds. The result
/// must equal Clarabel's on the whole problem, with the wall pushing back.
#[test]
fn the_exact_cone_step_adds_the_contacts_its_first_solution_violates() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ball_push_3d.toml"),
    )
    .unwrap();
    // The wall: a box whose -x face is 1 mm to the right of the ball (x = 0.101); and a far
    // wall 0.3 m to its side, which no round needs.
    let text = text.replace(
        "shapes = [{ name = \"floor\"",
        "shapes = [{ name = \"wall\", type = \"box\", size = [0.2, 1.0, 1.0], position = [0.201, 0.0, 0.5] },\n  \
         { name = \"far\", type = \"box\", size = [1.0, 0.2, 1.0], position = [0.0, 0.5, 0.5] },\n  { name = \"floor\"",
    );
    let text = text.replace("gravity = [0.0, 0.0, -10.0]", "gravity = [0.0, 0.0, 0.0]");
    let t = Task::parse(&text, "ball_push_wall").unwrap();
    let clarabel = DynamicsSettings { exact_solver: ExactSolver::Clarabel, ..t.dynamics.clone() };
    let q = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, -0.16, 0.0, 0.1];
    let u = [0.1, 0.0, 0.1];
    let req = StepRequest { contacts: true, ..StepRequest::exact() };
    let a = Simulator::new(&t.model, t.dynamics.clone()).step(&q, &u, &req).unwrap();
    let b = Simulator::new(&t.model, clarabel).step(&q, &u, &req).unwrap();
    assert!(a.status().is_ok() && b.status().is_ok(), "{:?} {:?}", a.status, b.status);
    assert!(max_diff(&a.q_next, &b.q_next) < 1e-6, "{:?} vs {:?}", a.q_next, b.q_next);
    // The ball stops at the wall instead of going through it.
    assert!(a.q_next[4] < 0.1015, "ball x {}", a.q_next[4]);
    let wall = t.model.geometries.iter().position(|g| g.name.ends_with("wall")).unwrap();
    let pushed = a.contacts.iter().find(|c| {
        let p = &t.model.pairs[c.pair];
        p.a == wall || p.b == wall
    });
    let f = pushed.expect("a wall contact").force;
    assert!(f.iter().map(|x| x * x).sum::<f64>().sqrt() > 0.1, "the wall pushes back: {f:?}");
}

/// Hostile states on every reference task (the Allegro hand included): deep penetrations,
/// coincident centres, near-touching geometry and huge commands. Every step, exact and smoothed
/// with gradients, returns a status (an `Ok` from `step`) and, when solved, finite numbers.
#[test]
fn hostile_states_return_a_status_and_finite_numbers() {
    let allegro =
        Task::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/allegro_hand_ball.toml"))
            .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut counts = std::collections::BTreeMap::new();
    for t in [pushing(), hand(), allegro] {
        let m = &t.model;
        let mut sim = Simulator::new(m, t.dynamics.clone());
        let start = t.query.start.clone();
        for case in 0..40 {
            let mut q = start.clone();
            match case % 4 {
                // The robot moved onto the object (deep penetration, centres close).
                0 => {
                    for (k, x) in q[m.n_u_obj..].iter_mut().enumerate() {
                        *x = if m.name == "planar_pushing" {
                            start[k % 2]
                        } else {
                            *x + rng.random_range(-0.6..0.6)
                        };
                    }
                }
                // Near-touching: the start moved by a micrometre.
                1 => {
                    for x in &mut q[m.n_u_obj..] {
                        *x += rng.random_range(-1e-6..1e-6);
                    }
                }
                // A random configuration within the joint limits.
                2 => {
                    for (x, lim) in q[m.n_u_obj..].iter_mut().zip(&m.robot_limits()) {
                        if lim[0].is_finite() && lim[1].is_finite() {
                            *x = rng.random_range(lim[0]..=lim[1]);
                        }
                    }
                }
                _ => {}
            }
            // Commands far beyond the workspace every other case.
            let scale = if case % 2 == 0 { 1e3 } else { 1.0 };
            let u: Vec<f64> =
                q[m.n_u_obj..].iter().map(|x| x + scale * rng.random_range(-1.0..1.0)).collect();
            for req in [StepRequest::exact(), StepRequest::smoothed(t.dynamics.kappa, Gradients::AB)] {
                let out = sim.step(&q, &u, &req).unwrap();
                let status = out.status();
                *counts.entry(format!("{} {:?}", m.name, status)).or_insert(0) += 1;
                if status.is_ok() {
                    assert!(
                        out.q_next.iter().all(|x| x.is_finite()),
                        "{} case {case}: q+ {:?}",
                        m.name,
                        out.q_next
                    );
                    for g in [&out.a, &out.b].into_iter().flatten() {
                        assert!(
                            g.data.iter().all(|x| x.is_finite()),
                            "{} case {case}: a gradient is not finite",
                            m.name
                        );
                    }
                }
            }
        }
    }
    // Not vacuous: every task solves some of them.
    for name in ["planar_pushing", "planar_hand", "allegro_hand_ball"] {
        assert!(counts.get(&format!("{name} Solved")).is_some_and(|n| *n > 0), "{counts:?}");
    }
}
