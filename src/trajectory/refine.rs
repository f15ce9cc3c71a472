//! Refinement of a planned trajectory by trajectory optimization on the smoothed dynamics
//! (Pang et al. refine their RRT paths the same way, `refine_rrt_with_traj_opt.py`).
//!
//! The path is split at its regrasps into contact segments. Each segment's commands
//! `U = [u_1 .. u_T]` are optimized by Levenberg-Marquardt (Gauss-Newton with an adaptive
//! damping, the trust region) on
//!
//! `C(U) = w d(x_T, target) + lambda sum_k |u_{k+1} - u_k|^2`
//!
//! where `x_T` is the exact-dynamics rollout of `U` from the segment's start, `target` the
//! segment's end pose (the final goal for the last segment), `d` the goal-weighted squared
//! distance and the sum the command changes. The Jacobian of `x_T` comes from the smoothed
//! dynamics' `A` and `B` along the exact rollout (`dx_T/du_k = A_T .. A_{k+1} B_k`), so the
//! model is the smoothed one and every accepted step lowers the exact cost. Commands are kept
//! within the joint limits and within `u_max` of the robot's position at each step (the planner's
//! cap) while rolling out. Shorter horizons (fractions of the segment's steps, commands resampled
//! in time) are tried first.
//!
//! A refined segment is kept only when its exact end is at least as close to the target as the
//! original's (intermediate segments: within `segment_tolerance` of the original end pose, which
//! the original reaches exactly); the refined trajectory as a whole only when its final distance to
//! the goal is no worse than the original's and every regrasp state is free of penetration beyond
//! the planner's start tolerance. Otherwise the original is returned, with the reason.

use super::transition::transition;
use super::{Trajectory, TrajectoryStep};
use crate::dynamics::{Gradients, Simulator, StepRequest};
use crate::goal::GoalCost;
use crate::math::{cholesky_in_place, cholesky_solve_in_place};
use crate::model::{FieldError, check_nonnegative, check_positive};
use crate::planner::{PlannerSettings, RegraspMode, Regrasper};
use crate::sampler::SamplerSettings;
use crate::trajopt::TrajoptSettings;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// `[refine]`: settings of the trajectory refinement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineSettings {
    /// Levenberg-Marquardt iterations per horizon tried, >= 1.
    pub iterations: usize,
    /// Weight `w` of the goal-weighted squared distance to the segment's target (per unit of
    /// that distance), > 0.
    pub goal_weight: f64,
    /// Weight `lambda` of the squared command changes (per squared m or rad), >= 0.
    pub smoothness_weight: f64,
    /// Barrier weight of the smoothed dynamics whose `A`, `B` are used (velocity units), > 0;
    /// omitted: the task's `[trajopt] kappa`.
    pub kappa: Option<f64>,
    /// Horizons tried before the segment's own, as fractions of its steps in (0, 1), shortest
    /// first (the first one kept wins); empty: only the segment's own horizon.
    pub shorten: Vec<f64>,
    /// Weighted distance (same units as the planner's tolerance) within which an intermediate
    /// segment must end of the original segment's end pose, > 0; omitted: a hundredth of the
    /// planner's goal tolerance.
    pub segment_tolerance: Option<f64>,
    /// Goal-conditioned sampler regrasps tried when the refined trajectory still ends farther
    /// than the planner's tolerance from the goal (the last segment's optimization stalled),
    /// each reached by a transition motion and followed by a new optimized segment; >= 0.
    pub stall_regrasps: usize,
    /// Command steps of the segment optimized after a stall regrasp, >= 1.
    pub stall_steps: usize,
    /// Distance (m) a transition keeps between the robot and the object from lift-off to
    /// closing, > 0.
    pub clearance: f64,
    /// Seed of the sampler's draws at stall regrasps.
    pub seed: u64,
}

impl Default for RefineSettings {
    fn default() -> Self {
        RefineSettings {
            iterations: 30,
            goal_weight: 1e6,
            smoothness_weight: 1.0,
            kappa: None,
            shorten: vec![0.5, 0.7],
            segment_tolerance: None,
            stall_regrasps: 2,
            stall_steps: 10,
            clearance: 0.005,
            seed: 0,
        }
    }
}

impl RefineSettings {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.iterations == 0 {
            return Err(FieldError::new("refine.iterations", self.iterations, "must be >= 1"));
        }
        check_positive("refine.goal_weight", self.goal_weight)?;
        check_nonnegative("refine.smoothness_weight", self.smoothness_weight)?;
        if let Some(k) = self.kappa {
            check_positive("refine.kappa", k)?;
        }
        for &f in &self.shorten {
            if !(f > 0.0 && f < 1.0) {
                return Err(FieldError::new(
                    "refine.shorten",
                    &self.shorten,
                    "every fraction must be in (0, 1)",
                ));
            }
        }
        if let Some(t) = self.segment_tolerance {
            check_positive("refine.segment_tolerance", t)?;
        }
        if self.stall_steps == 0 {
            return Err(FieldError::new("refine.stall_steps", self.stall_steps, "must be >= 1"));
        }
        check_positive("refine.clearance", self.clearance)?;
        Ok(())
    }
}

/// What else the refinement needs from the task.
#[derive(Clone, Debug)]
pub struct RefineProblem<'a> {
    /// The final goal.
    pub goal: &'a GoalCost,
    /// Robot joint limits (`n_a` pairs).
    pub limits: Vec<[f64; 2]>,
    /// The task's sampler settings (stall regrasps; their budget from `planner`).
    pub sampler: &'a SamplerSettings,
    /// The task's one-step optimization settings: the command cap per step `u_max` (m or rad),
    /// the barrier weight used when the refinement settings give none, and the scoring of stall
    /// regrasp candidates.
    pub trajopt: &'a TrajoptSettings,
    /// The task's planner settings: the goal tolerance (weighted distance), the penetration
    /// allowed at a regrasp state (`start_penetration`, m), the regrasp budget and contact
    /// distance.
    pub planner: &'a PlannerSettings,
}

impl RefineProblem<'_> {
    fn u_max(&self) -> f64 {
        self.trajopt.u_max
    }
    fn tolerance(&self) -> f64 {
        self.planner.tolerance
    }
    fn penetration(&self) -> f64 {
        self.planner.start_penetration
    }
}

/// The outcome for one contact segment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SegmentReport {
    /// Segment index.
    pub segment: usize,
    /// Command steps before and after.
    pub steps_before: usize,
    /// Command steps after.
    pub steps_after: usize,
    /// Weighted distance of the segment's end to its target before (the original from its own
    /// start: 0 for intermediate segments) and after.
    pub distance_before: f64,
    /// Weighted distance after.
    pub distance_after: f64,
    /// Sum of squared command changes before.
    pub smoothness_before: f64,
    /// Sum of squared command changes after.
    pub smoothness_after: f64,
    /// Whether the refined segment was kept (else the original commands, re-simulated).
    pub refined: bool,
    /// This segment was added after the trajectory stalled: a goal-conditioned sampler regrasp,
    /// reached by a transition motion (`transition_steps` steps, counted in `steps_after`).
    pub stall_regrasp: bool,
    /// Steps of the transition motion into this segment.
    pub transition_steps: usize,
    /// Levenberg-Marquardt iterations over all horizons tried.
    pub iterations: usize,
    /// Wall time (s).
    pub time_s: f64,
}

/// Whether the refined trajectory replaced the original.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RefineStatus {
    /// The refined trajectory is returned.
    Refined,
    /// Its final distance to the goal was worse than the original's: the original is returned.
    WorseFinalDistance,
    /// A regrasp state penetrated after the segments before it moved: the original is returned.
    RegraspPenetrates,
    /// No segment improved, or the trajectory already has transition motions: the original is
    /// returned.
    Unchanged,
}

/// The whole refinement's report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefineReport {
    /// Outcome.
    pub status: RefineStatus,
    /// Per segment.
    pub segments: Vec<SegmentReport>,
    /// Command steps (0.1 s each with `h = 0.1`) before and after (regrasp steps not counted).
    pub steps_before: usize,
    /// Command steps after.
    pub steps_after: usize,
    /// Final weighted distance to the goal before and after (exact dynamics).
    pub final_distance_before: f64,
    /// Final distance after.
    pub final_distance_after: f64,
    /// Sum over segments of squared command changes, before and after.
    pub smoothness_before: f64,
    /// Smoothness after.
    pub smoothness_after: f64,
    /// Wall time (s).
    pub time_s: f64,
}

/// A rolled-out command sequence: the states (the start first) and the commands applied.
type Rollout = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// A contact segment: the state it starts from and its commands.
struct Segment {
    start: Vec<f64>,
    commands: Vec<Vec<f64>>,
}

/// Sum of squared changes between consecutive commands.
pub fn smoothness(commands: &[Vec<f64>]) -> f64 {
    commands.windows(2).map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (b - a).powi(2)).sum::<f64>()).sum()
}

/// The segments of a trajectory (split at regrasp steps), with their regrasp robot
/// configurations (`None` for the first).
fn segments(t: &Trajectory) -> Vec<(Option<Vec<f64>>, Segment)> {
    let mut out: Vec<(Option<Vec<f64>>, Segment)> = Vec::new();
    for (k, s) in t.steps.iter().enumerate() {
        if k == 0 || s.regrasp {
            let regrasp = (k > 0).then(|| s.q.clone());
            out.push((regrasp, Segment { start: s.q.clone(), commands: Vec::new() }));
        } else if let (Some(u), Some(last)) = (&s.u, out.last_mut()) {
            last.1.commands.push(u.clone());
        }
    }
    out
}

/// Rolls `commands` out from `start` under the exact step, each command first clamped to the
/// joint limits and to `u_max` around the robot's position; the states (`start` first) and the
/// commands applied, or `None` when a step fails.
fn rollout(
    sim: &mut Simulator<'_>,
    p: &RefineProblem<'_>,
    start: &[f64],
    commands: &[Vec<f64>],
) -> Option<Rollout> {
    let no = sim.model().n_u_obj;
    let mut states = vec![start.to_vec()];
    let mut applied = Vec::with_capacity(commands.len());
    for u in commands {
        let q = states.last()?;
        let u: Vec<f64> = u
            .iter()
            .zip(&q[no..])
            .zip(&p.limits)
            .map(|((u, qa), l)| u.clamp(qa - p.u_max(), qa + p.u_max()).clamp(l[0], l[1]))
            .collect();
        let out = sim.step(q, &u, &StepRequest::exact()).ok()?;
        if !out.status().is_ok() || out.q_next.iter().any(|x| !x.is_finite()) {
            return None;
        }
        states.push(out.q_next);
        applied.push(u);
    }
    Some((states, applied))
}

/// `w max(0, d - radius)^2 + lambda smoothness`, `d` the weighted distance of `end` to the
/// target: inside the radius only the command changes count.
fn cost(target: &GoalCost, radius: f64, w: f64, lambda: f64, end: &[f64], commands: &[Vec<f64>]) -> f64 {
    w * (target.distance(end) - radius).max(0.0).powi(2) + lambda * smoothness(commands)
}

/// `d e / d x_obj` (`n_v x n_u`) of the object error at `x`, by central differences with the
/// quaternion blocks renormalized (for planar objects it is `-I`; the 7 or fewer columns cost
/// nothing beside the dynamics).
fn error_jacobian(sim: &Simulator<'_>, target: &GoalCost, x: &[f64]) -> Vec<Vec<f64>> {
    let model = sim.model();
    let (nu, nv) = (model.n_u_obj, target.weights.len());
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
        target.error(&xp, &mut ep);
        target.error(&xm, &mut em);
        for i in 0..nv {
            cols[i][j] = (ep[i] - em[i]) / (2.0 * h);
        }
    }
    cols
}

/// Levenberg-Marquardt on one horizon from `u0`: the best (states, commands, cost) found and
/// the iterations used.
#[allow(clippy::too_many_arguments)]
fn optimize(
    sim: &mut Simulator<'_>,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
    kappa: f64,
    target: &GoalCost,
    radius: f64,
    start: &[f64],
    u0: &[Vec<f64>],
) -> Option<(Rollout, f64, usize)> {
    let model = sim.model();
    let (nq, na, nu) = (model.n_q, model.n_a, model.n_u_obj);
    let (w, lambda) = (s.goal_weight, s.smoothness_weight);
    let (mut states, mut u) = rollout(sim, p, start, u0)?;
    let t = u.len();
    if t == 0 {
        return None;
    }
    let n = t * na;
    let mut c = cost(target, radius, w, lambda, &states[t], &u);
    let mut mu = 1e-3;
    let mut iterations = 0;
    let nv = target.weights.len();
    let mut e = vec![0.0; nv];
    for _ in 0..s.iterations {
        iterations += 1;
        // Sensitivity S = d x_k / d U along the rollout (rows nq, columns n), forward.
        let mut sens = vec![0.0; nq * n];
        for k in 0..t {
            let out = sim.step(&states[k], &u[k], &StepRequest::smoothed(kappa, Gradients::AB)).ok()?;
            let (Some(a), Some(b)) = (out.a.as_ref(), out.b.as_ref()) else { return None };
            let mut next = vec![0.0; nq * n];
            for i in 0..nq {
                let ai = a.row(i);
                let row = &mut next[i * n..(i + 1) * n];
                for (l, &x) in ai.iter().enumerate() {
                    if x != 0.0 {
                        for (r, v) in row.iter_mut().zip(&sens[l * n..(l + 1) * n]).take(k * na) {
                            *r += x * v;
                        }
                    }
                }
                row[k * na..(k + 1) * na].copy_from_slice(b.row(i));
            }
            sens = next;
        }
        // Goal residual r_i = sqrt(w W_i) (1 - radius / d) e_i (so |r|^2 = w (d - radius)^2)
        // when d > radius, else 0; its Jacobian through G = E S_obj (the error's), with the
        // derivative of the scale: d(1 - radius/d) = radius / d^3 sum_j W_j e_j G_j.
        target.error(&states[t], &mut e);
        let d = target.distance(&states[t]);
        let mut jac = vec![0.0; nv * n];
        let mut r = vec![0.0; nv];
        if d > radius {
            let ej = error_jacobian(sim, target, &states[t]);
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
            let scale = 1.0 - radius / d;
            let mut dd = vec![0.0; n];
            for j in 0..nv {
                let c = target.weights[j] * e[j] * radius / (d * d * d);
                for (o, g) in dd.iter_mut().zip(&ge[j * n..(j + 1) * n]) {
                    *o += c * g;
                }
            }
            for i in 0..nv {
                let sw = (w * target.weights[i]).sqrt();
                r[i] = sw * scale * e[i];
                for (k, o) in jac[i * n..(i + 1) * n].iter_mut().enumerate() {
                    *o = sw * (scale * ge[i * n + k] + e[i] * dd[k]);
                }
            }
        }
        // H = J'J + lambda D'D, g = J'r + lambda D'(D U).
        let mut hm = vec![0.0; n * n];
        let mut g = vec![0.0; n];
        for i in 0..nv {
            let row = &jac[i * n..(i + 1) * n];
            for a in 0..n {
                if row[a] == 0.0 {
                    continue;
                }
                g[a] += row[a] * r[i];
                for b in 0..=a {
                    hm[a * n + b] += row[a] * row[b];
                }
            }
        }
        for k in 0..t.saturating_sub(1) {
            for d in 0..na {
                let (i0, i1) = (k * na + d, (k + 1) * na + d);
                let diff = u[k + 1][d] - u[k][d];
                g[i0] -= lambda * diff;
                g[i1] += lambda * diff;
                hm[i0 * n + i0] += lambda;
                hm[i1 * n + i1] += lambda;
                hm[i1 * n + i0] -= lambda;
            }
        }
        // Damped steps until one lowers the exact cost (or the damping gives up).
        let mut improved = false;
        for _ in 0..8 {
            let mut l = hm.clone();
            for a in 0..n {
                l[a * n + a] += mu * (1.0 + hm[a * n + a]);
            }
            if !cholesky_in_place(&mut l, n) {
                mu *= 10.0;
                continue;
            }
            let mut step: Vec<f64> = g.iter().map(|x| -x).collect();
            cholesky_solve_in_place(&l, n, &mut step);
            let trial: Vec<Vec<f64>> =
                (0..t).map(|k| (0..na).map(|d| u[k][d] + step[k * na + d]).collect()).collect();
            if let Some((ts, tu)) = rollout(sim, p, start, &trial) {
                let tc = cost(target, radius, w, lambda, &ts[t], &tu);
                if tc < c {
                    let rel = (c - tc) / c.max(1e-300);
                    (states, u, c) = (ts, tu, tc);
                    mu = (mu / 3.0).max(1e-9);
                    improved = rel > 1e-9;
                    break;
                }
            }
            mu *= 4.0;
        }
        if !improved {
            break;
        }
    }
    Some(((states, u), c, iterations))
}

/// Trajectory steps of `(state, command)` pairs in `segment` (times set at the end).
fn command_steps<'a>(
    pairs: impl Iterator<Item = (&'a Vec<f64>, &'a Vec<f64>)>,
    segment: usize,
    transition: bool,
) -> impl Iterator<Item = TrajectoryStep> {
    pairs.map(move |(q, u)| TrajectoryStep {
        t: 0.0,
        q: q.clone(),
        u: Some(u.clone()),
        segment,
        regrasp: false,
        transition,
    })
}

/// Commands resampled to `steps` steps (nearest in normalized time).
fn resample(commands: &[Vec<f64>], steps: usize) -> Vec<Vec<f64>> {
    let t = commands.len();
    (0..steps).map(|j| commands[((j + 1) * t).div_ceil(steps).saturating_sub(1).min(t - 1)].clone()).collect()
}

/// Refines `traj` (see the module documentation). `sim` must be the task's simulator.
pub fn refine(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
) -> (Trajectory, RefineReport) {
    let clock = Instant::now();
    let model = sim.model();
    let no = model.n_u_obj;
    let kappa = s.kappa.unwrap_or(p.trajopt.kappa);
    let seg_tol = s.segment_tolerance.unwrap_or(0.01 * p.tolerance());
    let last_state = |t: &Trajectory| t.steps.last().map(|x| x.q.clone()).unwrap_or_default();
    let count = |t: &Trajectory| t.steps.iter().filter(|s| s.u.is_some()).count();
    if traj.steps.iter().any(|st| st.transition) {
        // Already refined (it has transition motions): returned as it is.
        let d = p.goal.distance(&last_state(traj));
        let count = count(traj);
        let sm: f64 = traj.segment_commands().iter().map(|c| smoothness(c)).sum();
        let report = RefineReport {
            status: RefineStatus::Unchanged,
            segments: Vec::new(),
            steps_before: count,
            steps_after: count,
            final_distance_before: d,
            final_distance_after: d,
            smoothness_before: sm,
            smoothness_after: sm,
            time_s: clock.elapsed().as_secs_f64(),
        };
        return (traj.clone(), report);
    }
    let segs = segments(traj);
    let final_before = p.goal.distance(&last_state(traj));
    let mut steps: Vec<TrajectoryStep> = Vec::new();
    let mut reports = Vec::new();
    let mut status = RefineStatus::Refined;
    let mut current: Vec<f64> = traj.steps[0].q.clone();
    let mut adm = crate::sampler::Admissible::new(model, p.limits.clone(), 0.0);
    let mut admissible = |q: &[f64]| adm.min_phi(&q[..no], &q[no..]) >= -p.penetration() - 1e-12;
    // The next regrasp's state with the object at `end`, when there is a next segment.
    let next_regrasp = |i: usize, end: &[f64]| -> Option<Vec<f64>> {
        segs.get(i + 1).map(|(_, next)| {
            let mut q = next.start.clone();
            q[..no].copy_from_slice(&end[..no]);
            q
        })
    };
    for (i, (regrasp, seg)) in segs.iter().enumerate() {
        let seg_clock = Instant::now();
        let last = i + 1 == segs.len();
        // The segment starts at the regrasp configuration with the object where it is now.
        let mut start = seg.start.clone();
        start[..no].copy_from_slice(&current[..no]);
        if regrasp.is_some() && !admissible(&start) {
            status = RefineStatus::RegraspPenetrates;
        }
        steps.push(TrajectoryStep {
            t: 0.0,
            q: start.clone(),
            u: None,
            segment: i,
            regrasp: regrasp.is_some(),
            transition: false,
        });
        // The original segment from its own start: its end is the target of an intermediate
        // segment.
        let original = rollout(sim, p, &seg.start, &seg.commands);
        let original_end =
            original.as_ref().map_or(seg.start.clone(), |(x, _)| x.last().cloned().unwrap_or_default());
        let target = if last { p.goal.clone() } else { p.goal.towards(&original_end[..no]) };
        let before = target.distance(&original_end);
        // Kept when within `accept` of the target; optimized towards `radius` inside it.
        let accept = if last { before.max(0.0) } else { seg_tol };
        let radius = 0.5 * accept;
        let mut best: Option<Rollout> = None;
        let mut iterations = 0;
        if !seg.commands.is_empty() {
            let t = seg.commands.len();
            let mut horizons: Vec<usize> =
                s.shorten.iter().map(|f| ((f * t as f64).ceil() as usize).clamp(1, t)).collect();
            horizons.push(t);
            horizons.dedup();
            for h in horizons {
                let u0 = resample(&seg.commands, h);
                if let Some(((xs, us), _, it)) = optimize(sim, p, s, kappa, &target, radius, &start, &u0) {
                    iterations += it;
                    let end = xs.last().unwrap_or(&start);
                    let d = target.distance(end);
                    let smoother = smoothness(&us) <= smoothness(&seg.commands);
                    let regrasp_ok = next_regrasp(i, end).is_none_or(|q| admissible(&q));
                    if d <= accept + 1e-12 && (h < t || smoother) && regrasp_ok {
                        best = Some((xs, us));
                        break;
                    }
                }
            }
        }
        let refined = best.is_some();
        // Not refined, but started where the original did not (a refined segment before it
        // moved the object): track the original end with the original horizon, no smoothing
        // term, so that the next regrasp stays admissible.
        let moved = start != seg.start;
        if best.is_none() && moved && !seg.commands.is_empty() {
            let tracking = RefineSettings { smoothness_weight: 0.0, ..s.clone() };
            if let Some(((xs, us), _, it)) =
                optimize(sim, p, &tracking, kappa, &target, radius, &start, &seg.commands)
            {
                iterations += it;
                let end = xs.last().unwrap_or(&start);
                let regrasp_ok = next_regrasp(i, end).is_none_or(|q| admissible(&q));
                if target.distance(end) <= accept + 1e-12 && regrasp_ok {
                    best = Some((xs, us));
                }
            }
        }
        let (xs, us) = match (best, original) {
            (Some(b), _) => b,
            (None, Some(o)) if !moved => o,
            (None, _) => rollout(sim, p, &start, &seg.commands).unwrap_or((vec![start.clone()], Vec::new())),
        };
        steps.extend(command_steps(xs.iter().skip(1).zip(&us), i, false));
        current = xs.last().cloned().unwrap_or(start);
        reports.push(SegmentReport {
            segment: i,
            steps_before: seg.commands.len(),
            steps_after: us.len(),
            distance_before: before,
            distance_after: target.distance(&current),
            smoothness_before: smoothness(&seg.commands),
            smoothness_after: smoothness(&us),
            refined,
            stall_regrasp: false,
            transition_steps: 0,
            iterations,
            time_s: seg_clock.elapsed().as_secs_f64(),
        });
    }
    // Stalled: the trajectory ends outside the goal tolerance. Regrasp with the goal-conditioned
    // sampler at the end state, move there by a transition, and optimize a new segment.
    let planner = PlannerSettings { regrasp: RegraspMode::Goal, ..p.planner.clone() };
    let dynamics = sim.settings().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    for _ in 0..s.stall_regrasps {
        let before = p.goal.distance(&current);
        if before <= p.tolerance() {
            break;
        }
        let seg_clock = Instant::now();
        let mut regrasper = Regrasper::new(model, &dynamics, p.trajopt, p.sampler, &planner, p.goal.clone());
        let Some(qa) = regrasper.regrasp(&current[..no], &p.goal.goal, &mut rng) else { break };
        let Some(moves) =
            transition(sim, &p.limits, p.u_max(), s.clearance, p.penetration(), &current, &qa, &mut rng)
        else {
            break;
        };
        let start = moves.last().map_or_else(|| current.clone(), |(q, _)| q.clone());
        let hold = vec![start[no..].to_vec(); s.stall_steps];
        let Some(((xs, us), _, iterations)) =
            optimize(sim, p, s, kappa, p.goal, 0.5 * p.tolerance(), &start, &hold)
        else {
            break;
        };
        let after = p.goal.distance(xs.last().unwrap_or(&start));
        if after >= before {
            break;
        }
        let segment = steps.last().map_or(0, |st| st.segment) + 1;
        steps.extend(command_steps(moves.iter().map(|(q, u)| (q, u)), segment, true));
        steps.extend(command_steps(xs.iter().skip(1).zip(&us), segment, false));
        current = xs.last().cloned().unwrap_or(start);
        reports.push(SegmentReport {
            segment,
            steps_before: 0,
            steps_after: moves.len() + us.len(),
            distance_before: before,
            distance_after: after,
            smoothness_before: 0.0,
            smoothness_after: smoothness(&us),
            refined: true,
            stall_regrasp: true,
            transition_steps: moves.len(),
            iterations,
            time_s: seg_clock.elapsed().as_secs_f64(),
        });
    }
    for (k, st) in steps.iter_mut().enumerate() {
        st.t = k as f64 * traj.h;
    }
    let refined = Trajectory { steps, ..traj.clone() };
    let final_after = p.goal.distance(&last_state(&refined));
    if status == RefineStatus::Refined && final_after > final_before + 1e-12 {
        status = RefineStatus::WorseFinalDistance;
    }
    if status == RefineStatus::Refined && !reports.iter().any(|r| r.refined) {
        status = RefineStatus::Unchanged;
    }
    let smooth_total = |f: &dyn Fn(&SegmentReport) -> f64| reports.iter().map(f).sum::<f64>();
    let out = if status == RefineStatus::Refined { refined } else { traj.clone() };
    let report = RefineReport {
        status,
        steps_before: count(traj),
        steps_after: count(&out),
        final_distance_before: final_before,
        final_distance_after: p.goal.distance(&last_state(&out)),
        smoothness_before: smooth_total(&|r| r.smoothness_before),
        smoothness_after: if status == RefineStatus::Refined {
            smooth_total(&|r| r.smoothness_after)
        } else {
            smooth_total(&|r| r.smoothness_before)
        },
        segments: reports,
        time_s: clock.elapsed().as_secs_f64(),
    };
    (out, report)
}
