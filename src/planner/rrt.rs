//! The RRT over full states (Pang et al., T-RO 2023): subgoals on the object, nearest node by the
//! reachability metric, extension by the capped one-step least-squares command and an exact (or
//! smoothed) rollout, and regrasps through the contact sampler.

use super::nearest::NearestIndex;
use super::node::{Edge, Node, Reachability};
use super::regrasp::Regrasper;
use super::settings::{PlannerSettings, RegraspMode, RolloutMode};
use super::status::PlanStatus;
use crate::dynamics::{DynamicsSettings, Mode, Simulator, StepOutput, StepRequest};
use crate::goal::GoalCost;
use crate::model::Model;
use crate::sampler::{Admissible, SamplerSettings};
use crate::trajopt::{TrajoptSettings, capped_command, linearize};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// A planning query with everything it uses.
#[derive(Clone, Copy, Debug)]
pub struct PlanProblem<'a> {
    /// The system.
    pub model: &'a Model,
    /// Dynamics settings.
    pub dynamics: &'a DynamicsSettings,
    /// The capped one-step command (cap, kappa of the linearization).
    pub trajopt: &'a TrajoptSettings,
    /// Sampler settings of goal-conditioned regrasps.
    pub sampler: &'a SamplerSettings,
    /// Planner settings.
    pub settings: &'a PlannerSettings,
    /// Start configuration.
    pub start: &'a [f64],
    /// Goal object pose and weights.
    pub goal: &'a GoalCost,
    /// Bounds of the object coordinates for subgoals.
    pub object_bounds: &'a [[f64; 2]],
}

/// What one iteration did.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Added node `0` by extension.
    Extended(usize),
    /// Added node `0` by a regrasp.
    Regrasped(usize),
    /// Nothing added: the reason.
    Failed(&'static str),
}

/// One iteration, for observers.
#[derive(Clone, Debug, PartialEq)]
pub struct Iteration {
    /// Iteration number (from 0).
    pub iteration: usize,
    /// The subgoal (object pose).
    pub subgoal: Vec<f64>,
    /// Whether the subgoal was the goal.
    pub towards_goal: bool,
    /// The node extended or regrasped from.
    pub nearest: usize,
    /// What happened.
    pub action: Action,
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

/// Counts of things that went wrong (none is fatal).
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PlanFailures {
    /// Capped-command QPs that failed.
    pub command: usize,
    /// Rollouts whose step failed.
    pub rollout: usize,
    /// New states whose smoothed linearization failed (not added).
    pub linearization: usize,
    /// Regrasps that found no configuration.
    pub regrasp: usize,
    /// Extensions skipped because the capped command was (almost) zero.
    pub no_progress: usize,
}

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
    /// Node indices from the root to `best`.
    pub path: Vec<usize>,
    /// Failure counts.
    pub failures: PlanFailures,
}

struct Planner<'a> {
    p: PlanProblem<'a>,
    sim: Simulator<'a>,
    out: StepOutput,
    nodes: Vec<Node>,
    index: NearestIndex,
    failures: PlanFailures,
}

impl<'a> Planner<'a> {
    /// Linearizes `q` and appends it; `None` if the linearization failed.
    fn add(&mut self, q: Vec<f64>, parent: Option<usize>, edge: Edge, iteration: usize) -> Option<usize> {
        let m = self.p.model;
        let lin = linearize(&mut self.sim, &q, self.p.trajopt.kappa, &mut self.out);
        if !lin.status.is_ok() {
            self.failures.linearization += 1;
            return None;
        }
        let b_u = lin.b_object(m.n_u_obj);
        let reach = Reachability::new(&lin.c[..m.n_u_obj], &b_u, self.p.settings.eps);
        self.index.push(reach.clone());
        self.nodes.push(Node { q, parent, edge, c: lin.c, b: lin.b, reach, iteration });
        Some(self.nodes.len() - 1)
    }

    fn extend(&mut self, i: usize, subgoal: &[f64], iteration: usize) -> Action {
        let m = self.p.model;
        let no = m.n_u_obj;
        let node = &self.nodes[i];
        let goal = GoalCost::new(subgoal.to_vec(), self.p.goal.weights.clone());
        let limits = m.robot_limits();
        let b_u = {
            let mut b = crate::math::DenseMat::zeros(no, m.n_a);
            b.data.copy_from_slice(&node.b.data[..no * m.n_a]);
            b
        };
        let cmd = capped_command(&goal, &node.c[..no], &b_u, &node.q[no..], &limits, self.p.trajopt.u_max, self.p.trajopt.regularization);
        if !cmd.status.is_ok() {
            self.failures.command += 1;
            return Action::Failed("command");
        }
        if cmd.u_r.iter().all(|u| u.abs() < self.p.settings.min_command) {
            self.failures.no_progress += 1;
            return Action::Failed("no_progress");
        }
        let u: Vec<f64> = node.q[no..].iter().zip(&cmd.u_r).map(|(a, b)| a + b).collect();
        let mode = match self.p.settings.rollout {
            RolloutMode::Exact => Mode::Exact,
            RolloutMode::Smoothed => Mode::Smoothed { kappa: self.p.trajopt.kappa },
        };
        let q = node.q.clone();
        let req = StepRequest { mode, gradients: crate::dynamics::Gradients::None, contacts: false };
        if self.sim.step_into(&q, &u, &req, &mut self.out).is_err() || !self.out.status().is_ok() {
            self.failures.rollout += 1;
            return Action::Failed("rollout");
        }
        let next = self.out.q_next.clone();
        match self.add(next, Some(i), Edge::Command(u), iteration) {
            Some(j) => Action::Extended(j),
            None => Action::Failed("linearization"),
        }
    }
}

/// Checks the start: right length, finite, within the joint limits, not penetrating.
pub fn start_is_valid(model: &Model, start: &[f64]) -> bool {
    if start.len() != model.n_q || !start.iter().all(|v| v.is_finite()) {
        return false;
    }
    let no = model.n_u_obj;
    let mut adm = Admissible::new(model, model.robot_limits(), 0.0);
    adm.is_admissible(&start[..no], &start[no..])
}

/// Plans from `p.start` to `p.goal` with the seeded RNG; stops on the goal, the node, iteration
/// or time limit, or when `interrupt` is set.
pub fn plan(p: &PlanProblem<'_>, seed: u64, interrupt: Option<&AtomicBool>, observer: &mut dyn PlanObserver) -> PlanResult {
    let t0 = Instant::now();
    let m = p.model;
    let no = m.n_u_obj;
    let s = p.settings;
    let mut planner = Planner {
        p: *p,
        sim: Simulator::new(m, p.dynamics.clone()),
        out: StepOutput::default(),
        nodes: Vec::new(),
        index: NearestIndex::new(no),
        failures: PlanFailures::default(),
    };
    let finish = |planner: Planner<'_>, status: PlanStatus, iterations: usize, regrasps: usize, observer: &mut dyn PlanObserver| {
        let goal = planner.p.goal;
        let (best, final_distance) = planner
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (i, goal.distance(&n.q)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .unwrap_or((0, f64::INFINITY));
        let mut path = Vec::new();
        if !planner.nodes.is_empty() {
            let mut k = Some(best);
            while let Some(i) = k {
                path.push(i);
                k = planner.nodes[i].parent;
            }
            path.reverse();
        }
        let result = PlanResult {
            status,
            nodes: planner.nodes,
            iterations,
            regrasps,
            time_s: t0.elapsed().as_secs_f64(),
            best,
            final_distance,
            path,
            failures: planner.failures,
        };
        observer.finished(&result);
        result
    };
    if !start_is_valid(m, p.start) || planner.add(p.start.to_vec(), None, Edge::Root, 0).is_none() {
        return finish(planner, PlanStatus::InvalidStart, 0, 0, observer);
    }
    observer.started(&planner.nodes);
    let mut best_distance = p.goal.distance(p.start);
    if best_distance <= s.tolerance {
        return finish(planner, PlanStatus::Reached, 0, 0, observer);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut regrasper = Regrasper::new(m, p.dynamics, p.trajopt, p.sampler, s, p.goal.weights.clone());
    let mut regrasps = 0;
    for it in 0..s.max_iterations {
        if interrupt.is_some_and(|f| f.load(Ordering::Relaxed)) {
            return finish(planner, PlanStatus::Interrupted, it, regrasps, observer);
        }
        if s.time_limit.is_some_and(|t| t0.elapsed().as_secs_f64() >= t) {
            return finish(planner, PlanStatus::TimeLimit, it, regrasps, observer);
        }
        let towards_goal = rng.random::<f64>() < s.p_goal;
        let subgoal: Vec<f64> = if towards_goal {
            p.goal.goal.clone()
        } else {
            p.object_bounds.iter().map(|b| rng.random_range(b[0]..=b[1])).collect()
        };
        let (nearest, _) = planner.index.nearest(&subgoal).expect("the tree has its root");
        let regrasp = s.regrasp != RegraspMode::None && rng.random::<f64>() < s.p_regrasp;
        let action = if regrasp {
            let x = planner.nodes[nearest].q[..no].to_vec();
            match regrasper.regrasp(&x, &subgoal, &mut rng) {
                Some(qa) => {
                    let q: Vec<f64> = x.iter().chain(&qa).copied().collect();
                    match planner.add(q, Some(nearest), Edge::Regrasp, it + 1) {
                        Some(j) => {
                            regrasps += 1;
                            Action::Regrasped(j)
                        }
                        None => Action::Failed("linearization"),
                    }
                }
                None => {
                    planner.failures.regrasp += 1;
                    Action::Failed("regrasp")
                }
            }
        } else {
            planner.extend(nearest, &subgoal, it + 1)
        };
        let mut reached = false;
        if let Action::Extended(j) | Action::Regrasped(j) = action {
            let d = p.goal.distance(&planner.nodes[j].q);
            best_distance = best_distance.min(d);
            reached = d <= s.tolerance;
        }
        let info = Iteration { iteration: it, subgoal, towards_goal, nearest, action, nodes: planner.nodes.len(), best_distance };
        observer.iteration(&info, &planner.nodes);
        if reached {
            return finish(planner, PlanStatus::Reached, it + 1, regrasps, observer);
        }
        if planner.nodes.len() >= s.max_nodes {
            return finish(planner, PlanStatus::NodeLimit, it + 1, regrasps, observer);
        }
    }
    finish(planner, PlanStatus::IterationLimit, s.max_iterations, regrasps, observer)
}
