//! The RRT over full states (Pang et al., T-RO 2023): subgoals on the object, nearest node by the
//! reachability metric, extension by the capped one-step least-squares command and an exact (or
//! smoothed) rollout, and regrasps through the contact sampler.

use super::failure::{PlanFailure, PlanFailures};
use super::nearest::NearestIndex;
use super::node::{Edge, Node, Reachability};
use super::problem::PlanProblem;
use super::regrasp::Regrasper;
use super::settings::{NearestMetric, RegraspMode, RolloutMode};
use super::start::check_start;
use super::status::PlanStatus;
use crate::dynamics::{Mode, Simulator, StepOutput, StepRequest};
use crate::goal::GoalCost;
use crate::model::{FieldError, ObjectBlock};
use crate::trajectory::transition::Refused;
use crate::trajopt::{capped_command, linearize};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// One iteration, for observers.
#[derive(Clone, Debug, PartialEq)]
pub struct Iteration {
    /// Iteration number (from 0).
    pub iteration: usize,
    /// The subgoal (object pose, `q` coordinates).
    pub subgoal: Vec<f64>,
    /// Whether the subgoal was the goal.
    pub towards_goal: bool,
    /// The node extended or regrasped from.
    pub nearest: usize,
    /// Nodes added, in order (a regrasp node, then extension nodes; parents via the tree).
    pub added: Vec<usize>,
    /// Why nothing (more) was added, if something failed.
    pub failure: Option<PlanFailure>,
    /// Nodes in the tree after the iteration.
    pub nodes: usize,
    /// Smallest weighted distance of any node to the goal.
    pub best_distance: f64,
}

/// Watches a planning run (the MCAP log is one); all methods default to nothing.
pub trait PlanObserver {
    /// Called once with the root.
    fn started(&mut self, _tree: &[Node]) {}
    /// Called after every iteration.
    fn iteration(&mut self, _it: &Iteration, _tree: &[Node]) {}
    /// Called once at the end.
    fn finished(&mut self, _result: &PlanResult) {}
}

impl PlanObserver for () {}

/// The result of a planning run.
#[derive(Clone, Debug)]
pub struct PlanResult {
    /// How it ended.
    pub status: PlanStatus,
    /// The tree.
    pub nodes: Vec<Node>,
    /// Iterations run.
    pub iterations: usize,
    /// Regrasp nodes added.
    pub regrasps: usize,
    /// Wall time (s).
    pub time_s: f64,
    /// The node closest to the goal.
    pub best: usize,
    /// Its weighted distance to the goal.
    pub final_distance: f64,
    /// Node indices from the root to `best`, every tree node on the way (the reported path
    /// collapses consecutive regrasps: [`super::collapse_regrasps`]).
    pub path: Vec<usize>,
    /// Failure counts.
    pub failures: PlanFailures,
    /// Wall time spent in nearest-node queries (measured only: it never changes the plan).
    pub nearest: NearestTiming,
}

/// Nodes between two entries of [`NearestTiming::cumulative_s`].
pub const NEAREST_TIMING_NODES: usize = 1000;

/// Wall time spent in the nearest-node queries of a run (the soak test's sub-linear growth
/// check). Reading the clock is the only thing it adds: the tree is the same with or without it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NearestTiming {
    /// Total wall time of every nearest-node query of the run (s, >= 0).
    pub total_s: f64,
    /// Entry `k`: the wall time of the queries (s, cumulative, non-decreasing) made before the
    /// tree first held `(k + 1) * NEAREST_TIMING_NODES` nodes; one entry per multiple reached.
    pub cumulative_s: Vec<f64>,
}

impl NearestTiming {
    /// Per block of [`NEAREST_TIMING_NODES`] nodes: the query time (s) spent while the tree
    /// grew by that block (the differences of [`NearestTiming::cumulative_s`]).
    pub fn per_block_s(&self) -> Vec<f64> {
        let mut prev = 0.0;
        self.cumulative_s
            .iter()
            .map(|&c| {
                let d = c - prev;
                prev = c;
                d
            })
            .collect()
    }
}

struct Planner<'a> {
    p: PlanProblem<'a>,
    sim: Simulator<'a>,
    out: StepOutput,
    /// Kinematics buffer of the gap rule.
    frames: crate::model::Frames<f64>,
    nodes: Vec<Node>,
    index: NearestIndex,
    failures: PlanFailures,
    limits: Vec<[f64; 2]>,
    /// The one-step objective's weights and layout (extensions and goal-conditioned regrasps);
    /// its goal is replaced by each subgoal.
    objective: GoalCost,
    /// The objective of goal-directed extensions and regrasps: `objective` towards the goal
    /// pose, or the goal points themselves.
    goal_objective: GoalCost,
    /// With goal points, each node's goal cost (the goal-directed iterations pick the node of
    /// least cost, not the node nearest to a pose); empty otherwise.
    goal_costs: Vec<f64>,
    /// Start positions of the object origins (coordinate index, value), per body, for
    /// `max_object_travel`.
    origins: Vec<Vec<(usize, f64)>>,
    /// Time spent in nearest-node queries.
    nearest: NearestTiming,
}

impl<'a> Planner<'a> {
    /// Runs the nearest-node query `f` on the index, adding its wall time to `self.nearest`.
    fn timed_nearest<T>(&mut self, f: impl FnOnce(&NearestIndex) -> T) -> T {
        let t = Instant::now();
        let r = f(&self.index);
        self.nearest.total_s += t.elapsed().as_secs_f64();
        r
    }

    /// Records the cumulative query time at every multiple of [`NEAREST_TIMING_NODES`] nodes
    /// the tree has reached.
    fn mark_nearest_time(&mut self) {
        let n = &mut self.nearest;
        while self.nodes.len() >= (n.cumulative_s.len() + 1) * NEAREST_TIMING_NODES {
            n.cumulative_s.push(n.total_s);
        }
    }

    /// Linearizes `q` and appends it; `None` if the linearization failed.
    fn add(&mut self, q: Vec<f64>, parent: Option<usize>, edge: Edge, iteration: usize) -> Option<usize> {
        let m = self.p.model;
        let lin = linearize(&mut self.sim, &q, self.p.trajopt.kappa, &mut self.out);
        if !lin.status.is_ok() {
            self.failures.record(PlanFailure::Linearization);
            return None;
        }
        let reach = Reachability::new(&lin.c[..m.n_u_obj], &lin.b_tan, self.p.settings.eps);
        // The nearest-node index holds the reachability ellipsoid, or for the Euclidean
        // ablation the weighted distance from the node's object pose; the node keeps its
        // reachability metric either way (the packing ratio measures with it).
        match self.p.settings.metric {
            NearestMetric::Reachability => self.index.push(reach.clone()),
            NearestMetric::Euclidean => {
                self.index.push(Reachability::weighted(&q[..m.n_u_obj], &self.p.goal.weights))
            }
        }
        if self.p.goal.points.is_some() {
            self.goal_costs.push(self.p.goal.cost(&q));
        }
        let (c, b, b_tan) = (lin.c, lin.b, lin.b_tan);
        self.nodes.push(Node { q, parent, edge, c, b, b_tan, reach, iteration, motion: Vec::new() });
        Some(self.nodes.len() - 1)
    }

    /// Extends node `i` with the capped command towards `goal` (a subgoal's cost, or the goal's).
    fn extend(&mut self, i: usize, goal: &GoalCost, iteration: usize) -> Result<usize, PlanFailure> {
        let m = self.p.model;
        let no = m.n_u_obj;
        let node = &self.nodes[i];
        let cmd = capped_command(
            goal,
            &node.c[..no],
            &node.b_tan,
            &node.q[no..],
            &self.limits,
            self.p.trajopt.u_max,
            self.p.trajopt.regularization,
        );
        if !cmd.status.is_ok() {
            return Err(self.failures.record(PlanFailure::Command));
        }
        if cmd.u_r.iter().all(|u| u.abs() < self.p.settings.min_command) {
            return Err(self.failures.record(PlanFailure::NoProgress));
        }
        let mode = match self.p.settings.rollout {
            RolloutMode::Exact => Mode::Exact,
            RolloutMode::Smoothed => Mode::Smoothed { kappa: self.p.trajopt.kappa },
        };
        let q = node.q.clone();
        let gap_rule = self.p.dynamics.gap_rule;
        let req = StepRequest { mode, contacts: gap_rule.is_some(), ..StepRequest::exact() };
        // Roll out the command scaled by each of `command_scales` and keep the outcome closest to
        // the subgoal (the linearization is only trusted locally); with the gap rule, only
        // outcomes in which no contact pushes across a gap.
        let mut best: Option<(f64, Vec<f64>, Vec<f64>)> = None;
        let (mut gaps, mut efforts) = (0, 0);
        for &scale in &self.p.settings.command_scales {
            let u: Vec<f64> = q[no..].iter().zip(&cmd.u_r).map(|(a, b)| a + scale * b).collect();
            let Some(next) = self.roll(&q, &u, &req) else { continue };
            if let Some(rule) = &gap_rule
                && crate::dynamics::gap_violation(m, &self.out, rule, &mut self.frames).is_some()
            {
                gaps += 1;
                continue;
            }
            if self.p.dynamics.effort_rule && crate::dynamics::effort_violation(m, &u, &next).is_some() {
                efforts += 1;
                continue;
            }
            let d = goal.cost(&next);
            if best.as_ref().is_none_or(|(bd, _, _)| d < *bd) {
                best = Some((d, u, next));
            }
        }
        let Some((_, u, next)) = best else {
            let failure = match (gaps, efforts) {
                (0, 0) => PlanFailure::Rollout,
                (_, 0) => PlanFailure::Gap,
                _ => PlanFailure::Effort,
            };
            return Err(self.failures.record(failure));
        };
        // States whose object leaves the planning bounds (or, with `max_object_travel`, whose
        // object origin moved too far from its start), or whose robot is pushed past its joint
        // limits (limits are not part of the dynamics), are invalid: a standard RRT state-space
        // check; for the hand it also keeps the unsupported ball from drifting out of reach.
        let limits = &self.limits;
        let robot_out = next[no..].iter().zip(limits).any(|(v, l)| *v < l[0] - 1e-9 || *v > l[1] + 1e-9);
        if robot_out || !self.object_valid(&next) {
            return Err(self.failures.record(PlanFailure::OutOfBounds));
        }
        if next.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-12) {
            return Err(self.failures.record(PlanFailure::NoProgress));
        }
        self.add(next, Some(i), Edge::Command(u), iteration).ok_or(PlanFailure::Linearization)
    }

    /// Command `u` from `q` reached over `[planner] increments` steps with `req`
    /// ([`crate::dynamics::command_over`]): the state it ends in, `None` when a step fails.
    /// `self.out` holds the last step's output (its contacts for the gap rule).
    fn roll(&mut self, q: &[f64], u: &[f64], req: &StepRequest) -> Option<Vec<f64>> {
        let n = self.p.settings.increments;
        crate::dynamics::command_over(&mut self.sim, q, u, n, req, &mut self.out).ok()
    }

    /// Whether the object part of `q` is a valid state: within `max_object_travel` of the start
    /// when that is set, else every scalar object coordinate within the object bounds.
    fn object_valid(&self, q: &[f64]) -> bool {
        match self.p.settings.max_object_travel {
            Some(r) => self
                .origins
                .iter()
                .all(|o| o.iter().map(|&(i, s)| (q[i] - s) * (q[i] - s)).sum::<f64>() <= r * r),
            None => self.objective.layout.blocks.iter().all(|b| match *b {
                ObjectBlock::Scalar { q: i, v } => {
                    q[i] >= self.p.object_bounds[v][0] && q[i] <= self.p.object_bounds[v][1]
                }
                ObjectBlock::Ball { .. } => true,
            }),
        }
    }

    /// A regrasp at node `i` towards `target` (a subgoal's cost, or the goal's).
    fn regrasp(
        &mut self,
        regrasper: &mut Regrasper<'_>,
        i: usize,
        target: &GoalCost,
        rng: &mut ChaCha8Rng,
        iteration: usize,
    ) -> Result<usize, PlanFailure> {
        let no = self.p.model.n_u_obj;
        let x = self.nodes[i].q[..no].to_vec();
        // The regrasp must be executable: a transition motion reaches it (drawn with the run's
        // RNG, so the tree depends on the seed only) from the state before the run of regrasps it
        // ends, which the reported path collapses into it. The node keeps the motion and the
        // state it ends at (its closing may nudge the object), so that the exported path replays
        // it with no teleport. With `[refine] settle_steps`, the new grasp is chosen for the
        // object where it came to rest after the release.
        let Some(t) = &self.p.transition else {
            let Some(qa) = regrasper.regrasp_towards(&x, target, rng) else {
                return Err(self.failures.record(PlanFailure::Regrasp));
            };
            let q: Vec<f64> = x.iter().chain(&qa).copied().collect();
            return self.add(q, Some(i), Edge::Regrasp, iteration).ok_or(PlanFailure::Linearization);
        };
        let mut from = i;
        while let (Edge::Regrasp, Some(parent)) = (&self.nodes[from].edge, self.nodes[from].parent) {
            from = parent;
        }
        let from = self.nodes[from].q.clone();
        let settle = t.settle_steps > 0;
        let grasp = |start: &[f64], rng: &mut ChaCha8Rng| {
            regrasper.regrasp_towards(if settle { &start[..no] } else { &x }, target, rng)
        };
        let motion = match t.regrasp(&mut self.sim, &self.limits, &from, rng, grasp) {
            Ok(m) if m.last().is_none_or(|(end, _)| self.object_valid(end)) => m,
            Err(Refused::Grasp) => return Err(self.failures.record(PlanFailure::Regrasp)),
            _ => return Err(self.failures.record(PlanFailure::Transition)),
        };
        let q = motion.last().map(|(end, _)| end.clone()).unwrap_or_else(|| from.clone());
        let j = self.add(q, Some(i), Edge::Regrasp, iteration).ok_or(PlanFailure::Linearization)?;
        self.nodes[j].motion = motion;
        Ok(j)
    }

    /// Extends node `i` towards the goal, and the new node again while it gets closer, up to
    /// `connect_steps` steps; every extended node is marked tried. Appends the added nodes.
    fn connect(
        &mut self,
        i: usize,
        iteration: usize,
        tried: &mut Vec<bool>,
        added: &mut Vec<usize>,
    ) -> Option<PlanFailure> {
        let (goal, s) = (self.p.goal, self.p.settings);
        let mut from = i;
        let mut prev = goal.distance(&self.nodes[i].q);
        let target = self.goal_objective.clone();
        for _ in 0..s.connect_steps {
            tried.resize(self.nodes.len(), false);
            tried[from] = true;
            let j = match self.extend(from, &target, iteration) {
                Ok(j) => j,
                Err(e) => return Some(e),
            };
            added.push(j);
            let d = goal.distance(&self.nodes[j].q);
            if d <= s.tolerance || d > prev * (1.0 - 1e-3) || self.nodes.len() >= s.max_nodes {
                return None;
            }
            prev = d;
            from = j;
        }
        None
    }
}

/// What one iteration did: the node it grew from, the nodes it added and why it stopped adding.
struct Growth {
    nearest: usize,
    added: Vec<usize>,
    failure: Option<PlanFailure>,
}

/// The state of a run the iterations share beside the tree: the RNG, the regrasp sampler, the
/// regrasp count, and per node whether its goal-directed extension was tried and how many goal
/// regrasps it made.
struct Search<'a> {
    rng: ChaCha8Rng,
    regrasper: Regrasper<'a>,
    regrasps: usize,
    tried: Vec<bool>,
    goal_regrasps: Vec<usize>,
}

impl<'a> Planner<'a> {
    /// A planner for `p` with an empty tree.
    fn new(p: &PlanProblem<'a>) -> Planner<'a> {
        let m = p.model;
        let objective = GoalCost::new(
            p.goal.layout.clone(),
            p.goal.goal.clone(),
            p.settings.extend_weights.clone().unwrap_or_else(|| p.goal.weights.clone()),
        );
        Planner {
            p: *p,
            sim: Simulator::new(m, p.dynamics.clone()),
            out: StepOutput::default(),
            frames: Default::default(),
            nodes: Vec::new(),
            index: NearestIndex::new(p.goal.layout.clone()),
            failures: PlanFailures::default(),
            limits: m.robot_limits(),
            objective: objective.clone(),
            goal_objective: match &p.goal.points {
                Some(_) => p.goal.clone(),
                None => objective.towards(&p.goal.goal),
            },
            goal_costs: Vec::new(),
            origins: m
                .object_origins()
                .into_iter()
                .map(|o| o.into_iter().map(|i| (i, p.start[i])).collect())
                .collect(),
            nearest: NearestTiming::default(),
        }
    }

    /// Checks the start ([`check_start`]) and adds it as the root; `false` when it is
    /// inadmissible or its linearization failed. With `max_object_travel` the object bounds are
    /// only the subgoal box: the start may be outside it.
    fn add_root(&mut self) -> bool {
        let (m, s) = (self.p.model, self.p.settings);
        let unbounded = vec![[f64::NEG_INFINITY, f64::INFINITY]; m.n_v_obj];
        let start_bounds = if s.max_object_travel.is_some() { &unbounded[..] } else { self.p.object_bounds };
        check_start(m, start_bounds, self.p.start, s.start_penetration, "start").is_ok()
            && self.add(self.p.start.to_vec(), None, Edge::Root, 0).is_some()
    }

    /// The subgoal of an iteration: the goal, or an object pose drawn uniformly from the object
    /// bounds.
    fn subgoal(&self, towards_goal: bool, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let p = &self.p;
        if towards_goal {
            return p.goal.goal.clone();
        }
        let sample: Vec<f64> = p.object_bounds.iter().map(|b| rng.random_range(b[0]..=b[1])).collect();
        let mut x = vec![0.0; p.model.n_u_obj];
        p.goal.layout.from_sampling(&sample, &mut x);
        x
    }

    /// The node nearest to the goal among those `keep` accepts, and its distance: nearest to
    /// the goal pose `goal` in the index, or, with goal points, the node of least goal cost
    /// (the first of equals).
    fn nearest_to_goal(&mut self, goal: &[f64], keep: impl Fn(usize) -> bool) -> Option<(usize, f64)> {
        if self.p.goal.points.is_none() {
            return self.timed_nearest(|index| index.nearest_where(goal, keep));
        }
        let t = Instant::now();
        let best = (0..self.goal_costs.len())
            .filter(|&i| keep(i))
            .map(|i| (i, self.goal_costs[i]))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        self.nearest.total_s += t.elapsed().as_secs_f64();
        best.map(|(i, c)| (i, c.sqrt()))
    }

    /// A goal-directed iteration. Such an extension is deterministic, so each node makes at most
    /// one (`tried`). When the node nearest to the goal has tried, a regrasp there (at most
    /// `goal_regrasps` per node) gives it a new contact to push with; beyond that the nearest
    /// untried node extends.
    fn towards_goal(&mut self, search: &mut Search<'_>, subgoal: &[f64], iteration: usize) -> Growth {
        let s = self.p.settings;
        let mut added = Vec::new();
        let (overall, _) = self.nearest_to_goal(subgoal, |_| true).expect("the tree has its root");
        search.tried.resize(self.nodes.len(), false);
        search.goal_regrasps.resize(self.nodes.len(), 0);
        if !search.tried[overall] {
            let failure = self.connect(overall, iteration, &mut search.tried, &mut added);
            return Growth { nearest: overall, added, failure };
        }
        if s.regrasp != RegraspMode::None && search.goal_regrasps[overall] < s.goal_regrasps {
            search.goal_regrasps[overall] += 1;
            let target = self.goal_objective.clone();
            let failure =
                match self.regrasp(&mut search.regrasper, overall, &target, &mut search.rng, iteration) {
                    Ok(j) => {
                        search.regrasps += 1;
                        added.push(j);
                        self.connect(j, iteration, &mut search.tried, &mut added)
                    }
                    Err(e) => Some(e),
                };
            return Growth { nearest: overall, added, failure };
        }
        let tried = &search.tried;
        match self.nearest_to_goal(subgoal, |i| !tried[i]) {
            Some((i, _)) => {
                let failure = self.connect(i, iteration, &mut search.tried, &mut added);
                Growth { nearest: i, added, failure }
            }
            None => {
                let failure = Some(self.failures.record(PlanFailure::NoProgress));
                Growth { nearest: overall, added, failure }
            }
        }
    }

    /// An exploring iteration: the node nearest to the random `subgoal` regrasps (with
    /// probability `p_regrasp`) or extends towards it.
    fn explore(&mut self, search: &mut Search<'_>, subgoal: &[f64], iteration: usize) -> Growth {
        let s = self.p.settings;
        let (i, _) = self.timed_nearest(|index| index.nearest(subgoal)).expect("the tree has its root");
        let regrasp = s.regrasp != RegraspMode::None && search.rng.random::<f64>() < s.p_regrasp;
        let target = self.objective.towards(subgoal);
        let r = if regrasp {
            self.regrasp(&mut search.regrasper, i, &target, &mut search.rng, iteration)
                .inspect(|_| search.regrasps += 1)
        } else {
            self.extend(i, &target, iteration)
        };
        match r {
            Ok(j) => Growth { nearest: i, added: vec![j], failure: None },
            Err(e) => Growth { nearest: i, added: Vec::new(), failure: Some(e) },
        }
    }

    /// The result of the run started at `t0`, given to `observer`: the node closest to the goal
    /// and the path to it.
    fn finish(
        self,
        t0: Instant,
        status: PlanStatus,
        iterations: usize,
        regrasps: usize,
        observer: &mut dyn PlanObserver,
    ) -> PlanResult {
        let goal = self.p.goal;
        let (best, final_distance) = self
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (i, goal.distance(&n.q)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .unwrap_or((0, f64::INFINITY));
        let mut path = Vec::new();
        if !self.nodes.is_empty() {
            let mut k = Some(best);
            while let Some(i) = k {
                path.push(i);
                k = self.nodes[i].parent;
            }
            path.reverse();
        }
        let result = PlanResult {
            status,
            nodes: self.nodes,
            iterations,
            regrasps,
            time_s: t0.elapsed().as_secs_f64(),
            best,
            final_distance,
            path,
            failures: self.failures,
            nearest: self.nearest,
        };
        observer.finished(&result);
        result
    }
}

/// Plans from `p.start` to `p.goal` with the seeded RNG; stops on the goal, the node, iteration
/// or time limit, or when `interrupt` is set. Inputs of the wrong length and invalid settings are
/// an error ([`PlanProblem::validate`]); an inadmissible start ([`check_start`]) is the status
/// [`PlanStatus::InvalidStart`].
pub fn plan(
    p: &PlanProblem<'_>,
    seed: u64,
    interrupt: Option<&AtomicBool>,
    observer: &mut dyn PlanObserver,
) -> Result<PlanResult, FieldError> {
    p.validate()?;
    let t0 = Instant::now();
    let s = p.settings;
    let mut planner = Planner::new(p);
    if !planner.add_root() {
        return Ok(planner.finish(t0, PlanStatus::InvalidStart, 0, 0, observer));
    }
    observer.started(&planner.nodes);
    let mut best_distance = p.goal.distance(p.start);
    if best_distance <= s.tolerance {
        return Ok(planner.finish(t0, PlanStatus::Reached, 0, 0, observer));
    }
    let mut search = Search {
        rng: ChaCha8Rng::seed_from_u64(seed),
        regrasper: Regrasper::new(p.model, p.dynamics, p.trajopt, p.sampler, s, planner.objective.clone()),
        regrasps: 0,
        tried: vec![false; 1],
        goal_regrasps: vec![0; 1],
    };
    for it in 0..s.max_iterations {
        let stop = if interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
            Some(PlanStatus::Interrupted)
        } else if s.time_limit.is_some_and(|t| t0.elapsed().as_secs_f64() >= t) {
            Some(PlanStatus::TimeLimit)
        } else {
            None
        };
        if let Some(status) = stop {
            return Ok(planner.finish(t0, status, it, search.regrasps, observer));
        }
        let towards_goal = search.rng.random::<f64>() < s.p_goal;
        let subgoal = planner.subgoal(towards_goal, &mut search.rng);
        let grown = if towards_goal {
            planner.towards_goal(&mut search, &subgoal, it + 1)
        } else {
            planner.explore(&mut search, &subgoal, it + 1)
        };
        let mut reached = false;
        for &j in &grown.added {
            let d = p.goal.distance(&planner.nodes[j].q);
            best_distance = best_distance.min(d);
            reached |= d <= s.tolerance;
        }
        planner.mark_nearest_time();
        let info = Iteration {
            iteration: it,
            subgoal,
            towards_goal,
            nearest: grown.nearest,
            added: grown.added,
            failure: grown.failure,
            nodes: planner.nodes.len(),
            best_distance,
        };
        observer.iteration(&info, &planner.nodes);
        let status = if reached {
            PlanStatus::Reached
        } else if planner.nodes.len() >= s.max_nodes {
            PlanStatus::NodeLimit
        } else {
            continue;
        };
        return Ok(planner.finish(t0, status, it + 1, search.regrasps, observer));
    }
    Ok(planner.finish(t0, PlanStatus::IterationLimit, s.max_iterations, search.regrasps, observer))
}
