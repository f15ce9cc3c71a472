//! Degenerate contacts: coincident centres, a sphere centre exactly on a box corner, edge or face,
//! parallel and crossing capsule segments, exact touching; the dynamics stepped from such
//! configurations on every task (the Allegro hand included); and the planner under states and
//! settings that make its steps fail.
//!
//! - Geometry: for every supported shape pair (sphere-sphere, sphere-box for a 3D box and a
//!   planar prism, sphere-capsule, capsule-capsule; box-box and box-capsule are unsupported) in
//!   both orders, at poses rotated off the axes too: the signed distance, the normal and the
//!   witness points and their dual-number derivatives are finite, the normal has unit length,
//!   `p_a - p_b = phi n`, and `phi` is the known distance; where the distance is differentiable
//!   (a sphere centre on a face, away from edges; exactly touching spheres), its derivative
//!   agrees with central differences.
//! - Dynamics: exact and smoothed steps (with `A` and `B`) from degenerate configurations return
//!   a status, and finite numbers when solved.
//! - Planner: from a near-degenerate start, and with settings that make rollouts and
//!   linearizations fail, the planner counts the failures and keeps going to a status.

use contactplan::dynamics::{Constraints, DynamicsSettings, FrictionCone, Gradients, Simulator, StepRequest};
mod common;

use contactplan::geometry::pair_supported;
use contactplan::math::{Dual, V3};
use contactplan::model::{Frames, Model, Shape};
use contactplan::planner::{PlanStatus, plan};
use contactplan::task::Task;
use std::collections::BTreeMap;

const N: usize = common::PAIR_PARAMS;
type D = Dual<N>;

use common::{pair_outputs as outputs, pose};

/// The 12 parameters with shape A's centre at `local` in B's frame and A's orientation `rel`
/// (angles as in [`pose`]) relative to B's.
fn place(rel: [f64; 3], local: [f64; 3], pose_b: [f64; 6]) -> [f64; N] {
    let pb = pose::<f64>(&pose_b);
    let c = pb.apply(&V3::cst(local));
    let rot = pb.rot.mul_m(&pose::<f64>(&[rel[0], rel[1], rel[2], 0.0, 0.0, 0.0]).rot);
    // Back to angles: R = Rz Ry Rx, so R[2][0] = -sin(ry), R[2][1] / R[2][2] = tan(rx), R[1][0] /
    // R[0][0] = tan(rz) (away from ry = +-pi/2, which no case uses).
    let (c0, c1, c2) = (
        rot.mul_v(&V3::cst([1.0, 0.0, 0.0])),
        rot.mul_v(&V3::cst([0.0, 1.0, 0.0])),
        rot.mul_v(&V3::cst([0.0, 0.0, 1.0])),
    );
    let angles = [c1.z.atan2(c2.z), (-c0.z).asin(), c0.y.atan2(c0.x)];
    let back = pose::<f64>(&[angles[0], angles[1], angles[2], 0.0, 0.0, 0.0]).rot;
    for e in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
        assert!(
            (back.mul_v(&V3::cst(e)) - rot.mul_v(&V3::cst(e))).norm() < 1e-12,
            "angles of the composed rotation"
        );
    }
    let mut p = [0.0; N];
    p[..3].copy_from_slice(&angles);
    p[3..6].copy_from_slice(&c.re());
    p[6..].copy_from_slice(&pose_b);
    p
}

/// One degenerate configuration of a pair.
struct Case {
    name: String,
    a: Shape,
    b: Shape,
    p: [f64; N],
    /// The signed distance where it is known.
    phi: Option<f64>,
    /// Whether `phi` is differentiable here (checked against central differences).
    smooth: bool,
}

/// B's poses: at the origin on the axes, and rotated off them and moved; A's orientation is
/// given relative to B's.
const POSES_B: [[f64; 6]; 2] = [[0.0; 6], [0.3, -0.7, 1.1, 0.2, -0.4, 0.6]];

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    let sphere = |r| Shape::Sphere { radius: r };
    let capsule = |r, l| Shape::Capsule { radius: r, half_length: l };
    let (ra, rb) = (0.1, 0.2);
    for (k, pb) in POSES_B.iter().enumerate() {
        let mut add = |name: &str, a: Shape, b: Shape, p: [f64; N], phi: Option<f64>, smooth: bool| {
            out.push(Case { name: format!("{name} (pose {k})"), a, b, p, phi, smooth })
        };
        // Sphere-sphere.
        let (s1, s2) = (sphere(ra), sphere(rb));
        add("spheres, coincident centres", s1, s2, place([0.0; 3], [0.0; 3], *pb), Some(-(ra + rb)), false);
        for d in [1e-13, 1e-11, 1e-8] {
            let name = format!("spheres, centres {d:e} apart");
            add(&name, s1, s2, place([0.0; 3], [d, 0.0, 0.0], *pb), Some(d - (ra + rb)), false);
        }
        add("spheres, touching", s1, s2, place([0.0; 3], [0.0, ra + rb, 0.0], *pb), Some(0.0), true);
        add(
            "spheres, touching diagonally",
            s1,
            s2,
            place([0.5; 3], [0.3 / 3f64.sqrt(); 3], *pb),
            Some(0.0),
            true,
        );
        // Sphere-box: a 3D box, a cube (every face at the same depth from the centre) and a
        // planar prism (infinite along z).
        for (bname, half) in
            [("box", [0.5, 0.3, 0.4]), ("cube", [0.4; 3]), ("prism", [0.5, 0.3, f64::INFINITY])]
        {
            let b = Shape::Box { half };
            let s = sphere(ra);
            let finite: Vec<usize> = (0..3).filter(|&i| half[i].is_finite()).collect();
            let min_half = finite.iter().map(|&i| half[i]).fold(f64::INFINITY, f64::min);
            let z = |x: f64| if half[2].is_finite() { x } else { 0.25 };
            add(
                &format!("sphere centre at the {bname} centre"),
                s,
                b,
                place([0.0; 3], [0.0; 3], *pb),
                Some(-min_half - ra),
                false,
            );
            let corner = [half[0], -half[1], z(half[2])];
            add(
                &format!("sphere centre on a {bname} corner"),
                s,
                b,
                place([0.0; 3], corner, *pb),
                Some(-ra),
                false,
            );
            let edge = [half[0], 0.0, z(-half[2])];
            let edge = if half[2].is_finite() { edge } else { [half[0], half[1], 0.25] };
            add(
                &format!("sphere centre on a {bname} edge"),
                s,
                b,
                place([0.0; 3], edge, *pb),
                Some(-ra),
                false,
            );
            add(
                &format!("sphere centre on a {bname} face"),
                s,
                b,
                place([0.0; 3], [0.1, half[1], z(0.05)], *pb),
                Some(-ra),
                true,
            );
            let n = 1.0 / (finite.len() as f64).sqrt();
            let mut outside = [0.0; 3];
            for i in 0..3 {
                outside[i] =
                    if half[i].is_finite() { half[i] * if i == 1 { -1.0 } else { 1.0 } } else { 0.25 };
                if half[i].is_finite() {
                    outside[i] += ra * n * if i == 1 { -1.0 } else { 1.0 };
                }
            }
            add(
                &format!("sphere touching a {bname} corner"),
                s,
                b,
                place([0.0; 3], outside, *pb),
                Some(0.0),
                false,
            );
            // Just outside a corner: within rounding of the surface (the face's normal), and
            // 1e-11 m out along the diagonal (the corner's normal, from a tiny distance).
            let mut eps_out = corner;
            eps_out[0] += 1e-15;
            add(
                &format!("sphere centre just outside a {bname} corner"),
                s,
                b,
                place([0.0; 3], eps_out, *pb),
                None,
                false,
            );
            let mut diag = corner;
            for i in finite.iter().copied() {
                diag[i] += 1e-11 * diag[i].signum();
            }
            add(
                &format!("sphere centre 1e-11 outside a {bname} corner"),
                s,
                b,
                place([0.0; 3], diag, *pb),
                None,
                false,
            );
            add(
                &format!("sphere touching a {bname} face"),
                s,
                b,
                place([0.0; 3], [0.1, half[1] + ra, z(0.05)], *pb),
                Some(0.0),
                true,
            );
        }
        // Sphere-capsule.
        let c = capsule(rb, 0.5);
        let s = sphere(ra);
        add(
            "sphere centre on the capsule axis",
            s,
            c,
            place([0.0; 3], [0.2, 0.0, 0.0], *pb),
            Some(-(ra + rb)),
            false,
        );
        add(
            "sphere centre at a capsule segment end",
            s,
            c,
            place([0.0; 3], [0.5, 0.0, 0.0], *pb),
            Some(-(ra + rb)),
            false,
        );
        add(
            "sphere touching a capsule side",
            s,
            c,
            place([0.0; 3], [0.1, 0.0, ra + rb], *pb),
            Some(0.0),
            true,
        );
        add(
            "sphere touching a capsule cap",
            s,
            c,
            place([0.0; 3], [0.5 + ra + rb, 0.0, 0.0], *pb),
            Some(0.0),
            true,
        );
        // Capsule-capsule: parallel and overlapping, crossing, end to end.
        let (c1, c2) = (capsule(ra, 0.5), capsule(rb, 0.4));
        add("capsules coincident", c1, c2, place([0.0; 3], [0.0; 3], *pb), Some(-(ra + rb)), false);
        add(
            "capsules parallel, overlapping",
            c1,
            c2,
            place([0.0; 3], [0.3, 0.15, 0.0], *pb),
            Some(0.15 - (ra + rb)),
            false,
        );
        add(
            "capsules anti-parallel, overlapping",
            c1,
            c2,
            place([0.0, 0.0, std::f64::consts::PI], [-0.2, 0.0, 0.1], *pb),
            Some(0.1 - (ra + rb)),
            false,
        );
        add(
            "capsules parallel, touching",
            c1,
            c2,
            place([0.0; 3], [0.1, 0.0, ra + rb], *pb),
            Some(0.0),
            false,
        );
        add(
            "capsules crossing at their centres",
            c1,
            c2,
            place([0.0, 0.0, std::f64::consts::FRAC_PI_2], [0.0; 3], *pb),
            Some(-(ra + rb)),
            false,
        );
        add(
            "capsules crossing at a point",
            c1,
            c2,
            place([0.0, 0.0, 1.0], [0.1, 0.0, 0.0], *pb),
            Some(-(ra + rb)),
            false,
        );
        add(
            "capsules end on middle (T)",
            c1,
            c2,
            place([0.0, 0.0, std::f64::consts::FRAC_PI_2], [0.0, 0.5, 0.0], *pb),
            Some(-(ra + rb)),
            false,
        );
        add(
            "capsules collinear, end to end touching",
            c1,
            c2,
            place([0.0; 3], [0.9 + ra + rb, 0.0, 0.0], *pb),
            Some(0.0),
            false,
        );
        add(
            "capsules collinear, ends overlapping",
            c1,
            c2,
            place([0.0; 3], [0.8, 0.0, 0.0], *pb),
            Some(-(ra + rb)),
            false,
        );
        add(
            "capsules nearly parallel (1e-9 rad)",
            c1,
            c2,
            place([0.0, 0.0, 1e-9], [0.1, 0.0, 0.05], *pb),
            None,
            false,
        );
        add(
            "capsules crossing, touching",
            c1,
            c2,
            place([0.0, 0.0, std::f64::consts::FRAC_PI_2], [0.0, 0.0, ra + rb], *pb),
            Some(0.0),
            true,
        );
    }
    out
}

#[test]
fn degenerate_pairs_give_finite_distances_normals_and_derivatives() {
    let mut checked = BTreeMap::<String, usize>::new();
    for c in cases() {
        assert!(pair_supported(&c.a, &c.b), "{}", c.name);
        // Both orders: B's parameters first swaps the pair.
        let swapped: [f64; N] = std::array::from_fn(|i| c.p[(i + 6) % N]);
        for (a, b, p, order) in [(&c.a, &c.b, c.p, "a-b"), (&c.b, &c.a, swapped, "b-a")] {
            let what = format!("{} [{}-{} {order}]", c.name, a.type_name(), b.type_name());
            let value = outputs(a, b, &p);
            let pd: [D; N] = std::array::from_fn(|i| Dual::var(p[i], i));
            let dual = outputs(a, b, &pd);
            for k in 0..10 {
                assert!(value[k].is_finite(), "{what}: output {k} = {}", value[k]);
                assert!(
                    dual[k].v.is_finite() && dual[k].d.iter().all(|x| x.is_finite()),
                    "{what}: derivative of output {k}: {:?}",
                    dual[k].d
                );
                assert!(
                    (dual[k].v - value[k]).abs() <= 1e-12 * (1.0 + value[k].abs()),
                    "{what}: dual value of output {k}"
                );
            }
            let nn = value[1] * value[1] + value[2] * value[2] + value[3] * value[3];
            assert!((nn - 1.0).abs() < 1e-12, "{what}: |n|^2 = {nn}");
            // The derivative of a unit normal is orthogonal to it (up to the rounding of terms of
            // the size of the largest derivative: 1 / distance between the closest points).
            let scale = (0..N)
                .flat_map(|i| (1..4).map(move |k| (k, i)))
                .map(|(k, i)| dual[k].d[i].abs())
                .fold(1.0, f64::max);
            for i in 0..N {
                let dn = dual[1].d[i] * value[1] + dual[2].d[i] * value[2] + dual[3].d[i] * value[3];
                assert!(
                    dn.abs() <= 1e-9 * scale,
                    "{what}: n . dn/dp[{i}] = {dn} (largest derivative {scale})"
                );
            }
            for k in 0..3 {
                let gap = value[4 + k] - value[7 + k] - value[0] * value[1 + k];
                assert!(gap.abs() < 1e-12, "{what}: p_a - p_b - phi n = {gap} in coordinate {k}");
            }
            if let Some(phi) = c.phi {
                assert!((value[0] - phi).abs() < 1e-12, "{what}: phi = {}, expected {phi}", value[0]);
            }
            if c.smooth {
                let e = 1e-7;
                for i in 0..N {
                    let (mut pp, mut pm) = (p, p);
                    pp[i] += e;
                    pm[i] -= e;
                    let fd = (outputs(a, b, &pp)[0] - outputs(a, b, &pm)[0]) / (2.0 * e);
                    let an = dual[0].d[i];
                    assert!(
                        (an - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                        "{what}: dphi/dp[{i}]: dual {an}, differences {fd}"
                    );
                }
            }
            *checked.entry(format!("{}-{}", a.type_name(), b.type_name())).or_default() += 1;
        }
    }
    for pair in
        ["sphere-sphere", "sphere-box", "box-sphere", "sphere-capsule", "capsule-sphere", "capsule-capsule"]
    {
        assert!(checked.get(pair).is_some_and(|n| *n >= 4), "{pair}: {checked:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Dynamics from degenerate configurations.

fn allegro() -> Task {
    Task::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("planners/allegro_hand_ball.toml"))
        .unwrap()
}

fn frames(m: &Model, q: &[f64]) -> Frames<f64> {
    let mut f = Frames::default();
    m.frames_into(q, &mut f);
    f
}

/// World centre of geometry `g` at `q`.
fn centre(m: &Model, q: &[f64], g: usize) -> V3<f64> {
    m.geometry_pose(&frames(m, q), g).pos
}

/// `q` with the object moved (translated only) so that the centre of its geometry `object_g`
/// lies on the centre of geometry `target`.
fn object_onto(m: &Model, q: &[f64], object_g: usize, target: usize) -> Vec<f64> {
    let mut q = q.to_vec();
    for _ in 0..3 {
        let d = centre(m, &q, target) - centre(m, &q, object_g);
        match m.plane.axes() {
            Some((a, b)) => {
                q[0] += d.dot(&V3::cst(a));
                q[1] += d.dot(&V3::cst(b));
            }
            None => {
                // One free body: [qw, qx, qy, qz, x, y, z].
                q[4] += d.x;
                q[5] += d.y;
                q[6] += d.z;
            }
        }
    }
    q
}

/// The signed distance of the pair of geometries `a`, `b` at `q` (with a large detection
/// distance so that every pair is listed).
fn pair_phi(m: &Model, q: &[f64], a: usize, b: usize) -> f64 {
    let mut c = Constraints::<f64>::default();
    c.build(m, FrictionCone::Pyramid, if m.plane.axes().is_some() { 2 } else { 4 }, 0.1, q);
    let ip =
        m.pairs.iter().position(|p| (p.a, p.b) == (a, b) || (p.a, p.b) == (b, a)).expect("a contact pair");
    c.contacts.iter().find(|k| k.pair == ip).map(|k| k.phi).unwrap_or(f64::INFINITY)
}

fn geometry(m: &Model, name: &str) -> usize {
    m.geometries.iter().position(|g| g.name == name).unwrap_or_else(|| panic!("no geometry {name}"))
}

/// Steps exact and smoothed (with A and B), from `q` with commands `u`: each returns a status,
/// and finite numbers when solved; the statuses are counted in `counts`.
fn step_all(task: &Task, what: &str, q: &[f64], u: &[f64], counts: &mut BTreeMap<String, usize>) {
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    for (mode, req) in [
        ("exact", StepRequest::exact()),
        ("smoothed", StepRequest::smoothed(task.dynamics.kappa, Gradients::AB)),
        ("smoothed, kappa 1e4", StepRequest::smoothed(1e4, Gradients::AB)),
    ] {
        let out = sim.step(q, u, &req).unwrap_or_else(|e| panic!("{what} ({mode}): {e}"));
        let status = out.status();
        *counts.entry(format!("{} {status}", task.model.name)).or_default() += 1;
        if status.is_ok() {
            assert!(
                out.q_next.iter().chain(&out.v).all(|x| x.is_finite()),
                "{what} ({mode}): q+ {:?}",
                out.q_next
            );
            for g in [&out.a, &out.b].into_iter().flatten() {
                assert!(g.data.iter().all(|x| x.is_finite()), "{what} ({mode}): a gradient is not finite");
            }
            for c in &out.contacts {
                let n2: f64 = c.normal.iter().map(|x| x * x).sum();
                assert!(c.phi.is_finite() && (n2 - 1.0).abs() < 1e-9, "{what} ({mode}): contact {c:?}");
                assert!(
                    c.force.iter().chain(&c.p_a).chain(&c.p_b).all(|x| x.is_finite()),
                    "{what} ({mode}): contact {c:?}"
                );
            }
        }
    }
}

#[test]
fn steps_from_degenerate_contacts_return_a_status_and_finite_numbers() {
    let mut counts = BTreeMap::new();
    // Planar pushing: the pusher centre on a box corner, on an edge (a face of the square), at
    // the box centre, exactly touching a corner; the box turned too.
    let t = Task::builtin("planar_pushing").unwrap();
    let m = &t.model;
    let (bx, pusher) = (geometry(m, "box"), geometry(m, "pusher"));
    for theta in [0.0, 0.4] {
        let (c, s) = (f64::cos(theta), f64::sin(theta));
        let at = |lx: f64, ly: f64| vec![0.0, 0.0, theta, c * lx - s * ly, s * lx + c * ly];
        let r = 0.1 / 2f64.sqrt();
        for (what, q, phi) in [
            ("pusher centre on a box corner", at(0.5, 0.5), -0.1),
            ("pusher centre on a box face", at(0.5, 0.2), -0.1),
            ("pusher centre at the box centre", at(0.0, 0.0), -0.6),
            ("pusher touching a box corner", at(0.5 + r, 0.5 + r), 0.0),
            ("pusher 1e-12 from a box corner", at(0.5 + r + 1e-12, 0.5 + r + 1e-12), 1.4e-12),
        ] {
            let got = pair_phi(m, &q, bx, pusher);
            assert!((got - phi).abs() < 1e-9, "{what}: phi {got}, built for {phi}");
            for u in [q[3..].to_vec(), vec![q[3] - 0.3, q[4] - 0.3], vec![0.0, 0.0]] {
                step_all(&t, &format!("pushing, {what}, theta {theta}"), &q, &u, &mut counts);
            }
        }
    }
    // Planar hand: a fingertip sphere centre at the ball centre (each finger's tip, each link
    // sphere), and the ball touching a tip exactly.
    let t = Task::builtin("planar_hand").unwrap();
    let m = &t.model;
    let ball = geometry(m, "ball");
    let q0 = t.query.start.clone();
    let robot_spheres: Vec<usize> = (0..m.geometries.len())
        .filter(|&g| g != ball && m.pairs.iter().any(|p| (p.a, p.b) == (ball, g) || (p.a, p.b) == (g, ball)))
        .collect();
    assert!(robot_spheres.len() >= 4);
    for &g in &robot_spheres {
        let q = object_onto(m, &q0, ball, g);
        let got = pair_phi(m, &q, ball, g);
        let Shape::Sphere { radius } = m.geometries[g].shape else { panic!("hand geometries are spheres") };
        assert!((got + 0.25 + radius).abs() < 1e-9, "{}: phi {got}", m.geometries[g].name);
        step_all(
            &t,
            &format!("hand, {} at the ball centre", m.geometries[g].name),
            &q,
            &q[m.n_u_obj..],
            &mut counts,
        );
    }
    // Allegro: a fingertip sphere centre at the ball centre, for several fingertips.
    let t = allegro();
    let m = &t.model;
    let ball = m.geometries.iter().position(|g| g.name.starts_with("sphere/")).unwrap();
    let q0 = t.query.start.clone();
    let spheres: Vec<usize> = (0..m.geometries.len())
        .filter(|&g| g != ball && matches!(m.geometries[g].shape, Shape::Sphere { .. }))
        .filter(|&g| m.pairs.iter().any(|p| (p.a, p.b) == (ball, g) || (p.a, p.b) == (g, ball)))
        .collect();
    assert!(spheres.len() >= 8, "{} hand spheres paired with the ball", spheres.len());
    for &g in spheres.iter().step_by(3) {
        let q = object_onto(m, &q0, ball, g);
        let Shape::Sphere { radius } = m.geometries[g].shape else { unreachable!() };
        let got = pair_phi(m, &q, ball, g);
        assert!((got + 0.06 + radius).abs() < 1e-9, "{}: phi {got}", m.geometries[g].name);
        step_all(
            &t,
            &format!("allegro, {} at the ball centre", m.geometries[g].name),
            &q,
            &q[m.n_u_obj..],
            &mut counts,
        );
    }
    // The palm box: the ball centre on its corner.
    let palm = m.geometries.iter().position(|g| matches!(g.shape, Shape::Box { .. })).unwrap();
    if let Shape::Box { half } = m.geometries[palm].shape {
        let pose = m.geometry_pose(&frames(m, &q0), palm);
        let corner = pose.apply(&V3::cst(half));
        let mut q = q0.clone();
        for _ in 0..3 {
            let d = corner - centre(m, &q, ball);
            q[4] += d.x;
            q[5] += d.y;
            q[6] += d.z;
        }
        let got = pair_phi(m, &q, ball, palm);
        assert!((got + 0.06).abs() < 1e-9, "ball centre on the palm corner: phi {got}");
        step_all(&t, "allegro, ball centre on the palm corner", &q, &q[m.n_u_obj..], &mut counts);
    }
    eprintln!("statuses: {counts:?}");
    for name in ["planar_pushing", "planar_hand", "allegro_hand_ball"] {
        assert!(
            counts.iter().any(|(k, n)| k.starts_with(name) && k.ends_with("solved") && *n > 0),
            "{name}: {counts:?}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// The planner under hostile states and failing steps.

#[test]
fn the_planner_starts_from_near_degenerate_contact() {
    // Pushing with the pusher exactly touching a box corner, and 1e-12 from a face; the hand with
    // a fingertip exactly touching the ball.
    let t = Task::builtin("planar_pushing").unwrap();
    let r = 0.1 / 2f64.sqrt();
    let goal = t.goal_cost(&t.query.goal);
    for start in [vec![0.0, 0.0, 0.0, -0.5 - r, 0.5 + r], vec![0.0, 0.0, 0.0, -0.6 - 1e-12, 0.0]] {
        let settings = contactplan::planner::PlannerSettings { max_nodes: 40, ..t.planner.clone() };
        let p =
            contactplan::planner::PlanProblem { start: &start, settings: &settings, ..t.plan_problem(&goal) };
        let res = plan(&p, 3, None, &mut ()).unwrap();
        assert_ne!(res.status, PlanStatus::InvalidStart, "{start:?}: a touching start is admissible");
        assert!(res.nodes.len() > 1, "{start:?}: the tree grows");
        assert!(res.nodes.iter().all(|n| n.q.iter().all(|x| x.is_finite())), "{start:?}");
        assert!(res.final_distance.is_finite());
    }
    let t = Task::builtin("planar_hand").unwrap();
    let m = &t.model;
    let ball = geometry(m, "ball");
    // The ball moved along the normal of its nearest contact until it touches.
    let mut start = t.query.start.clone();
    let nearest = |q: &[f64]| {
        let mut c = Constraints::<f64>::default();
        c.build(m, FrictionCone::Pyramid, 2, 0.1, q);
        c.contacts
            .iter()
            .filter(|k| m.pairs[k.pair].a == ball || m.pairs[k.pair].b == ball)
            .min_by(|x, y| x.phi.total_cmp(&y.phi))
            .map(|k| (k.phi, if m.pairs[k.pair].a == ball { k.normal } else { -k.normal }))
            .unwrap()
    };
    let (a1, a2) = m.plane.axes().unwrap();
    for _ in 0..20 {
        let (phi, n) = nearest(&start);
        start[0] -= phi * n.dot(&V3::cst(a1));
        start[1] -= phi * n.dot(&V3::cst(a2));
    }
    let (phi, _) = nearest(&start);
    assert!(phi.abs() < 1e-9, "touching: {phi}");
    let goal = t.goal_cost(&t.query.goal);
    let settings = contactplan::planner::PlannerSettings { max_nodes: 30, ..t.planner.clone() };
    let p = contactplan::planner::PlanProblem { start: &start, settings: &settings, ..t.plan_problem(&goal) };
    let res = plan(&p, 1, None, &mut ()).unwrap();
    assert_ne!(res.status, PlanStatus::InvalidStart);
    assert!(res.nodes.iter().all(|n| n.q.iter().all(|x| x.is_finite())));
}

#[test]
fn the_planner_counts_failing_steps_and_continues() {
    let mut seen = Vec::new();
    for task in [Task::builtin("planar_pushing").unwrap(), Task::builtin("planar_hand").unwrap(), allegro()] {
        let goal = task.goal_cost(&task.query.goal);
        let is_allegro = task.model.name == "allegro_hand_ball";
        // The Allegro start overlaps by 0.2 mm: its first step's phase 1 needs 3 exact
        // iterations (with fewer, the root fails: below).
        let few = if is_allegro { 3 } else { 1 };
        let (max_nodes, max_iterations) = if is_allegro { (12, 100) } else { (60, 300) };
        // A tiny time step, with exact solves stopped after `few` iterations on the planar tasks
        // (on the Allegro hand, such steps cannot resolve the start overlap: the root fails).
        let (tiny_h, tiny_what, tiny_iterations) = if is_allegro {
            (0.02, "tiny h", task.dynamics.exact_max_iterations)
        } else {
            (1e-4, "tiny h, few exact iterations", few)
        };
        // (what, dynamics, trajopt u_max): exact solves stopped after `few` iterations (rollouts
        // fail), huge command caps, a tiny time step with stopped exact solves.
        let cases: [(&str, DynamicsSettings, f64); 3] = [
            (
                "few exact iterations",
                DynamicsSettings { exact_max_iterations: few, ..task.dynamics.clone() },
                task.trajopt.u_max,
            ),
            ("huge command caps", task.dynamics.clone(), 1e3),
            (
                tiny_what,
                DynamicsSettings {
                    h: tiny_h,
                    exact_max_iterations: tiny_iterations,
                    ..task.dynamics.clone()
                },
                task.trajopt.u_max,
            ),
        ];
        for (what, dynamics, u_max) in cases {
            let trajopt = contactplan::trajopt::TrajoptSettings { u_max, ..task.trajopt.clone() };
            let settings =
                contactplan::planner::PlannerSettings { max_nodes, max_iterations, ..task.planner.clone() };
            let p = contactplan::planner::PlanProblem {
                dynamics: &dynamics,
                trajopt: &trajopt,
                settings: &settings,
                ..task.plan_problem(&goal)
            };
            let res =
                plan(&p, 5, None, &mut ()).unwrap_or_else(|e| panic!("{} {what}: {e}", task.model.name));
            let f = &res.failures;
            let total = f.command + f.rollout + f.linearization + f.regrasp + f.no_progress + f.out_of_bounds;
            seen.push(format!(
                "{} {what}: {} after {} iterations, {} nodes, failures {f:?}",
                task.model.name,
                res.status,
                res.iterations,
                res.nodes.len()
            ));
            let said = seen.last().unwrap();
            assert_ne!(res.status, PlanStatus::InvalidStart, "{said}");
            assert!(res.nodes.iter().all(|n| n.q.iter().all(|x| x.is_finite())), "{said}");
            assert!(res.final_distance.is_finite(), "{said}");
            if what.contains("few exact iterations") {
                // Forced failures: counted, and the planner went on after them (more iterations
                // than failed rollouts, or other outcomes after them).
                assert!(f.rollout >= 2, "{said}");
                assert!(res.iterations > f.rollout || total > f.rollout, "{said}");
            }
            assert!(res.iterations >= 2 || res.status == PlanStatus::Reached, "{said}");
        }
        if is_allegro {
            // One exact iteration cannot resolve the start overlap: the root's linearization
            // fails, which is counted and ends the plan with a status (not an error or a panic).
            let dynamics = DynamicsSettings { exact_max_iterations: 1, ..task.dynamics.clone() };
            let p = contactplan::planner::PlanProblem { dynamics: &dynamics, ..task.plan_problem(&goal) };
            let res = plan(&p, 5, None, &mut ()).unwrap();
            assert_eq!(
                (res.status, res.failures.linearization, res.nodes.len()),
                (PlanStatus::InvalidStart, 1, 0)
            );
        }
    }
    eprintln!("{}", seen.join("\n"));
}

#[test]
fn the_sampler_counts_failing_steps_and_continues() {
    use contactplan::sampler::{self, Method, SamplerProblem, SamplerSettings};
    let mut seen = Vec::new();
    for task in [Task::builtin("planar_pushing").unwrap(), Task::builtin("planar_hand").unwrap(), allegro()] {
        let goal = task.goal_cost(&task.query.goal);
        let x = task.query.start[..task.model.n_u_obj].to_vec();
        // Smoothed steps stop after one Newton iteration, exact ones after one iteration.
        let dynamics =
            DynamicsSettings { newton_max_iterations: 1, exact_max_iterations: 1, ..task.dynamics.clone() };
        for method in [Method::Analytic, Method::Randomized] {
            let settings =
                SamplerSettings { method, samples: 6, iterations: 5, pairs: 4, ..task.sampler.clone() };
            let p = SamplerProblem {
                model: &task.model,
                dynamics: &dynamics,
                x: &x,
                goal: &goal,
                settings: &settings,
                trajopt: &task.trajopt,
            };
            let run = sampler::run(&p, 2, false, None)
                .unwrap_or_else(|e| panic!("{} {method:?}: {e}", task.model.name));
            seen.push(format!(
                "{} {method:?}: {} samples, {} without a start, {} failed evaluations",
                task.model.name,
                run.samples.len(),
                run.no_admissible_start,
                run.failures()
            ));
            // Smoothed steps (the analytic gradient) fail; exact rollouts fail where they meet
            // contacts (all counted; some tasks' rollouts from the start meet none).
            if method == Method::Analytic {
                assert!(run.failures() > 0, "{}", seen.last().unwrap());
            }
            // Every sample that found a start still descended and was ranked.
            assert_eq!(run.samples.len() + run.no_admissible_start, 6, "{}", seen.last().unwrap());
            assert_eq!(run.ranking.len(), run.samples.len());
            for s in &run.samples {
                assert!(s.final_q.iter().all(|v| v.is_finite()), "{}", seen.last().unwrap());
                assert!(!s.cost.is_nan(), "{}: a NaN cost", seen.last().unwrap());
            }
        }
    }
    eprintln!("{}", seen.join("\n"));
}
