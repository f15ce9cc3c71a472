//! Stage 2 of the refinement: the Levenberg-Marquardt optimization of one horizon's commands
//! (rollouts under the exact step, the Jacobian from the smoothed dynamics, the band plus
//! low-rank Gauss-Newton system, projected damped steps), its stopping rules, the memo of its
//! results and its cancellation.

use super::settings::{RefineProblem, RefineSettings};
use crate::dynamics::{Gradients, Simulator, StepOutput, StepRequest};
use crate::goal::GoalCost;
use crate::math::{Band, solve_band_plus_low_rank};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Sum of squared changes between consecutive commands.
pub fn smoothness(commands: &[Vec<f64>]) -> f64 {
    commands.windows(2).map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (b - a).powi(2)).sum::<f64>()).sum()
}

/// A rolled-out command sequence: the states (the start first) and the commands applied.
pub(crate) type Rollout = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// What [`optimize`] found: the rollout, its cost and the iterations used.
pub(super) type Optimized = Option<(Rollout, f64, usize)>;

/// Rolls `commands` out from `start` under the exact step, each command first clamped to the
/// joint limits and to `u_max` around the robot's position; the states (`start` first) and the
/// commands applied, or `None` when a step fails. `fast`: with the fast exact step
/// ([`StepRequest::fast`]), the optimization's own rollouts. Those agree with the exact step's to
/// about the solver tolerance, not bit for bit, so what is kept is rolled out again without it
/// ([`replayed`]).
pub(crate) fn rollout(
    sim: &mut Simulator<'_>,
    p: &RefineProblem<'_>,
    start: &[f64],
    commands: &[Vec<f64>],
    fast: bool,
) -> Option<Rollout> {
    let req = StepRequest { fast, ..StepRequest::exact() };
    let no = sim.model().n_u_obj;
    let mut states = vec![start.to_vec()];
    let mut applied = Vec::with_capacity(commands.len());
    for u in commands {
        let q = states.last()?;
        let u = p.clamp(u, &q[no..]);
        let out = sim.step(q, &u, &req).ok()?;
        if !out.status().is_ok() || out.q_next.iter().any(|x| !x.is_finite()) {
            return None;
        }
        states.push(out.q_next);
        applied.push(u);
    }
    Some((states, applied))
}

/// `r`'s commands rolled out again from `start` under the exact step (see [`rollout`]), with the
/// cost and iterations of `r`; `None` when `r` is or a step fails.
pub(super) fn replayed(
    sim: &mut Simulator<'_>,
    p: &RefineProblem<'_>,
    start: &[f64],
    r: &Optimized,
) -> Optimized {
    let ((_, us), c, it) = r.as_ref()?;
    rollout(sim, p, start, us, false).map(|x| (x, *c, *it))
}

/// `d e / d x_obj` (`n_v x n_u`) of the object error at `x`, by central differences with the
/// quaternion blocks renormalized (for planar objects it is `-I`; the 7 or fewer columns cost
/// nothing beside the dynamics).
pub(crate) fn error_jacobian(sim: &Simulator<'_>, target: &GoalCost, x: &[f64]) -> Vec<Vec<f64>> {
    let model = sim.model();
    let (nu, nv) = (model.n_u_obj, target.residual_len());
    let h = 1e-7;
    let mut cols = vec![vec![0.0; nu]; nv];
    let (mut ep, mut em) = (vec![0.0; nv], vec![0.0; nv]);
    for j in 0..nu {
        let mut xp = x.to_vec();
        let mut xm = x.to_vec();
        xp[j] += h;
        xm[j] -= h;
        model.normalize_q(&mut xp);
        model.normalize_q(&mut xm);
        target.residual(&xp, &mut ep);
        target.residual(&xm, &mut em);
        for i in 0..nv {
            cols[i][j] = (ep[i] - em[i]) / (2.0 * h);
        }
    }
    cols
}

/// When [`optimize`] stops.
#[derive(Clone, Copy)]
pub(super) struct Stop {
    /// An iteration lowered the cost by less than this fraction.
    min_rel: f64,
    /// A candidate span that must end within this distance of its target: it gives up when its
    /// distance beyond it has not fallen by the factor [`SLOW_FACTOR`] over [`SLOW_WINDOW`]
    /// iterations (most candidates fail, and those crawl).
    give_up: Option<f64>,
}

/// A span candidate's [`Stop`] for the accepted distance `accept`.
pub(super) fn span_stop(accept: f64) -> Stop {
    Stop { min_rel: SPAN_MIN_DECREASE, give_up: Some(accept) }
}

/// Repairs and stall chunks run until the cost stops falling.
pub(super) const CONVERGE: Stop = Stop { min_rel: 1e-9, give_up: None };

/// The relative cost decrease below which the optimization of a span stops (many spans are
/// tried; one that crawls is not going to reach its target). Repairs and stall chunks run on to
/// 1e-9.
const SPAN_MIN_DECREASE: f64 = 1e-3;

/// A span candidate gives up when its distance beyond the accepted one has not fallen by this
/// factor over [`SLOW_WINDOW`] iterations.
const SLOW_FACTOR: f64 = 0.7;
/// See [`SLOW_FACTOR`].
const SLOW_WINDOW: usize = 3;

/// Results of [`optimize`] by their inputs (see [`memo_key`]): a further pass or variant tries
/// many candidates again (segments left as they were), and `optimize` is a pure function of
/// them (the settings are fixed within one refinement).
#[derive(Default)]
pub(super) struct Memo(Mutex<std::collections::HashMap<Vec<u64>, Optimized>>);

impl Memo {
    /// The result stored under `key`, or `f()` stored under it (unless cancelled).
    pub fn get_or(
        &self,
        key: Vec<u64>,
        f: impl FnOnce() -> Result<Optimized, Cancelled>,
    ) -> Result<Optimized, Cancelled> {
        if let Some(r) = self.0.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return Ok(r);
        }
        let r = f()?;
        if let Ok(mut m) = self.0.lock() {
            m.insert(key, r.clone());
        }
        Ok(r)
    }
}

/// The bits of what an [`optimize`] call reads beside the fixed settings: the numbers `scalars`,
/// the target pose, the start and the initial commands.
pub(super) fn memo_key(scalars: &[f64], target: &GoalCost, start: &[f64], u0: &[Vec<f64>]) -> Vec<u64> {
    let mut key: Vec<u64> = scalars
        .iter()
        .chain(&target.key_numbers())
        .chain(start)
        .chain(u0.iter().flatten())
        .map(|x| x.to_bits())
        .collect();
    key.push(u0.len() as u64);
    key
}

/// [`optimize`] stopped because its result is no longer wanted (a job before it was taken, or
/// the refinement was interrupted).
#[derive(Clone, Copy, Debug)]
pub(super) struct Cancelled;

/// Whether a job of `first_taken` (stage 3, the candidate search) is still wanted: not when a
/// job before it has been taken, nor once the refinement is interrupted.
#[derive(Clone, Copy)]
pub(super) struct Cancel<'a> {
    /// The index of the first job taken so far (`usize::MAX`: none).
    pub first_taken: &'a AtomicUsize,
    /// This job's index.
    pub job: usize,
    /// Set when the refinement is to stop.
    pub interrupt: &'a AtomicBool,
}

/// No job taken: cancelled only by an interruption.
static NONE_TAKEN: AtomicUsize = AtomicUsize::new(usize::MAX);

impl<'a> Cancel<'a> {
    /// A job that is cancelled only when `interrupt` is set.
    pub fn on_interrupt(interrupt: &'a AtomicBool) -> Self {
        Cancel { first_taken: &NONE_TAKEN, job: 0, interrupt }
    }

    /// `Err` once a job before this one has been taken, or the refinement was interrupted.
    pub fn check(&self) -> Result<(), Cancelled> {
        if self.first_taken.load(Ordering::Relaxed) < self.job || self.interrupt.load(Ordering::Relaxed) {
            Err(Cancelled)
        } else {
            Ok(())
        }
    }
}

/// One horizon's optimization problem: the cost
/// `w max(0, d(x_T, target) - radius)^2 + lambda smoothness(U)` and how long to descend it.
pub(super) struct Objective<'c, 'p> {
    /// The task's limits and caps.
    pub p: &'c RefineProblem<'p>,
    /// Levenberg-Marquardt iterations at most.
    pub iterations: usize,
    /// Weight `w` of the squared distance beyond the radius.
    pub w: f64,
    /// Weight `lambda` of the squared command changes.
    pub lambda: f64,
    /// Barrier weight of the smoothed dynamics whose `A`, `B` are used.
    pub kappa: f64,
    /// The target pose.
    pub target: &'c GoalCost,
    /// The distance to the target within which only the command changes count.
    pub radius: f64,
    /// When to stop.
    pub stop: Stop,
}

impl<'c, 'p> Objective<'c, 'p> {
    /// The objective of the settings `s` (its weights and iterations) towards `target`.
    pub fn new(
        p: &'c RefineProblem<'p>,
        s: &RefineSettings,
        kappa: f64,
        target: &'c GoalCost,
        radius: f64,
        stop: Stop,
    ) -> Self {
        Objective {
            p,
            iterations: s.iterations,
            w: s.goal_weight,
            lambda: s.smoothness_weight,
            kappa,
            target,
            radius,
            stop,
        }
    }

    /// `w max(0, d - radius)^2 + lambda smoothness`, `d` the weighted distance of `end` to the
    /// target: inside the radius only the command changes count.
    fn cost(&self, end: &[f64], commands: &[Vec<f64>]) -> f64 {
        self.w * (self.target.distance(end) - self.radius).max(0.0).powi(2)
            + self.lambda * smoothness(commands)
    }
}

/// The Gauss-Newton system of one iteration over `n = T n_a` command coordinates:
/// `H = band + jac' jac` (the low-rank goal term, `n_v` rows of `jac`), the gradient `g` and the
/// diagonal of `H` (the damping's scale).
struct Normal {
    band: Band,
    jac: Vec<f64>,
    g: Vec<f64>,
    diag: Vec<f64>,
}

/// The iterate: the (fast) rollout of the current commands and its cost.
struct Iterate {
    states: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
    c: f64,
}

/// Levenberg-Marquardt on one horizon from `u0`, until `o.stop` (or `cancel`): the best (states,
/// commands, cost) found, as a fast rollout (see [`rollout`]; [`replayed`] gives the exact one),
/// and the iterations used.
pub(super) fn optimize(
    sim: &mut Simulator<'_>,
    o: &Objective<'_, '_>,
    start: &[f64],
    u0: &[Vec<f64>],
    cancel: Cancel<'_>,
) -> Result<Optimized, Cancelled> {
    let Some((states, u)) = rollout(sim, o.p, start, u0, true) else { return Ok(None) };
    let t = u.len();
    if t == 0 {
        return Ok(None);
    }
    let c = o.cost(&states[t], &u);
    let mut x = Iterate { states, u, c };
    let mut mu = 1e-3;
    let mut iterations = 0;
    let mut excess = o.stop.give_up.map(|a| vec![o.target.distance(&x.states[t]) - a]).unwrap_or_default();
    // The smoothed velocities of the last linearization: Newton starts from them (the rollout
    // has moved by one step of the optimization since).
    let mut warm: Vec<Vec<f64>> = vec![Vec::new(); t];
    let mut out = StepOutput::default();
    for _ in 0..o.iterations {
        cancel.check()?;
        iterations += 1;
        let Some(sens) = sensitivity(sim, o.kappa, &x, &mut warm, &mut out) else { return Ok(None) };
        let mut normal = normal_equations(sim, o, &x, &sens);
        hold_capped(o.p, &x, &mut normal, sim.model().n_u_obj, sim.model().n_a);
        let improved = damped_step(sim, o, start, &normal, &mut x, &mut mu, cancel)?;
        if crawls(o.stop, &mut excess, o.target.distance(&x.states[t])) || !improved {
            break;
        }
    }
    Ok(Some(((x.states, x.u), x.c, iterations)))
}

/// Whether a span candidate gives up (see [`Stop::give_up`]) now that its end is at `distance`
/// from the target; `excess` holds its distances beyond the accepted one so far.
fn crawls(stop: Stop, excess: &mut Vec<f64>, distance: f64) -> bool {
    let Some(accept) = stop.give_up else { return false };
    excess.push(distance - accept);
    let k = excess.len() - 1;
    k >= SLOW_WINDOW && excess[k] > 0.0 && excess[k] > SLOW_FACTOR * excess[k - SLOW_WINDOW]
}

/// The sensitivity `S = d x_k / d U` along the rollout at its end (rows `n_q`, columns
/// `T n_a`), forward through the smoothed steps' `A` and `B` (each step's Newton warm-started
/// from `warm`, which it updates; `out` is the steps' workspace); `None` when a smoothed step
/// fails.
fn sensitivity(
    sim: &mut Simulator<'_>,
    kappa: f64,
    x: &Iterate,
    warm: &mut [Vec<f64>],
    out: &mut StepOutput,
) -> Option<Vec<f64>> {
    let model = sim.model();
    let (nq, na) = (model.n_q, model.n_a);
    let t = x.u.len();
    let n = t * na;
    let mut sens = vec![0.0; nq * n];
    for k in 0..t {
        let req = StepRequest::smoothed(kappa, Gradients::AB);
        let from = Some(&warm[k][..]).filter(|w| !w.is_empty());
        if sim.step_into_from(&x.states[k], &x.u[k], &req, from, out).is_err() {
            return None;
        }
        warm[k].clone_from(&out.v);
        let (Some(a), Some(b)) = (out.a.as_ref(), out.b.as_ref()) else { return None };
        let mut next = vec![0.0; nq * n];
        for i in 0..nq {
            let ai = a.row(i);
            let row = &mut next[i * n..(i + 1) * n];
            for (l, &v) in ai.iter().enumerate() {
                if v != 0.0 {
                    for (r, s) in row.iter_mut().zip(&sens[l * n..(l + 1) * n]).take(k * na) {
                        *r += v * s;
                    }
                }
            }
            row[k * na..(k + 1) * na].copy_from_slice(b.row(i));
        }
        sens = next;
    }
    Some(sens)
}

/// The goal residual and its Jacobian (`n_v` rows of `n`): `r_i = sqrt(w W_i) (1 - radius / d)
/// e_i` (so `|r|^2 = w (d - radius)^2`) when `d > radius`, else 0; the Jacobian through
/// `G = E S_obj` (the error's), with the derivative of the scale:
/// `d(1 - radius/d) = radius / d^3 sum_j W_j e_j G_j`.
fn goal_residual(
    sim: &Simulator<'_>,
    o: &Objective<'_, '_>,
    end: &[f64],
    sens: &[f64],
    n: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (target, radius, w) = (o.target, o.radius, o.w);
    let nu = sim.model().n_u_obj;
    let nv = target.residual_len();
    let weights = target.residual_weights();
    let mut e = vec![0.0; nv];
    target.residual(end, &mut e);
    let d = target.distance(end);
    let mut jac = vec![0.0; nv * n];
    let mut r = vec![0.0; nv];
    let ej = error_jacobian(sim, target, end);
    let mut ge = vec![0.0; nv * n];
    for i in 0..nv {
        for j in 0..nu {
            let x = ej[i][j];
            if x != 0.0 {
                for (o, v) in ge[i * n..(i + 1) * n].iter_mut().zip(&sens[j * n..(j + 1) * n]) {
                    *o += x * v;
                }
            }
        }
    }
    if d <= radius {
        // Inside the radius the goal term is 0, but the model keeps it from moving the end:
        // residual 0, Jacobian that of sqrt(w W) e, so steps smooth the commands in the
        // directions that leave the end where it is (to first order).
        for i in 0..nv {
            let sw = (w * weights[i]).sqrt();
            for (o, g) in jac[i * n..(i + 1) * n].iter_mut().zip(&ge[i * n..(i + 1) * n]) {
                *o = sw * g;
            }
        }
    } else {
        let scale = 1.0 - radius / d;
        let mut dd = vec![0.0; n];
        for j in 0..nv {
            let c = weights[j] * e[j] * radius / (d * d * d);
            for (o, g) in dd.iter_mut().zip(&ge[j * n..(j + 1) * n]) {
                *o += c * g;
            }
        }
        for i in 0..nv {
            let sw = (w * weights[i]).sqrt();
            r[i] = sw * scale * e[i];
            for (k, o) in jac[i * n..(i + 1) * n].iter_mut().enumerate() {
                *o = sw * (scale * ge[i * n + k] + e[i] * dd[k]);
            }
        }
    }
    (jac, r)
}

/// `H = J'J + lambda D'D`, `g = J'r + lambda D'(D U)`. `D'D` couples a step's commands only with
/// its neighbours' (a band of half-width `n_a`) and `J'J` has rank `<= n_v`, so `H` is factorized
/// as a band plus a low-rank term (linear in the horizon).
fn normal_equations(sim: &Simulator<'_>, o: &Objective<'_, '_>, x: &Iterate, sens: &[f64]) -> Normal {
    let na = sim.model().n_a;
    let (t, lambda, nv) = (x.u.len(), o.lambda, o.target.residual_len());
    let n = t * na;
    let (jac, r) = goal_residual(sim, o, &x.states[t], sens, n);
    let u = &x.u;
    let mut band = Band::zeros(n, na);
    let mut g = vec![0.0; n];
    let mut diag = vec![0.0; n];
    for i in 0..nv {
        let row = &jac[i * n..(i + 1) * n];
        for a in 0..n {
            g[a] += row[a] * r[i];
            diag[a] += row[a] * row[a];
        }
    }
    for k in 0..t.saturating_sub(1) {
        for d in 0..na {
            let (i0, i1) = (k * na + d, (k + 1) * na + d);
            let diff = u[k + 1][d] - u[k][d];
            g[i0] -= lambda * diff;
            g[i1] += lambda * diff;
            band.add(i0, i0, lambda);
            band.add(i1, i1, lambda);
            band.add(i1, i0, -lambda);
            diag[i0] += lambda;
            diag[i1] += lambda;
        }
    }
    Normal { band, jac, g, diag }
}

/// Commands at their cap (`u_max` around the robot, or a joint limit) whose gradient pushes them
/// further out are held (the rollout would clamp them, so the model's decrease would not
/// happen): their rows leave the system, for a projected Gauss-Newton step on the others.
fn hold_capped(p: &RefineProblem<'_>, x: &Iterate, s: &mut Normal, nu: usize, na: usize) {
    let n = s.g.len();
    let nv = s.jac.len() / n.max(1);
    for k in 0..x.u.len() {
        for (dd, l) in p.limits.iter().enumerate() {
            let a = k * na + dd;
            let qa = x.states[k][nu + dd];
            let (lo, hi) = ((qa - p.u_max).max(l[0]), (qa + p.u_max).min(l[1]));
            let tol = 1e-9 * (1.0 + qa.abs());
            if (x.u[k][dd] <= lo + tol && s.g[a] > 0.0) || (x.u[k][dd] >= hi - tol && s.g[a] < 0.0) {
                s.band.clear_row(a);
                for i in 0..nv {
                    s.jac[i * n + a] = 0.0;
                }
                s.diag[a] = 1.0;
                s.g[a] = 0.0;
            }
        }
    }
}

/// Damped steps (the damping `mu` adapted) until one lowers the exact cost, which replaces the
/// iterate `x`, or the damping gives up: whether the cost fell by more than `o.stop`'s fraction.
fn damped_step(
    sim: &mut Simulator<'_>,
    o: &Objective<'_, '_>,
    start: &[f64],
    s: &Normal,
    x: &mut Iterate,
    mu: &mut f64,
    cancel: Cancel<'_>,
) -> Result<bool, Cancelled> {
    let (t, na) = (x.u.len(), sim.model().n_a);
    let nv = o.target.residual_len();
    for _ in 0..8 {
        let mut l = s.band.clone();
        for (a, d) in s.diag.iter().enumerate() {
            l.add(a, a, *mu * (1.0 + d));
        }
        let mut step: Vec<f64> = s.g.iter().map(|x| -x).collect();
        if !l.cholesky() || !solve_band_plus_low_rank(&l, &s.jac, nv, &mut step) {
            *mu *= 10.0;
            continue;
        }
        let trial: Vec<Vec<f64>> =
            (0..t).map(|k| (0..na).map(|d| x.u[k][d] + step[k * na + d]).collect()).collect();
        cancel.check()?;
        if let Some((ts, tu)) = rollout(sim, o.p, start, &trial, true) {
            let tc = o.cost(&ts[t], &tu);
            if tc < x.c {
                let rel = (x.c - tc) / x.c.max(1e-300);
                *x = Iterate { states: ts, u: tu, c: tc };
                *mu = (*mu / 3.0).max(1e-9);
                return Ok(rel > o.stop.min_rel);
            }
        }
        *mu *= 4.0;
    }
    Ok(false)
}
