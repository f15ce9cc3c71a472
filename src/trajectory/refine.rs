//! Refinement of a planned trajectory by trajectory optimization on the smoothed dynamics
//! (Pang et al. refine their RRT paths the same way, `refine_rrt_with_traj_opt.py`).
//!
//! The path is split at its regrasps into contact segments, and each segment is first cut where
//! its object has settled: within a tenth of `segment_tolerance` of its end pose (RRT extensions
//! often end with the robot wandering off, or the object creeping the last micrometres, before
//! the next regrasp teleports the robot). Then, from the first segment on, one optimized segment
//! replaces a run of up to `merge` original segments (the longest run first, the regrasps inside
//! it dropped): its commands `U = [u_1 .. u_T]` are optimized by Levenberg-Marquardt
//! (Gauss-Newton with an adaptive damping, the trust region) on
//!
//! `C(U) = w max(0, d(x_T, target) - r)^2 + lambda sum_k |u_{k+1} - u_k|^2`
//!
//! where `x_T` is the exact-dynamics rollout of `U` from the run's first regrasp, `target` the
//! run's last original end pose (the final goal for the last segment), `d` the goal-weighted
//! distance and the sum the command changes. The Jacobian of `x_T` comes from the smoothed
//! dynamics' `A` and `B` along the exact rollout (`dx_T/du_k = A_T .. A_{k+1} B_k`; each
//! smoothed step's Newton starts from its velocity at the previous iteration), so the model is
//! the smoothed one and every accepted step lowers the exact cost. The optimization's own
//! rollouts use the fast exact step ([`StepRequest::fast`]: contact subsets, tolerance 1e-9,
//! several times faster on the planar hand's 51 contacts in range); a candidate that passes the
//! checks below is rolled out again under the exact step and checked again, so what is kept
//! replays bit for bit. Commands are kept within the joint limits and within a cap of the
//! robot's position at each step (`max_speed h`, or the planner's `u_max`) while rolling out,
//! and commands at that cap are held in a step that would push them further (a projected step). The Gauss-Newton matrix is a band (command
//! changes couple neighbouring steps) plus a term of the object's rank, solved in time linear in
//! the horizon. Horizons of `shorten` fractions of the run's steps are tried before its own; a
//! candidate gives up when its distance beyond the accepted one stops falling. The first kept
//! candidate is optimized again from its original commands low-pass filtered (`low_pass`), and
//! the smoothest kept result wins.
//!
//! A run is kept when its exact end is within `segment_tolerance` of the original end pose (the
//! last: no farther from the goal than the original's end) and the next regrasp is free of
//! penetration beyond the planner's start tolerance. A segment whose start moved (because the
//! one before it was refined) and that cannot be brought back to its original end undoes the
//! refinements back to the last segment that started where its original did. The refined
//! trajectory as a whole is kept only when its final distance to the goal is no worse than the
//! original's and every regrasp state is admissible; otherwise the refinement is retried with
//! `merge = 1`, then without shorter horizons, then with only the cuts, and the original is
//! returned with the reason if none succeeds. Up to `passes - 1` further passes refine the
//! result again (its merged segments merge further; the intermediate targets are then the
//! previous pass's end poses, the last one still the original's final distance), each kept
//! while it lowers steps times smoothness; `variants` repeats the whole with fewer low-pass
//! guesses and keeps the best.
//!
//! Candidates are optimized in parallel: the workers pull them in a fixed order from a shared
//! queue, the ones after a kept one are cancelled, and the first kept one in that order wins, so
//! the result does not depend on the thread count. Optimizations are memoized by their inputs
//! across passes and variants (they are pure functions of them).
//!
//! When the refined trajectory still ends outside the goal tolerance, contact-sampling
//! trajectory optimization continues from its end: optimized chunks in the current contact while
//! they make progress, and goal-conditioned sampler regrasps reached by transition motions when
//! they stall (`sampled_segments`).

use super::transition::transition;
use super::{Trajectory, TrajectoryStep};
use crate::dynamics::{Gradients, Simulator, StepOutput, StepRequest};
use crate::goal::GoalCost;
use crate::math::{Band, solve_band_plus_low_rank};
use crate::model::{FieldError, check_nonnegative, check_positive};
use crate::planner::{PlannerSettings, RegraspMode, Regrasper};
use crate::sampler::Admissible;
use crate::sampler::SamplerSettings;
use crate::trajopt::TrajoptSettings;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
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
    /// Most consecutive original segments one refined segment may replace (optimized from the
    /// first's regrasp to the last's end, the regrasps between them dropped), >= 1.
    pub merge: usize,
    /// Weighted distance (same units as the planner's tolerance) within which an intermediate
    /// segment must end of the original segment's end pose, > 0; omitted: a hundredth of the
    /// planner's goal tolerance.
    pub segment_tolerance: Option<f64>,
    /// Goal-conditioned sampler regrasps allowed when the refined trajectory still ends farther
    /// than the planner's tolerance from the goal: the optimization goes on from its end in
    /// chunks of `stall_steps` commands, and each chunk that stalls (ends less than 5% closer)
    /// is replaced by a regrasp, reached by a transition motion, and a chunk from it; >= 0.
    pub stall_regrasps: usize,
    /// Command steps of each chunk optimized after the refined trajectory stalled, >= 1.
    pub stall_steps: usize,
    /// Distance (m) a transition keeps between the robot and the object from lift-off to
    /// closing, > 0.
    pub clearance: f64,
    /// Seed of the sampler's draws at stall regrasps.
    pub seed: u64,
    /// Refinement passes, >= 1: each further pass refines the previous pass's output (its
    /// merged segments can merge again, and its smoother commands start the optimization) and
    /// is kept while it has no more steps and a lower product of steps and smoothness (the
    /// smoothness of a straight motion times its steps does not change with its speed).
    pub passes: usize,
    /// Cap on the speed of the refined commands (m/s or rad/s per coordinate): each command is
    /// kept within `max_speed h` of the robot's position at its step, > 0; omitted: the
    /// planner's cap `[trajopt] u_max` per step. Pang et al. refine with a looser cap than their
    /// RRT's step (Allegro hand: 5 rad/s against 0.2 rad per 0.1 s step).
    pub max_speed: Option<f64>,
    /// Further initial guesses at the span and horizon kept: the original commands filtered
    /// this many times by the kernel `[1/4, 1/2, 1/4]` (a zig-zag the planner took need not be
    /// the local optimum's); the smoothest result kept wins. Empty: none.
    pub low_pass: Vec<usize>,
    /// Complete refinements run, >= 1: the `k`-th (from 0) without the last `k` entries of
    /// `low_pass` (at most `low_pass.len() + 1`). The one with the lower steps times
    /// smoothness is returned (a refinement is a chain of local choices, and a small change
    /// early on leads elsewhere); their optimizations shared until they differ.
    pub variants: usize,
}

impl Default for RefineSettings {
    fn default() -> Self {
        RefineSettings {
            iterations: 30,
            goal_weight: 1e6,
            smoothness_weight: 1.0,
            kappa: None,
            shorten: vec![0.4, 0.55, 0.7],
            merge: 3,
            segment_tolerance: None,
            stall_regrasps: 2,
            stall_steps: 10,
            clearance: 0.005,
            seed: 0,
            passes: 8,
            max_speed: None,
            low_pass: vec![1, 2, 4],
            variants: 1,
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
        if self.merge == 0 {
            return Err(FieldError::new("refine.merge", self.merge, "must be >= 1"));
        }
        if let Some(v) = self.max_speed {
            check_positive("refine.max_speed", v)?;
        }
        if self.variants == 0 {
            return Err(FieldError::new("refine.variants", self.variants, "must be >= 1"));
        }
        if self.passes == 0 {
            return Err(FieldError::new("refine.passes", self.passes, "must be >= 1"));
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
    /// The task's one-step optimization settings: the barrier weight used when the refinement
    /// settings give none, and the scoring of stall regrasp candidates.
    pub trajopt: &'a TrajoptSettings,
    /// Cap on `|u - q_a|` per coordinate and step of the refined commands (m or rad per step of
    /// length `h`): `[refine] max_speed h`, or the planner's `[trajopt] u_max`.
    pub u_max: f64,
    /// The task's planner settings: the goal tolerance (weighted distance), the penetration
    /// allowed at a regrasp state (`start_penetration`, m), the regrasp budget and contact
    /// distance.
    pub planner: &'a PlannerSettings,
}

impl RefineProblem<'_> {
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
    /// Segment index in the refined trajectory.
    pub segment: usize,
    /// The original segments `[first, last]` this one replaces (one optimized segment from the
    /// first's regrasp to the last's end pose, the regrasps between them dropped); `None` for a
    /// segment added at a stall.
    pub original_segments: Option<[usize; 2]>,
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
    /// Sum of squared command changes within the transition motion (not in `smoothness_after`,
    /// which is that of the commands in contact, the ones an original segment has).
    pub transition_smoothness: f64,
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
    /// Refinements run (see [`refine`]) in the first pass: 1, or up to 4 when the first had to
    /// keep the original.
    pub attempts: usize,
    /// Passes kept (see [`RefineSettings::passes`]): 1 or more when refined.
    pub passes: usize,
    /// Wall time (s).
    pub time_s: f64,
}

/// A rolled-out command sequence: the states (the start first) and the commands applied.
type Rollout = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// What [`optimize`] found: the rollout, its cost and the iterations used.
type Optimized = Option<(Rollout, f64, usize)>;

/// A contact segment: the state it starts from and its commands.
struct Segment {
    start: Vec<f64>,
    commands: Vec<Vec<f64>>,
}

/// Where a refined segment begins in the output: the steps and reports before it, its first
/// original segment, and whether it started where that original did.
#[derive(Clone, Copy)]
struct Mark {
    steps: usize,
    reports: usize,
    first: usize,
    unmoved: bool,
}

/// Starts a refined segment at original segment `first`'s regrasp configuration `regrasp`
/// (the start state for the first) with the object where `current` has it: its mark and its
/// first step. Returns that state and the segment's index.
fn begin_segment(
    steps: &mut Vec<TrajectoryStep>,
    marks: &mut Vec<Mark>,
    reports: usize,
    first: usize,
    regrasp: &[f64],
    current: &[f64],
    no: usize,
) -> (Vec<f64>, usize) {
    let mut start = regrasp.to_vec();
    start[..no].copy_from_slice(&current[..no]);
    marks.push(Mark { steps: steps.len(), reports, first, unmoved: start == regrasp });
    let segment = steps.last().map_or(0, |st| st.segment + usize::from(first > 0));
    steps.push(TrajectoryStep {
        t: 0.0,
        q: start.clone(),
        u: None,
        segment,
        regrasp: first > 0,
        transition: false,
    });
    (start, segment)
}

/// Sum of squared changes between consecutive commands.
pub fn smoothness(commands: &[Vec<f64>]) -> f64 {
    commands.windows(2).map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (b - a).powi(2)).sum::<f64>()).sum()
}

/// The segments of a trajectory, split at regrasp steps (each starts at the first state or at
/// a regrasp state).
fn segments(t: &Trajectory) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for (k, s) in t.steps.iter().enumerate() {
        if k == 0 || s.regrasp {
            out.push(Segment { start: s.q.clone(), commands: Vec::new() });
        } else if let (Some(u), Some(last)) = (&s.u, out.last_mut()) {
            last.commands.push(u.clone());
        }
    }
    out
}

/// Rolls `commands` out from `start` under the exact step, each command first clamped to the
/// joint limits and to `u_max` around the robot's position; the states (`start` first) and the
/// commands applied, or `None` when a step fails. `fast`: with the fast exact step
/// ([`StepRequest::fast`]), the optimization's own rollouts. Those agree with the exact step's to
/// about the solver tolerance, not bit for bit, so what is kept is rolled out again without it
/// ([`replayed`]).
fn rollout(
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
        let u: Vec<f64> = u
            .iter()
            .zip(&q[no..])
            .zip(&p.limits)
            .map(|((u, qa), l)| u.clamp(qa - p.u_max, qa + p.u_max).clamp(l[0], l[1]))
            .collect();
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
fn replayed(sim: &mut Simulator<'_>, p: &RefineProblem<'_>, start: &[f64], r: &Optimized) -> Optimized {
    let ((_, us), c, it) = r.as_ref()?;
    rollout(sim, p, start, us, false).map(|x| (x, *c, *it))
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

/// When [`optimize`] stops.
#[derive(Clone, Copy)]
struct Stop {
    /// An iteration lowered the cost by less than this fraction.
    min_rel: f64,
    /// A candidate span that must end within this distance of its target: it gives up when its
    /// distance beyond it has not fallen by the factor [`SLOW_FACTOR`] over [`SLOW_WINDOW`]
    /// iterations (most candidates fail, and those crawl).
    give_up: Option<f64>,
}

/// A span candidate's [`Stop`] for the accepted distance `accept`.
fn span_stop(accept: f64) -> Stop {
    Stop { min_rel: SPAN_MIN_DECREASE, give_up: Some(accept) }
}

/// Repairs and stall chunks run until the cost stops falling.
const CONVERGE: Stop = Stop { min_rel: 1e-9, give_up: None };

/// Results of [`optimize`] by their inputs (see [`memo_key`]): a further pass or variant tries
/// many candidates again (segments left as they were), and `optimize` is a pure function of
/// them (the settings are fixed within one [`refine`]).
#[derive(Default)]
struct Memo(Mutex<std::collections::HashMap<Vec<u64>, Optimized>>);

impl Memo {
    /// The result stored under `key`, or `f()` stored under it (unless cancelled).
    fn get_or(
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
fn memo_key(scalars: &[f64], target: &GoalCost, start: &[f64], u0: &[Vec<f64>]) -> Vec<u64> {
    let mut key: Vec<u64> = scalars
        .iter()
        .chain(&target.goal)
        .chain(start)
        .chain(u0.iter().flatten())
        .map(|x| x.to_bits())
        .collect();
    key.push(u0.len() as u64);
    key
}

/// Levenberg-Marquardt on one horizon from `u0`, until `stop` (or `cancel`): the best (states,
/// commands, cost) found, as a fast rollout (see [`rollout`]; [`replayed`] gives the exact one),
/// and the iterations used.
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
    stop: Stop,
    cancel: Cancel<'_>,
) -> Result<Optimized, Cancelled> {
    let model = sim.model();
    let (nq, na, nu) = (model.n_q, model.n_a, model.n_u_obj);
    let (w, lambda) = (s.goal_weight, s.smoothness_weight);
    let Some((mut states, mut u)) = rollout(sim, p, start, u0, true) else { return Ok(None) };
    let t = u.len();
    if t == 0 {
        return Ok(None);
    }
    let n = t * na;
    let mut c = cost(target, radius, w, lambda, &states[t], &u);
    let mut mu = 1e-3;
    let mut iterations = 0;
    let nv = target.weights.len();
    let mut e = vec![0.0; nv];
    let mut excess = stop.give_up.map(|a| vec![target.distance(&states[t]) - a]).unwrap_or_default();
    // The smoothed velocities of the last linearization: Newton starts from them (the rollout
    // has moved by one step of the optimization since).
    let mut warm: Vec<Vec<f64>> = vec![Vec::new(); t];
    let mut out = StepOutput::default();
    for _ in 0..s.iterations {
        cancel.check()?;
        iterations += 1;
        // Sensitivity S = d x_k / d U along the rollout (rows nq, columns n), forward.
        let mut sens = vec![0.0; nq * n];
        for k in 0..t {
            let req = StepRequest::smoothed(kappa, Gradients::AB);
            let from = Some(&warm[k][..]).filter(|w| !w.is_empty());
            if sim.step_into_from(&states[k], &u[k], &req, from, &mut out).is_err() {
                return Ok(None);
            }
            warm[k].clone_from(&out.v);
            let (Some(a), Some(b)) = (out.a.as_ref(), out.b.as_ref()) else { return Ok(None) };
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
        if d <= radius {
            // Inside the radius the goal term is 0, but the model keeps it from moving the end:
            // residual 0, Jacobian that of sqrt(w W) e, so steps smooth the commands in the
            // directions that leave the end where it is (to first order).
            for i in 0..nv {
                let sw = (w * target.weights[i]).sqrt();
                for (o, g) in jac[i * n..(i + 1) * n].iter_mut().zip(&ge[i * n..(i + 1) * n]) {
                    *o = sw * g;
                }
            }
        } else {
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
        // H = J'J + lambda D'D, g = J'r + lambda D'(D U). D'D couples a step's commands only
        // with its neighbours' (a band of half-width n_a) and J'J has rank <= n_v, so H is
        // factorized as a band plus a low-rank term (linear in the horizon).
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
        // Commands at their cap (u_max around the robot, or a joint limit) whose gradient
        // pushes them further out are held (the rollout would clamp them, so the model's
        // decrease would not happen): a projected Gauss-Newton step on the others.
        for k in 0..t {
            for (dd, l) in p.limits.iter().enumerate() {
                let a = k * na + dd;
                let qa = states[k][nu + dd];
                let (lo, hi) = ((qa - p.u_max).max(l[0]), (qa + p.u_max).min(l[1]));
                let tol = 1e-9 * (1.0 + qa.abs());
                if (u[k][dd] <= lo + tol && g[a] > 0.0) || (u[k][dd] >= hi - tol && g[a] < 0.0) {
                    band.clear_row(a);
                    for i in 0..nv {
                        jac[i * n + a] = 0.0;
                    }
                    diag[a] = 1.0;
                    g[a] = 0.0;
                }
            }
        }
        // Damped steps until one lowers the exact cost (or the damping gives up).
        let mut improved = false;
        for _ in 0..8 {
            let mut l = band.clone();
            for (a, d) in diag.iter().enumerate() {
                l.add(a, a, mu * (1.0 + d));
            }
            let mut step: Vec<f64> = g.iter().map(|x| -x).collect();
            if !l.cholesky() || !solve_band_plus_low_rank(&l, &jac, nv, &mut step) {
                mu *= 10.0;
                continue;
            }
            let trial: Vec<Vec<f64>> =
                (0..t).map(|k| (0..na).map(|d| u[k][d] + step[k * na + d]).collect()).collect();
            cancel.check()?;
            if let Some((ts, tu)) = rollout(sim, p, start, &trial, true) {
                let tc = cost(target, radius, w, lambda, &ts[t], &tu);
                if tc < c {
                    let rel = (c - tc) / c.max(1e-300);
                    (states, u, c) = (ts, tu, tc);
                    mu = (mu / 3.0).max(1e-9);
                    improved = rel > stop.min_rel;
                    break;
                }
            }
            mu *= 4.0;
        }
        if let Some(accept) = stop.give_up {
            excess.push(target.distance(&states[t]) - accept);
            let k = excess.len() - 1;
            if k >= SLOW_WINDOW && excess[k] > 0.0 && excess[k] > SLOW_FACTOR * excess[k - SLOW_WINDOW] {
                break;
            }
        }
        if !improved {
            break;
        }
    }
    Ok(Some(((states, u), c, iterations)))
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

/// An initial guess of `steps` commands for a span whose original took `span` steps, of which
/// `commands` (its first segment's, from the same regrasp) are the first: those commands
/// resampled to their share of the steps, then continued at their final velocity.
fn extend(commands: &[Vec<f64>], steps: usize, span: usize) -> Vec<Vec<f64>> {
    let own = (commands.len() * steps).div_ceil(span.max(1)).clamp(1, steps);
    let mut out = resample(commands, own);
    let more = continued(&out, steps - own);
    out.extend(more);
    out
}

/// The optimization's target radius, as a fraction of the distance within which a segment is
/// kept (the margin absorbs the model's error near the end).
const RADIUS: f64 = 0.8;

/// The relative cost decrease below which the optimization of a span stops (many spans are
/// tried; one that crawls is not going to reach its target). Repairs and stall chunks run on to
/// 1e-9.
const SPAN_MIN_DECREASE: f64 = 1e-3;

/// A span candidate gives up when its distance beyond the accepted one has not fallen by this
/// factor over [`SLOW_WINDOW`] iterations.
const SLOW_FACTOR: f64 = 0.7;
/// See [`SLOW_FACTOR`].
const SLOW_WINDOW: usize = 3;

/// Fraction of the segment tolerance within which an original segment's object has settled at
/// its end pose (the steps after are cut).
const SETTLED: f64 = 0.1;

/// Relative decrease of steps times smoothness below which a further pass is not kept.
const PASS_MIN_DECREASE: f64 = 1e-3;

/// Relative decrease of the distance to the goal below which an optimized chunk has stalled.
const MIN_PROGRESS: f64 = 0.05;

/// `steps` commands continuing `prev` at its final velocity.
fn continued(prev: &[Vec<f64>], steps: usize) -> Vec<Vec<f64>> {
    let n = prev.len();
    let last = &prev[n - 1];
    let v: Vec<f64> = if n >= 2 {
        last.iter().zip(&prev[n - 2]).map(|(a, b)| a - b).collect()
    } else {
        vec![0.0; last.len()]
    };
    (1..=steps).map(|k| last.iter().zip(&v).map(|(a, b)| a + k as f64 * b).collect()).collect()
}

/// [`optimize`] stopped because its result is no longer wanted.
#[derive(Clone, Copy, Debug)]
struct Cancelled;

/// Whether a job of [`first_taken`] is still wanted: not when a job before it has been taken.
#[derive(Clone, Copy)]
struct Cancel<'a> {
    /// The index of the first job taken so far (`usize::MAX`: none).
    first_taken: &'a AtomicUsize,
    /// This job's index.
    job: usize,
}

/// No job taken: never cancelled.
static NONE_TAKEN: AtomicUsize = AtomicUsize::new(usize::MAX);

impl Cancel<'_> {
    /// A job that is never cancelled.
    const NEVER: Cancel<'static> = Cancel { first_taken: &NONE_TAKEN, job: 0 };

    /// `Err` once a job before this one has been taken.
    fn check(&self) -> Result<(), Cancelled> {
        if self.first_taken.load(Ordering::Relaxed) < self.job { Err(Cancelled) } else { Ok(()) }
    }
}

/// `run` on the jobs in order until the first whose result `take` accepts (it may also change
/// the result): the results up to it (all of them when none is taken), each with the verdict,
/// in job order. The rayon workers (each with its own state from `init`) pull the jobs in order
/// from a shared counter, so a worker never waits for a batch to finish, and a job after a
/// taken one is cancelled. Every job
/// up to the first taken one runs to its end, so the results do not depend on the thread count.
fn first_taken<J: Sync, W, T: Send>(
    init: impl Fn() -> W + Sync,
    jobs: &[J],
    run: impl Fn(&mut W, &J, Cancel<'_>) -> Result<T, Cancelled> + Sync,
    take: impl Fn(&mut W, &J, &mut T) -> bool + Sync,
) -> Vec<(T, bool)> {
    let first = AtomicUsize::new(usize::MAX);
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<(T, bool)>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let work = || {
        let mut w = init();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= jobs.len() || k > first.load(Ordering::Relaxed) {
                break;
            }
            let Ok(mut out) = run(&mut w, &jobs[k], Cancel { first_taken: &first, job: k }) else { continue };
            let taken = take(&mut w, &jobs[k], &mut out);
            if taken {
                first.fetch_min(k, Ordering::Relaxed);
            }
            if let Ok(mut slot) = slots[k].lock() {
                *slot = Some((out, taken));
            }
        }
    };
    let workers = rayon::current_num_threads().clamp(1, jobs.len().max(1));
    if workers == 1 {
        work();
    } else {
        rayon::scope(|sc| {
            for _ in 0..workers {
                sc.spawn(|_| work());
            }
        });
    }
    let mut out = Vec::new();
    for slot in slots {
        let Some((r, taken)) = slot.into_inner().ok().flatten() else { break };
        out.push((r, taken));
        if taken {
            break;
        }
    }
    out
}

/// `commands` filtered `times` times by the kernel `[1/4, 1/2, 1/4]` (the ends repeated).
fn low_pass(commands: &[Vec<f64>], times: usize) -> Vec<Vec<f64>> {
    let mut u = commands.to_vec();
    let t = u.len();
    for _ in 0..times {
        u = (0..t)
            .map(|k| {
                let (a, b, c) = (&u[k.saturating_sub(1)], &u[k], &u[(k + 1).min(t - 1)]);
                (0..b.len()).map(|d| 0.25 * a[d] + 0.5 * b[d] + 0.25 * c[d]).collect()
            })
            .collect();
    }
    u
}

/// Contact-sampling trajectory optimization (the report's roadmap item 10) from `current`
/// towards the goal. Chunks of `stall_steps` commands are optimized in the current contact
/// while each ends at least [`MIN_PROGRESS`] closer to the goal; when one stalls, the
/// goal-conditioned sampler regrasps at the state, a transition motion takes the robot there,
/// and a chunk is optimized from it. Each chunk is cut at its first state within `stop` of the
/// goal, where the search ends; it also ends after `stall_regrasps` regrasps, or when a
/// regrasp's chunk stalls too. Appends the steps (a new segment at every transition) and their
/// reports; returns the final state. `contact`: the commands of the segment `current` ends
/// (continued by the first chunk and merged into its report), or none.
#[allow(clippy::too_many_arguments)]
fn sampled_segments(
    sim: &mut Simulator<'_>,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
    kappa: f64,
    mut current: Vec<f64>,
    mut contact: Vec<Vec<f64>>,
    stop: f64,
    rng: &mut ChaCha8Rng,
    steps: &mut Vec<TrajectoryStep>,
    reports: &mut Vec<SegmentReport>,
) -> Vec<f64> {
    let model = sim.model();
    let no = model.n_u_obj;
    let planner = PlannerSettings { regrasp: RegraspMode::Goal, ..p.planner.clone() };
    let dynamics = sim.settings().clone();
    let mut regrasps = 0;
    let mut regrasp_next = false;
    while p.goal.distance(&current) > stop {
        let seg_clock = Instant::now();
        let before = p.goal.distance(&current);
        let (moves, start) = if regrasp_next {
            if regrasps == s.stall_regrasps {
                break;
            }
            regrasps += 1;
            let mut regrasper =
                Regrasper::new(model, &dynamics, p.trajopt, p.sampler, &planner, p.goal.clone());
            let Some(qa) = regrasper.regrasp(&current[..no], &p.goal.goal, rng) else { break };
            let Some(moves) =
                transition(sim, &p.limits, p.u_max, s.clearance, p.penetration(), &current, &qa, rng)
            else {
                break;
            };
            let start = moves.last().map_or_else(|| current.clone(), |(q, _)| q.clone());
            (moves, start)
        } else {
            (Vec::new(), current.clone())
        };
        let init = if contact.is_empty() {
            vec![start[no..].to_vec(); s.stall_steps]
        } else {
            continued(&contact, s.stall_steps)
        };
        let out = optimize(sim, p, s, kappa, p.goal, 0.5 * stop, &start, &init, CONVERGE, Cancel::NEVER);
        let Some(((mut xs, mut us), _, iterations)) = replayed(sim, p, &start, &out.ok().flatten()) else {
            break;
        };
        if let Some(k) = xs.iter().position(|x| p.goal.distance(x) <= stop) {
            xs.truncate(k.max(1) + 1);
            us.truncate(k.max(1));
        }
        let after = p.goal.distance(xs.last().unwrap_or(&start));
        if after > (1.0 - MIN_PROGRESS) * before && after > stop {
            if !moves.is_empty() {
                // A fresh grasp that does not help either: give up.
                break;
            }
            regrasp_next = true;
            continue;
        }
        let fresh = !moves.is_empty();
        let segment = steps.last().map_or(0, |st| st.segment) + usize::from(fresh);
        steps.extend(command_steps(moves.iter().map(|(q, u)| (q, u)), segment, true));
        steps.extend(command_steps(xs.iter().skip(1).zip(&us), segment, false));
        current = xs.last().cloned().unwrap_or(start);
        if fresh {
            contact.clear();
        }
        contact.extend(us.iter().cloned());
        regrasp_next = false;
        let moves_u: Vec<Vec<f64>> = moves.iter().map(|(_, u)| u.clone()).collect();
        match reports.last_mut() {
            Some(r) if !fresh && r.segment == segment => {
                r.steps_after += us.len();
                r.distance_after = after;
                r.smoothness_after = smoothness(&contact);
                r.iterations += iterations;
                r.time_s += seg_clock.elapsed().as_secs_f64();
            }
            _ => reports.push(SegmentReport {
                segment,
                original_segments: None,
                steps_before: 0,
                steps_after: moves.len() + us.len(),
                distance_before: before,
                distance_after: after,
                smoothness_before: 0.0,
                smoothness_after: smoothness(&contact),
                transition_smoothness: smoothness(&moves_u),
                refined: true,
                stall_regrasp: true,
                transition_steps: moves.len(),
                iterations,
                time_s: seg_clock.elapsed().as_secs_f64(),
            }),
        }
    }
    current
}

/// Refines `traj` (see the module documentation); `sim` must be the task's simulator. When the
/// refinement has to return the original (a later regrasp would penetrate, or the final
/// distance got worse), it is run again with one refined segment per original segment, and
/// then with the original horizons only, and last with only the idle steps removed: the first
/// of these that refines is returned (`attempts` in the report). Up to `passes - 1` further
/// passes with the settings that succeeded then refine the result again; with `variants > 1`
/// the whole runs again with fewer low-pass guesses, and the best result is returned.
pub fn refine(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
) -> (Trajectory, RefineReport) {
    let clock = Instant::now();
    let memo = Memo::default();
    // Refined first, then the lower steps times smoothness, then fewer steps.
    let key = |r: &RefineReport| {
        (r.status != RefineStatus::Refined, r.steps_after as f64 * r.smoothness_after, r.steps_after)
    };
    let mut best: Option<(Trajectory, RefineReport)> = None;
    for k in 0..s.variants.min(s.low_pass.len() + 1) {
        let v = RefineSettings { low_pass: s.low_pass[..s.low_pass.len() - k].to_vec(), ..s.clone() };
        let out = refine_passes(sim, traj, p, &v, &memo);
        if best.as_ref().is_none_or(|(_, b)| key(&out.1) < key(b)) {
            best = Some(out);
        }
    }
    let (t, mut r) = best.expect("one variant");
    r.time_s = clock.elapsed().as_secs_f64();
    (t, r)
}

/// [`refine`] with one set of low-pass guesses: the attempts, then the further passes.
fn refine_passes(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
    memo: &Memo,
) -> (Trajectory, RefineReport) {
    let tries = [
        (s.clone(), true),
        (RefineSettings { merge: 1, ..s.clone() }, true),
        (RefineSettings { merge: 1, shorten: Vec::new(), ..s.clone() }, true),
        (s.clone(), false),
    ];
    let failed = |r: &RefineReport| {
        matches!(r.status, RefineStatus::RegraspPenetrates | RefineStatus::WorseFinalDistance)
    };
    let mut results: Vec<(Trajectory, RefineReport)> = Vec::new();
    for (k, v) in tries.iter().enumerate() {
        if k > 0 && *v == tries[k - 1] {
            continue;
        }
        let out = refine_once(sim, traj, p, &v.0, v.1, None, memo);
        let done = !failed(&out.1);
        results.push(out);
        if done {
            break;
        }
    }
    let attempts = results.len();
    // All failed: the first attempt's reason.
    let (mut t, mut r) = if results.last().is_some_and(|(_, r)| failed(r)) {
        results.swap_remove(0)
    } else {
        results.pop().expect("one attempt")
    };
    r.attempts = attempts;
    let (used, optimized) = &tries[attempts - 1];
    if r.status == RefineStatus::Refined && *optimized {
        for _ in 1..s.passes {
            let (t2, r2) = refine_once(sim, &t, p, used, true, Some(r.final_distance_before), memo);
            let (n1, n2) = (r.steps_after as f64, r2.steps_after as f64);
            let (s1, s2) = (r.smoothness_after, r2.smoothness_after);
            let better = n2 <= n1 && (n2 * s2 < (1.0 - PASS_MIN_DECREASE) * n1 * s1 || (n2 < n1 && s2 <= s1));
            if r2.status != RefineStatus::Refined || !better {
                break;
            }
            r = RefineReport {
                segments: compose(&r.segments, r2.segments),
                steps_after: r2.steps_after,
                final_distance_after: r2.final_distance_after,
                smoothness_after: r2.smoothness_after,
                passes: r.passes + 1,
                ..r
            };
            t = t2;
        }
    }
    (t, r)
}

/// The segment reports of a further pass (`next`, over the segments of the previous pass's
/// output) in terms of the original segments, through the previous pass's reports `prev`: the
/// original segments covered, and the steps, smoothness, distance, iterations and time before.
fn compose(prev: &[SegmentReport], next: Vec<SegmentReport>) -> Vec<SegmentReport> {
    next.into_iter()
        .map(|mut r| {
            let Some([a, b]) = r.original_segments else { return r };
            let rows: Vec<&SegmentReport> = prev.iter().filter(|q| (a..=b).contains(&q.segment)).collect();
            let ends = (
                rows.first().and_then(|q| q.original_segments),
                rows.last().and_then(|q| q.original_segments),
            );
            r.original_segments = match ends {
                (Some([f, _]), Some([_, l])) => Some([f, l]),
                _ => None,
            };
            r.steps_before = rows.iter().map(|q| q.steps_before).sum();
            r.smoothness_before = rows.iter().map(|q| q.smoothness_before).sum();
            r.distance_before = rows.last().map_or(r.distance_before, |q| q.distance_before);
            r.refined |= rows.iter().any(|q| q.refined);
            r.iterations += rows.iter().map(|q| q.iterations).sum::<usize>();
            r.time_s += rows.iter().map(|q| q.time_s).sum::<f64>();
            r
        })
        .collect()
}

/// One refinement with the settings `s`; without `optimize`, the segments are only trimmed of
/// their idle steps (and a stall continued).
fn refine_once(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
    optimize_segments: bool,
    limit: Option<f64>,
    memo: &Memo,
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
            attempts: 1,
            passes: 1,
            time_s: clock.elapsed().as_secs_f64(),
        };
        return (traj.clone(), report);
    }
    let segs = segments(traj);
    let final_before = p.goal.distance(&last_state(traj));
    // The final distance the result must not exceed.
    let limit = limit.unwrap_or(final_before).max(final_before);
    let mut steps: Vec<TrajectoryStep> = Vec::new();
    let mut reports: Vec<SegmentReport> = Vec::new();
    let mut current: Vec<f64> = traj.steps[0].q.clone();
    let new_admissible = || Admissible::new(model, p.limits.clone(), 0.0);
    let admissible =
        |adm: &mut Admissible<'_>, q: &[f64]| adm.min_phi(&q[..no], &q[no..]) >= -p.penetration() - 1e-12;
    let mut adm = new_admissible();
    // Each original segment from its own start, cut at its first state where the object has
    // settled (the robot moving on after the object stopped, before the next regrasp teleports
    // it, and the object creeping the last micrometres): within `SETTLED seg_tol` of the
    // segment's end pose, for the last segment as close to the goal as its end. Its end is the
    // target of the spans that end with it.
    let last_segment = segs.len().saturating_sub(1);
    let originals: Vec<Option<Rollout>> = segs
        .iter()
        .enumerate()
        .map(|(k, seg)| {
            rollout(sim, p, &seg.start, &seg.commands, false).map(|(mut xs, mut us)| {
                let end = xs.last().cloned().unwrap_or_default();
                let here = p.goal.towards(&end[..no]);
                let settled = |x: &[f64]| {
                    if k == last_segment {
                        p.goal.distance(x) <= p.goal.distance(&end)
                    } else {
                        here.distance(x) <= SETTLED * seg_tol
                    }
                };
                let keep = (0..=us.len()).find(|&k| settled(&xs[k])).unwrap_or(us.len());
                xs.truncate(keep + 1);
                us.truncate(keep);
                (xs, us)
            })
        })
        .collect();
    let original_end = |j: usize| -> Vec<f64> {
        originals[j].as_ref().map_or(segs[j].start.clone(), |(x, _)| x.last().cloned().unwrap_or_default())
    };
    // Segment `k`'s commands without their idle tail.
    let trimmed = |k: usize| originals[k].as_ref().map_or(&segs[k].commands, |(_, u)| u);
    // What a refined segment ending with original segment `j` aims at, and the distance to it
    // within which it is kept: the original end (within `seg_tol`), or for the last the goal
    // (no farther than the original's end).
    let aim = |j: usize| -> (GoalCost, f64) {
        if j + 1 == segs.len() {
            (p.goal.clone(), limit.max(0.0))
        } else {
            (p.goal.towards(&original_end(j)[..no]), seg_tol)
        }
    };
    // Segments (not the first or the last) that do nothing once trimmed: their regrasps are
    // dropped.
    let dropped: Vec<bool> =
        (0..segs.len()).map(|k| k > 0 && k + 1 < segs.len() && trimmed(k).is_empty()).collect();
    // The next regrasp's state with the object at `end`, when a segment follows segment `i`.
    let next_regrasp = |i: usize, end: &[f64]| -> Option<Vec<f64>> {
        (i + 1..segs.len()).find(|&k| !dropped[k]).map(|k| {
            let mut q = segs[k].start.clone();
            q[..no].copy_from_slice(&end[..no]);
            q
        })
    };
    // The report of a refined segment that replaces the original segments `from..=to`.
    let span_report = |segment: usize,
                       [from, to]: [usize; 2],
                       us: &[Vec<f64>],
                       end: &[f64],
                       refined: bool,
                       iterations: usize,
                       time_s: f64| {
        let last = to + 1 == segs.len();
        SegmentReport {
            segment,
            original_segments: Some([from, to]),
            steps_before: (from..=to).map(|k| segs[k].commands.len()).sum(),
            steps_after: us.len(),
            distance_before: if last { final_before } else { 0.0 },
            distance_after: aim(to).0.distance(end),
            smoothness_before: (from..=to).map(|k| smoothness(&segs[k].commands)).sum(),
            smoothness_after: smoothness(us),
            refined,
            stall_regrasp: false,
            transition_steps: 0,
            transition_smoothness: 0.0,
            iterations,
            time_s,
        }
    };
    let mut i = 0;
    let mut dropped_from: Option<usize> = None;
    // Where each refined segment begins (to undo refinements), and the segment last undone to.
    let mut marks: Vec<Mark> = Vec::new();
    let mut backtracked: Option<usize> = None;
    while i < segs.len() {
        let seg_clock = Instant::now();
        let seg = &segs[i];
        let commands = trimmed(i);
        if dropped[i] {
            // A regrasp whose segment does nothing: dropped (the object has not moved, so the
            // next segment's regrasp and target still hold); reported with the next span.
            dropped_from.get_or_insert(i);
            i += 1;
            continue;
        }
        let first = dropped_from.unwrap_or(i);
        let (start, segment) =
            begin_segment(&mut steps, &mut marks, reports.len(), first, &seg.start, &current, no);
        let moved = start != seg.start;
        // Spans i..=j, the longest first: one optimized segment from this start to segment j's
        // end (the goal for the last), dropping the regrasps in between.
        let mut best: Option<(usize, Rollout)> = None;
        let mut iterations = 0;
        let spans = if optimize_segments { i..segs.len().min(i + s.merge) } else { i..i };
        let span_of = |j: usize| -> usize { (i..=j).map(|k| trimmed(k).len()).sum() };
        // Candidates (j, horizon), the longest span and the shortest horizon first.
        let mut candidates: Vec<(usize, usize)> = Vec::new();
        for j in spans.rev() {
            let span = span_of(j);
            if span == 0 || (j > i && segs[i + 1..=j].iter().all(|s| s.commands.is_empty())) {
                continue;
            }
            let mut horizons: Vec<usize> =
                s.shorten.iter().map(|f| ((f * span as f64).ceil() as usize).clamp(1, span)).collect();
            horizons.push(span);
            horizons.dedup();
            candidates.extend(horizons.into_iter().map(|h| (j, h)));
        }
        // One candidate optimized from the original commands filtered `filter` times.
        let run = |sim: &mut Simulator<'_>, &(j, h, filter): &(usize, usize, usize), cancel: Cancel<'_>| {
            let (target, accept) = aim(j);
            let u0 = if commands.is_empty() {
                vec![start[no..].to_vec(); h]
            } else {
                low_pass(&extend(commands, h, span_of(j)), filter)
            };
            let (radius, stop) = (RADIUS * accept, span_stop(accept));
            let key = memo_key(&[kappa, radius, accept], &target, &start, &u0);
            memo.get_or(key, || optimize(sim, p, s, kappa, &target, radius, &start, &u0, stop, cancel))
        };
        // Reaches: ends within reach of the target of a span ending with segment `j`, the next
        // regrasp admissible. Kept: also shorter or smoother than the original span.
        let reaches = |adm: &mut Admissible<'_>, j: usize, xs: &[Vec<f64>]| {
            let (target, accept) = aim(j);
            let end = xs.last().unwrap_or(&start);
            target.distance(end) <= accept + 1e-12 && next_regrasp(j, end).is_none_or(|q| admissible(adm, &q))
        };
        let kept = |adm: &mut Admissible<'_>, &(j, h, _): &(usize, usize, usize), out: &Optimized| {
            let Some(((xs, us), _, _)) = out else { return false };
            let span_smoothness: f64 = (i..=j).map(|k| smoothness(&segs[k].commands)).sum();
            (h < span_of(j) || smoothness(us) <= span_smoothness) && reaches(adm, j, xs)
        };
        // Kept after the replay under the exact step, which replaces `out` (checked first on the
        // fast rollout, which agrees with it to about the solver tolerance: most candidates fail).
        let kept_exactly =
            |sim: &mut Simulator<'_>, adm: &mut Admissible<'_>, job: &_, out: &mut Optimized| {
                if !kept(adm, job, out) {
                    return false;
                }
                *out = replayed(sim, p, &start, out);
                kept(adm, job, out)
            };
        // Each worker with its own simulator and admissibility check.
        let worker = || (sim.clone(), new_admissible());
        let run_on =
            |w: &mut (Simulator<'_>, Admissible<'_>), job: &_, cancel: Cancel<'_>| run(&mut w.0, job, cancel);
        let kept_on = |w: &mut (Simulator<'_>, Admissible<'_>), job: &_, out: &mut Optimized| {
            kept_exactly(&mut w.0, &mut w.1, job, out)
        };
        // The first kept in candidate order wins (so the result does not depend on the thread
        // count); iterations are counted up to it.
        let jobs: Vec<_> = candidates.iter().map(|&(j, h)| (j, h, 0)).collect();
        let mut chosen: Option<(usize, usize)> = None;
        for (&(j, h, _), (out, taken)) in jobs.iter().zip(first_taken(worker, &jobs, run_on, kept_on)) {
            let Some((r, _, it)) = out else { continue };
            iterations += it;
            if taken {
                best = Some((j, r));
                chosen = Some((j, h));
            }
        }
        // The chosen span and horizon again from low-pass filtered commands: the smoothest kept.
        if let Some((j, h)) = chosen
            && !commands.is_empty()
        {
            let jobs: Vec<_> = s.low_pass.iter().map(|&f| (j, h, f)).collect();
            let never = |_: &mut _, _: &_, _: &mut _| false;
            for (job, (mut out, _)) in jobs.iter().zip(first_taken(worker, &jobs, run_on, never)) {
                let Some((r, _, it)) = &out else { continue };
                iterations += it;
                let smoother =
                    |r: &Rollout| best.as_ref().is_some_and(|(_, b)| smoothness(&r.1) < smoothness(&b.1));
                if smoother(r)
                    && kept_exactly(sim, &mut adm, job, &mut out)
                    && out.as_ref().is_some_and(|(r, _, _)| smoother(r))
                {
                    best = out.map(|(r, _, _)| (j, r));
                }
            }
        }
        let refined = best.is_some();
        // Not refined, but started where the original did not (a refined segment before it
        // moved the object): track the original end with the original horizon, no smoothing
        // term, so that the next regrasp stays admissible.
        if best.is_none() && moved && !commands.is_empty() {
            let (target, accept) = aim(i);
            let tracking = RefineSettings { smoothness_weight: 0.0, ..s.clone() };
            let radius = RADIUS * accept;
            let out = optimize(
                sim,
                p,
                &tracking,
                kappa,
                &target,
                radius,
                &start,
                commands,
                CONVERGE,
                Cancel::NEVER,
            )
            .ok()
            .flatten();
            iterations += out.as_ref().map_or(0, |(_, _, it)| *it);
            if let Some(((xs, us), _, _)) = replayed(sim, p, &start, &out)
                && reaches(&mut adm, i, &xs)
            {
                best = Some((i, (xs, us)));
            }
        }
        // Still not within reach, from a moved start: undo the refinements back to the last
        // segment that started where its original did, replay the originals from there (they
        // end where this segment's original starts), and take this one again.
        if best.is_none()
            && moved
            && backtracked != Some(i)
            && let Some(root) = marks[..marks.len() - 1].iter().rposition(|m| m.unmoved)
        {
            let m = marks[root];
            steps.truncate(m.steps);
            reports.truncate(m.reports);
            marks.truncate(root);
            current = steps.last().map_or_else(|| traj.steps[0].q.clone(), |st| st.q.clone());
            for k in (m.first..i).filter(|&k| k == m.first || !dropped[k]) {
                let (start, segment) =
                    begin_segment(&mut steps, &mut marks, reports.len(), k, &segs[k].start, &current, no);
                let (xs, us) =
                    rollout(sim, p, &start, trimmed(k), false).unwrap_or((vec![start.clone()], Vec::new()));
                steps.extend(command_steps(xs.iter().skip(1).zip(&us), segment, false));
                current = xs.last().cloned().unwrap_or(start);
                let last_k = (k + 1..i).find(|&x| !dropped[x]).map_or(i - 1, |x| x - 1);
                let refined = us.len() < segs[k].commands.len();
                reports.push(span_report(segment, [k, last_k], &us, &current, refined, 0, 0.0));
            }
            dropped_from = None;
            backtracked = Some(i);
            continue;
        }
        let (j, (xs, us)) = match (best, &originals[i]) {
            (Some(b), _) => b,
            (None, Some(o)) if !moved => (i, o.clone()),
            (None, _) => {
                (i, rollout(sim, p, &start, commands, false).unwrap_or((vec![start.clone()], Vec::new())))
            }
        };
        steps.extend(command_steps(xs.iter().skip(1).zip(&us), segment, false));
        current = xs.last().cloned().unwrap_or(start);
        let from = dropped_from.take().unwrap_or(i);
        let refined = refined || us.len() < seg.commands.len();
        let time_s = seg_clock.elapsed().as_secs_f64();
        reports.push(span_report(segment, [from, j], &us, &current, refined, iterations, time_s));
        i = j + 1;
    }
    // Stalled: the trajectory ends outside the goal tolerance. Contact-sampling trajectory
    // optimization from its end state.
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    if p.goal.distance(&current) > p.tolerance() {
        let segment = steps.last().map_or(0, |st| st.segment);
        let contact = steps.iter().filter(|st| st.segment == segment).filter_map(|st| st.u.clone()).collect();
        sampled_segments(
            sim,
            p,
            s,
            kappa,
            current,
            contact,
            p.tolerance(),
            &mut rng,
            &mut steps,
            &mut reports,
        );
    }
    for (k, st) in steps.iter_mut().enumerate() {
        st.t = k as f64 * traj.h;
    }
    let refined = Trajectory { steps, ..traj.clone() };
    let final_after = p.goal.distance(&last_state(&refined));
    let status = if refined.steps.iter().any(|st| st.regrasp && !admissible(&mut adm, &st.q)) {
        RefineStatus::RegraspPenetrates
    } else if final_after > limit + 1e-12 {
        RefineStatus::WorseFinalDistance
    } else if !reports.iter().any(|r| r.refined) {
        RefineStatus::Unchanged
    } else {
        RefineStatus::Refined
    };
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
        attempts: 1,
        passes: 1,
        time_s: clock.elapsed().as_secs_f64(),
    };
    (out, report)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The results up to the first taken job, whatever the thread count; later jobs that see the
    /// cancellation stop, and none before the taken one is cancelled.
    #[test]
    fn first_taken_returns_the_jobs_up_to_the_first_taken_one() {
        let jobs: Vec<usize> = (0..40).collect();
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let cancelled = AtomicUsize::new(0);
            let out = pool.install(|| {
                first_taken(
                    || 0usize,
                    &jobs,
                    |calls, &k, cancel| {
                        *calls += 1;
                        // Work in slices, checking for cancellation like `optimize` does.
                        for _ in 0..200 {
                            if cancel.check().is_err() {
                                cancelled.fetch_add(1, Ordering::Relaxed);
                                return Err(Cancelled);
                            }
                            std::hint::black_box((0..100).sum::<usize>());
                        }
                        Ok(k * k)
                    },
                    |_, &k, r| {
                        *r += 1;
                        k % 7 == 5
                    },
                )
            });
            let expect: Vec<(usize, bool)> = (0..=5).map(|k| (k * k + 1, k == 5)).collect();
            assert_eq!(out, expect, "{threads} threads");
            if threads == 1 {
                assert_eq!(cancelled.load(Ordering::Relaxed), 0, "one worker stops at the taken job");
            }
        }
        // None taken: every job's result, in order.
        let out = first_taken(|| (), &jobs[..4], |_, &k, _| Ok(k), |_, _, _| false);
        assert_eq!(out, vec![(0, false), (1, false), (2, false), (3, false)]);
    }

    #[test]
    fn low_pass_removes_a_zig_zag_and_keeps_a_ramp() {
        let zig: Vec<Vec<f64>> =
            (0..10).map(|k| vec![if k % 2 == 0 { 0.3 } else { -0.3 }, -0.1 * k as f64]).collect();
        let once = low_pass(&zig, 1);
        assert!(smoothness(&once) < 0.1 * smoothness(&zig), "{} vs {}", smoothness(&once), smoothness(&zig));
        // The ramp (second coordinate) is kept inside, where the kernel is symmetric.
        for k in 1..9 {
            assert!((once[k][1] + 0.1 * k as f64).abs() < 1e-12);
        }
        assert_eq!(low_pass(&zig, 0), zig);
    }

    fn row(segment: usize, original: Option<[usize; 2]>, steps: usize, smooth: f64) -> SegmentReport {
        SegmentReport {
            segment,
            original_segments: original,
            steps_before: steps,
            steps_after: steps,
            distance_before: 0.0,
            distance_after: 0.0,
            smoothness_before: smooth,
            smoothness_after: smooth,
            refined: false,
            stall_regrasp: false,
            transition_steps: 0,
            transition_smoothness: 0.0,
            iterations: 1,
            time_s: 0.5,
        }
    }

    #[test]
    fn a_further_pass_reports_in_terms_of_the_original_segments() {
        // Pass 1: segments 0 (original 0), 1 (originals 1-3), 2 (originals 4-5).
        let prev =
            vec![row(0, Some([0, 0]), 3, 1.0), row(1, Some([1, 3]), 7, 2.0), row(2, Some([4, 5]), 5, 4.0)];
        // Pass 2 merges its segments 1 and 2; a stall segment stays as it is.
        let next = vec![row(0, Some([0, 0]), 3, 1.0), row(1, Some([1, 2]), 9, 1.5), row(2, None, 0, 0.0)];
        let out = compose(&prev, next);
        assert_eq!(out[0].original_segments, Some([0, 0]));
        assert_eq!(out[1].original_segments, Some([1, 5]));
        assert_eq!((out[1].steps_before, out[1].smoothness_before), (12, 6.0));
        assert_eq!((out[1].iterations, out[1].time_s), (3, 1.5));
        assert_eq!(out[2].original_segments, None);
        assert_eq!(out.iter().map(|r| r.steps_before).sum::<usize>(), 15);
    }
}
