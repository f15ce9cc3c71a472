//! `contactplan plan`: the global planner, the project's main job.

use super::common::{load_task, object_pose, parse_vec, print_json, with_threads};
use anyhow::{Result, anyhow};
use contactplan::model::check_vec;
use contactplan::planner::{
    Edge, Iteration, Node, PlanObserver, PlanProblem, PlanResult, PlannerSettings, RegraspMode, RolloutMode,
    plan,
};
use contactplan::sampler::Admissible;
use contactplan::viz::RunInfo;
use contactplan::viz::plan_log::PlanLog;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Arguments of `contactplan plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// Task file, or `planar_pushing` / `planar_hand` (default: built-in planar pushing).
    task: Option<PathBuf>,
    /// Start: the full state q, comma-separated (default: the task's query.start).
    #[arg(long, allow_hyphen_values = true)]
    start: Option<String>,
    /// Goal object pose (default: the task's query.goal).
    #[arg(long, allow_hyphen_values = true)]
    goal: Option<String>,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Node limit (default: the task's planner.max_nodes).
    #[arg(long)]
    max_nodes: Option<usize>,
    /// Iteration limit (default: the task's planner.max_iterations).
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Wall-time limit in seconds (default: the task's planner.time_limit, none).
    #[arg(long)]
    time_limit: Option<f64>,
    /// Regrasp strategy.
    #[arg(long, value_enum)]
    regrasp: Option<RegraspMode>,
    /// Dynamics of the extend rollouts.
    #[arg(long, value_enum)]
    rollout: Option<RolloutMode>,
    /// MCAP log path (default: logs/<task>-<seed>.mcap).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Write no log.
    #[arg(long, conflicts_with = "log")]
    no_log: bool,
    /// Worker threads of the regrasp sampler (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Feeds the log and the progress bar.
struct Observers<'a, 'm> {
    log: Option<&'a mut PlanLog<'m>>,
    bar: &'a indicatif::ProgressBar,
}

impl PlanObserver for Observers<'_, '_> {
    fn started(&mut self, tree: &[Node]) {
        if let Some(l) = self.log.as_deref_mut() {
            l.started(tree);
        }
    }
    fn iteration(&mut self, it: &Iteration, tree: &[Node]) {
        if let Some(l) = self.log.as_deref_mut() {
            l.iteration(it, tree);
        }
        self.bar.set_position(it.nodes as u64);
        if it.iteration.is_multiple_of(16) {
            self.bar.set_message(format!("best {:.3}", it.best_distance));
        }
    }
    fn finished(&mut self, r: &PlanResult) {
        if let Some(l) = self.log.as_deref_mut() {
            l.finished(r);
        }
    }
}

fn settings_from(task: &contactplan::task::Task, a: &PlanArgs) -> Result<PlannerSettings> {
    let mut s = task.planner.clone();
    if let Some(v) = a.max_nodes {
        s.max_nodes = v;
    }
    if let Some(v) = a.max_iterations {
        s.max_iterations = v;
    }
    if let Some(v) = a.time_limit {
        s.time_limit = Some(v);
    }
    if let Some(v) = a.regrasp {
        s.regrasp = v;
    }
    if let Some(v) = a.rollout {
        s.rollout = v;
    }
    s.validate().map_err(|e| anyhow!("{}", e.to_string().replacen("planner.", "--", 1).replace('_', "-")))?;
    Ok(s)
}

pub fn run(a: PlanArgs) -> Result<()> {
    let task = load_task(a.task.as_deref())?;
    let m = &task.model;
    let names = m.coordinate_names();
    let start = match a.start.as_deref() {
        Some(t) => parse_vec("--start", t, Some((m.n_q, &names.join(", "))))?,
        None => task.query.start.clone(),
    };
    let start_flag = if a.start.is_some() { "--start" } else { "query.start" };
    check_vec(start_flag, &start, m.n_q).map_err(|e| anyhow!("{e}"))?;
    task.check_object_pose(start_flag, &start[..m.n_u_obj])
        .map_err(|e| anyhow!("{e} (object part of the start)"))?;
    let no = m.n_u_obj;
    for (k, (v, l)) in start[no..].iter().zip(m.robot_limits()).enumerate() {
        if *v < l[0] || *v > l[1] {
            return Err(anyhow!(
                "{start_flag} = {start:?}: robot coordinate {} = {v} is outside its joint limits {l:?}",
                names[no + k]
            ));
        }
    }
    let mut adm = Admissible::new(m, m.robot_limits(), 0.0);
    let phi = adm.min_phi(&start[..no], &start[no..]);
    if phi < 0.0 {
        return Err(anyhow!(
            "{start_flag} = {start:?}: the start penetrates (smallest signed distance {phi:.6} m)"
        ));
    }
    let goal = object_pose(&task, "--goal", a.goal.as_deref(), &task.query.goal)?;
    let settings = settings_from(&task, &a)?;
    let goal_cost = task.goal_cost(&goal);
    let problem = PlanProblem {
        model: m,
        dynamics: &task.dynamics,
        trajopt: &task.trajopt,
        sampler: &task.sampler,
        settings: &settings,
        start: &start,
        goal: &goal_cost,
        object_bounds: &task.query.object_bounds,
    };
    let log_path = if a.no_log {
        None
    } else {
        Some(a.log.clone().unwrap_or_else(|| PathBuf::from(format!("logs/{}-{}.mcap", m.name, a.seed))))
    };
    let mut log = match &log_path {
        Some(p) => {
            let mut parameters = BTreeMap::new();
            parameters.insert("planner".to_string(), serde_json::to_string(&settings)?);
            parameters.insert("start".to_string(), format!("{start:?}"));
            parameters.insert("goal".to_string(), format!("{goal:?}"));
            parameters.insert("seed".to_string(), a.seed.to_string());
            let info = RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters };
            Some(PlanLog::create(p, m, &goal, &info)?)
        }
        None => None,
    };
    // Ctrl-C stops the planner after the current iteration; the log is then finished normally.
    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupt.clone();
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let bar = super::common::progress_bar(settings.max_nodes as u64, "planning");
    let result = {
        let mut obs = Observers { log: log.as_mut(), bar: &bar };
        with_threads(a.threads, || plan(&problem, a.seed, Some(&interrupt), &mut obs))?
    };
    bar.finish_and_clear();
    let written = match log {
        Some(l) => Some(l.finish()?),
        None => None,
    };
    let path: Vec<Value> = result
        .path
        .iter()
        .map(|&i| {
            let n = &result.nodes[i];
            match &n.edge {
                Edge::Root => json!({"q": n.q, "start": true}),
                Edge::Command(u) => json!({"q": n.q, "u": u}),
                Edge::Regrasp => json!({"q": n.q, "regrasp": true}),
            }
        })
        .collect();
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    if a.json {
        print_json(&json!({
            "status": result.status.as_str(),
            "nodes": result.nodes.len(),
            "iterations": result.iterations,
            "regrasps": result.regrasps,
            "time_s": result.time_s,
            "final_distance": num(result.final_distance),
            "path": path,
            "log": written.as_ref().map(|p| p.display().to_string()),
            "task": m.name,
            "seed": a.seed,
            "goal": goal,
            "failures": result.failures,
        }));
    } else {
        println!("task {} ({}), seed {}", m.name, task.origin, a.seed);
        println!("start {start:?} -> goal {goal:?} (tolerance {})", settings.tolerance);
        println!(
            "{}: {} nodes, {} iterations, {} regrasps in {:.3} s; final distance {:.4}",
            result.status,
            result.nodes.len(),
            result.iterations,
            result.regrasps,
            result.time_s,
            result.final_distance
        );
        let steps = result.path.len().saturating_sub(1);
        let regrasps = result.path.iter().filter(|&&i| matches!(result.nodes[i].edge, Edge::Regrasp)).count();
        println!("path: {steps} steps ({regrasps} regrasps)");
        let f = &result.failures;
        println!(
            "failures: {} commands, {} rollouts, {} linearizations, {} regrasps, {} without progress, {} out of bounds",
            f.command, f.rollout, f.linearization, f.regrasp, f.no_progress, f.out_of_bounds
        );
        if let Some(p) = &written {
            println!("log: {} (open it in Foxglove with planners/foxglove_layout.json)", p.display());
        }
    }
    Ok(())
}
