//! Helpers shared by the integration tests.
#![allow(dead_code)]

use contactplan::dynamics::{Constraints, FrictionCone, Gradients, Simulator, StepRequest};
use contactplan::math::DenseMat;
use contactplan::model::Model;
use contactplan::planner::{Edge, PlanResult};
use contactplan::task::Task;
use contactplan::trajectory::transition::SETTLED;
use proptest::prelude::{TestCaseError, prop_assert, prop_assume};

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

/// A ball squeezed between two fixed walls closer than its diameter: no step can resolve it.
pub const SQUEEZE_TASK: &str = r#"
[task]
name = "squeeze"
plane = "xy"
[[bodies]]
name = "ball"
role = "object"
joint = "planar"
mass = 1.0
inertia = 0.01
friction = 0.5
shapes = [{ type = "sphere", radius = 0.5 }]
[[bodies]]
name = "pusher"
role = "robot"
friction = 0.5
joints = [{ name = "px", type = "prismatic", axis = [1.0, 0.0], limits = [-3.0, 3.0], kp = 10.0 }]
shapes = [{ type = "sphere", radius = 0.1, position = [0.0, 2.0] }]
[world]
shapes = [{ name = "left_wall", type = "box", size = [1.0, 1.0], position = [-0.95, 0.0] }, { name = "right_wall", type = "box", size = [1.0, 1.0], position = [0.95, 0.0] }]
[query]
start = [0.0, 0.0, 0.0, 0.0]
goal = [0.0, 0.0, 0.0]
object_bounds = [[-1.0, 1.0], [-1.0, 1.0], [-3.2, 3.2]]
"#;

/// Central differences (step 1e-6) of q_next with respect to q (columns 0..n_q) and u.
pub fn finite_differences(sim: &mut Simulator<'_>, q: &[f64], u: &[f64], kappa: f64) -> (DenseMat, DenseMat) {
    finite_differences_with(sim, q, u, kappa, 1e-6)
}

/// [`finite_differences`] with the step `eps`.
pub fn finite_differences_with(
    sim: &mut Simulator<'_>,
    q: &[f64],
    u: &[f64],
    kappa: f64,
    eps: f64,
) -> (DenseMat, DenseMat) {
    let m = sim.model();
    let req = StepRequest::smoothed(kappa, Gradients::None);
    let mut a = DenseMat::zeros(m.n_q, m.n_q);
    let mut b = DenseMat::zeros(m.n_q, m.n_a);
    for k in 0..m.n_q + m.n_a {
        let (mut qp, mut qm, mut up, mut um) = (q.to_vec(), q.to_vec(), u.to_vec(), u.to_vec());
        if k < m.n_q {
            qp[k] += eps;
            qm[k] -= eps;
        } else {
            up[k - m.n_q] += eps;
            um[k - m.n_q] -= eps;
        }
        let fp = sim.step(&qp, &up, &req).unwrap();
        let fm = sim.step(&qm, &um, &req).unwrap();
        assert!(fp.status().is_ok() && fm.status().is_ok());
        for r in 0..m.n_q {
            let d = (fp.q_next[r] - fm.q_next[r]) / (2.0 * eps);
            if k < m.n_q { *a.at_mut(r, k) = d } else { *b.at_mut(r, k - m.n_q) = d }
        }
    }
    (a, b)
}

/// Largest entry difference relative to the largest entry of `y` (at least 1e-3).
pub fn rel_err(x: &DenseMat, y: &DenseMat) -> f64 {
    let scale = y.data.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-3);
    x.data.iter().zip(&y.data).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale
}

/// A and B of the smoothed step at `(q, u)` against central differences, each within `tol`
/// relative to its largest entry.
pub fn check_gradients(task: &Task, q: &[f64], u: &[f64], kappa: f64, tol: f64) -> Result<(), TestCaseError> {
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let out = sim.step(q, u, &StepRequest::smoothed(kappa, Gradients::AB)).unwrap();
    prop_assert!(out.status().is_ok());
    let (a_fd, b_fd) = finite_differences(&mut sim, q, u, kappa);
    let ea = rel_err(out.a.as_ref().unwrap(), &a_fd);
    let eb = rel_err(out.b.as_ref().unwrap(), &b_fd);
    if ea >= tol || eb >= tol {
        // The step map is only piecewise smooth (a pair entering `max_distance` adds its barrier
        // term, a witness point changes face): a jump within the differences' step makes them
        // scale as 1 / eps. Such a draw is rejected when the differences at a tenth of the step
        // disagree with them; a wrong gradient fails at both.
        let (a_fine, b_fine) = finite_differences_with(&mut sim, q, u, kappa, 1e-7);
        prop_assume!(rel_err(&a_fine, &a_fd) < tol && rel_err(&b_fine, &b_fd) < tol);
    }
    prop_assert!(ea < tol, "A relative error {ea:.2e} at q = {q:?}, u = {u:?}, kappa = {kappa}");
    prop_assert!(eb < tol, "B relative error {eb:.2e} at q = {q:?}, u = {u:?}, kappa = {kappa}");
    Ok(())
}

/// Replays a plan's path: it starts at the root on the query's start, every command edge goes
/// through the exact step, bit for bit, and every regrasp keeps the object pose; with
/// `max_travel`, every state's first free body (position coordinates 4..7) stays within it of the
/// start. Returns the number of regrasps.
pub fn replay_path(task: &Task, r: &PlanResult, max_travel: Option<f64>) -> usize {
    let no = task.model.n_u_obj;
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    assert!(matches!(r.nodes[r.path[0]].edge, Edge::Root));
    assert_eq!(r.nodes[r.path[0]].q, task.query.start);
    let mut regrasps = 0;
    for w in r.path.windows(2) {
        let (a, b) = (&r.nodes[w[0]], &r.nodes[w[1]]);
        assert_eq!(b.parent, Some(w[0]));
        match &b.edge {
            Edge::Command(u) => {
                let out = sim.step(&a.q, u, &StepRequest::exact()).unwrap();
                assert_eq!(out.q_next, b.q, "the stored state is the exact step's result");
            }
            Edge::Regrasp if b.motion.is_empty() => {
                regrasps += 1;
                assert_eq!(a.q[..no], b.q[..no], "a regrasp keeps the object pose");
            }
            Edge::Regrasp => {
                // A checked regrasp: its transition motion replays from the nearest ancestor that
                // is not a regrasp, the object still until the closing, and ends in the node's
                // state.
                regrasps += 1;
                let mut start = w[0];
                while let (Edge::Regrasp, Some(p)) = (&r.nodes[start].edge, r.nodes[start].parent) {
                    start = p;
                }
                let a = &r.nodes[start];
                let mut q = a.q.clone();
                let release = released_steps(task, &a.q, &b.motion);
                for (k, (state, u)) in b.motion.iter().enumerate() {
                    let before = q.clone();
                    q = sim.step(&q, u, &StepRequest::exact()).unwrap().q_next;
                    assert_eq!(&q, state, "the motion's stored state is the exact step's result");
                    let closing = k + task.refine.closing_steps >= b.motion.len();
                    // Still until the closing: the object within 1e-9 of the start, or, after a
                    // release, within SETTLED per step.
                    let moved = if release > 0 {
                        max_diff(&q[..no], &before[..no]) / SETTLED
                    } else {
                        max_diff(&q[..no], &a.q[..no]) / 1e-9
                    };
                    assert!(closing || k < release || moved <= 1.0, "the object moved before the closing");
                }
                assert_eq!(q, b.q, "the motion ends in the node's state");
            }
            Edge::Root => panic!("only the first node is the root"),
        }
        if let Some(max_travel) = max_travel {
            let travel: f64 = (4..7).map(|i| (b.q[i] - task.query.start[i]).powi(2)).sum::<f64>().sqrt();
            assert!(travel <= max_travel, "the object travelled {travel} m");
        }
    }
    regrasps
}

/// The steps of `motion` (from the state `from`) that release the object when the task lets it
/// settle (`[refine] settle_steps > 0`): up to the last step before the closing that moves the
/// object by more than [`SETTLED`]; 0 without settling.
pub fn released_steps(task: &Task, from: &[f64], motion: &[(Vec<f64>, Vec<f64>)]) -> usize {
    if task.refine.settle_steps == 0 {
        return 0;
    }
    let no = task.model.n_u_obj;
    let open = motion.len().saturating_sub(task.refine.closing_steps);
    let mut prev = from;
    let mut release = 0;
    for (k, (q, _)) in motion[..open].iter().enumerate() {
        if max_diff(&q[..no], &prev[..no]) > SETTLED {
            release = k + 1;
        }
        prev = q;
    }
    release
}

/// Parameters of a pair of poses for the geometry tests: `[rx, ry, rz, x, y, z]` of each shape.
pub const PAIR_PARAMS: usize = 12;

/// A pose from `[rx, ry, rz, x, y, z]`: rotation `Rz(rz) Ry(ry) Rx(rx)`, then the position.
pub fn pose<T: contactplan::math::Real>(p: &[T]) -> contactplan::math::Pose<T> {
    use contactplan::math::{M3, V3};
    let rx = M3::rotation([1.0, 0.0, 0.0], p[0]);
    let ry = M3::rotation([0.0, 1.0, 0.0], p[1]);
    let rz = M3::rotation([0.0, 0.0, 1.0], p[2]);
    contactplan::math::Pose { rot: rz.mul_m(&ry).mul_m(&rx), pos: V3::new(p[3], p[4], p[5]) }
}

/// `phi`, the normal, `p_a`, `p_b` of shape `a` at the first 6 parameters and `b` at the last 6.
pub fn pair_outputs<T: contactplan::math::Real>(
    a: &contactplan::model::Shape,
    b: &contactplan::model::Shape,
    p: &[T; PAIR_PARAMS],
) -> [T; 10] {
    let sd: contactplan::geometry::SignedDistance<T> =
        contactplan::geometry::signed_distance(a, &pose(&p[..6]), b, &pose(&p[6..]), [0.0, 0.0, 1.0]);
    let (n, pa, pb) = (sd.normal, sd.p_a, sd.p_b);
    [sd.phi, n.x, n.y, n.z, pa.x, pa.y, pa.z, pb.x, pb.y, pb.z]
}

/// Starts the `contactplan` binary with `args` in `dir`, stdin closed, stdout and stderr piped.
pub fn spawn_contactplan<S: AsRef<std::ffi::OsStr>>(
    args: &[S],
    dir: &std::path::Path,
) -> std::process::Child {
    use std::process::Stdio;
    std::process::Command::new(env!("CARGO_BIN_EXE_contactplan"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A fresh folder for a CLI test's files: `<tmp>/contactplan-<suite>-<pid>-<name>`.
pub fn scratch_dir(suite: &str, name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("contactplan-{suite}-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the `contactplan` binary with `args`.
pub fn contactplan(args: &[&str]) -> std::process::Output {
    assert_cmd::Command::cargo_bin("contactplan").unwrap().args(args).output().unwrap()
}

/// Plans planar pushing (seed 0, with the `extra` flags) into `dir/plan.json`; its path.
pub fn planned_pushing(dir: &std::path::Path, extra: &[&str]) -> String {
    let t = dir.join("plan.json").display().to_string();
    let mut args = vec!["plan", "--seed", "0", "--no-log", "--trajectory", &t, "-q"];
    args.extend_from_slice(extra);
    let o = contactplan(&args);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    t
}

/// The JSON object a successful command printed.
pub fn json_report(o: &std::process::Output) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// A planar-hand seed that reaches the goal within the task's node limit (0 and 1 do not since
/// regrasp nodes are where their transition motions end, 2026-12-22).
pub const HAND_SEED: &str = "3";

/// The arguments of `plan planar_hand` at [`HAND_SEED`], with no log, writing its raw export
/// (`--teleports`, what the refinement splits) to `file`.
pub fn raw_hand_plan(file: &str) -> Vec<&str> {
    vec!["plan", "planar_hand", "--seed", HAND_SEED, "--no-log", "-q", "--teleports", "--trajectory", file]
}
