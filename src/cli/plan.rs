//! `contactplan plan`: the global planner, the project's main job.

use super::common::{
    Interrupt, LiveArgs, finite_or_null, flag_error, goal_pose, load_task, named, parse_vec, print_json,
    with_threads,
};
use super::format::{fixed, num, vector};
use anyhow::{Result, anyhow};
use contactplan::planner::{
    Edge, Iteration, Node, PlanObserver, PlanProblem, PlanResult, PlannerSettings, RegraspMode, RolloutMode,
    check_start, collapse_regrasps, plan,
};
use contactplan::trajectory::Trajectory;
use contactplan::trajectory::refine::RefineReport;
use contactplan::viz::RunInfo;
use contactplan::viz::plan_log::PlanLog;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Arguments of `contactplan plan`.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    /// Task file, or `planar_pushing` / `planar_hand` [default: planar_pushing].
    task: Option<PathBuf>,
    /// Start: the full state q, comma-separated [default: the task file's [query] start].
    #[arg(long, allow_hyphen_values = true)]
    start: Option<String>,
    /// Goal object pose, comma-separated object coordinates (a free body: qw, qx, qy, qz, x, y, z) [default: the task file's [query] goal].
    #[arg(long, allow_hyphen_values = true)]
    goal: Option<String>,
    /// Goal object pose with each free body's orientation as roll, pitch, yaw (rad): r, p, y, x, y, z
    /// [default: --goal]
    #[arg(long, allow_hyphen_values = true, conflicts_with = "goal")]
    goal_rpy: Option<String>,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Node limit [default: the task file's [planner] max_nodes].
    #[arg(long)]
    max_nodes: Option<usize>,
    /// Iteration limit [default: the task file's [planner] max_iterations].
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Wall-time limit in seconds, > 0 [default: the task file's [planner] time_limit, none].
    #[arg(long)]
    time_limit: Option<f64>,
    /// Regrasp strategy [default: the task file's [planner] regrasp].
    #[arg(long, value_parser = named::<RegraspMode>(RegraspMode::NAMES))]
    regrasp: Option<RegraspMode>,
    /// Dynamics of the extend rollouts [default: the task file's [planner] rollout].
    #[arg(long, value_parser = named::<RolloutMode>(RolloutMode::NAMES))]
    rollout: Option<RolloutMode>,
    /// MCAP log path; its folder must exist [default: logs/<task>-<seed>.mcap, folder created].
    #[arg(long)]
    log: Option<PathBuf>,
    /// Write no log.
    #[arg(long, conflicts_with = "log")]
    no_log: bool,
    /// Write the path as a robot-ready trajectory: JSON (`.json`) or CSV (other extensions):
    /// time-stamped q, the command u that takes the previous q to this one in one exact step,
    /// segment index, regrasp and transition flags (README, "Exporting a trajectory"); its
    /// folder must exist [default: none].
    #[arg(long, conflicts_with = "seeds")]
    trajectory: Option<PathBuf>,
    /// Refine the path by trajectory optimization on the smoothed dynamics (as `contactplan
    /// refine`, settings in the task's [refine]) and report it; `--trajectory` then writes the
    /// refined trajectory.
    #[arg(long, conflicts_with = "seeds")]
    refine: bool,
    #[command(flatten)]
    live: LiveArgs,
    /// Worker threads of the regrasp sampler, >= 1 [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Plan for this many seeds (`--seed`, `--seed + 1`, ...) and print a summary: reached count,
    /// median nodes and time, time per 1000 iterations [default: one run].
    #[arg(long, conflicts_with = "live")]
    seeds: Option<u64>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// No progress bar and no hints: only results and errors.
    #[arg(long, short)]
    quiet: bool,
}

/// Feeds the log and the progress bar, and says on stderr when planning has started.
struct Observers<'a, 'm> {
    log: Option<&'a mut PlanLog<'m>>,
    bar: &'a indicatif::ProgressBar,
    /// Whether the "started" line is still to be printed (once per process).
    announce: &'a AtomicBool,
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
        if self.announce.swap(false, Ordering::SeqCst) {
            // Also the readiness signal the Ctrl-C test waits for.
            self.bar.suspend(|| {
                super::common::hint("planning: started (Ctrl-C stops after the current iteration)")
            });
        }
        self.bar.set_position(it.nodes as u64);
        if it.iteration.is_multiple_of(16) {
            super::common::progress_message(
                self.bar,
                "planning",
                &format!("best {}", super::format::num_sig(it.best_distance, 3)),
            );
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
    s.validate_for(task.model.n_v_obj).map_err(|e| flag_error(e, "planner"))?;
    Ok(s)
}

pub fn run(a: PlanArgs) -> Result<()> {
    // Outputs and live flags first: a bad path fails before any work.
    super::common::set_quiet(a.quiet);
    super::output::check_optional("--log", a.log.as_deref())?;
    super::output::check_optional("--trajectory", a.trajectory.as_deref())?;
    a.live.check()?;
    super::common::check_threads(a.threads)?;
    let task = load_task(a.task.as_deref())?;
    if !a.no_log && a.log.is_none() {
        let n = a.seeds.unwrap_or(1).max(1);
        for seed in a.seed..a.seed.saturating_add(n) {
            super::output::prepare_default_log(&default_log_path(&task.model.name, seed))?;
        }
    }
    let m = &task.model;
    let names = m.coordinate_names();
    let start = match a.start.as_deref() {
        Some(t) => parse_vec("--start", t, Some((m.n_q, &names.join(", "))))?,
        None => task.query.start.clone(),
    };
    let start_flag = if a.start.is_some() { "--start" } else { "query.start" };
    check_start(m, &task.query.object_bounds, &start, task.planner.start_penetration, start_flag)
        .map_err(|e| super::common::start_error(&task, &start, e))?;
    let goal = goal_pose(&task, a.goal.as_deref(), a.goal_rpy.as_deref())?;
    let settings = settings_from(&task, &a)?;
    let goal_cost = task.goal_cost(&goal);
    let problem = PlanProblem { settings: &settings, start: &start, ..task.plan_problem(&goal_cost) };
    // Ctrl-C (or SIGTERM) stops the planner after the current iteration; the log is then
    // finished normally.
    let interrupt = Interrupt::install();
    let announce = AtomicBool::new(true);
    let default_log = |seed: u64| default_log_path(&m.name, seed);
    // The path as a trajectory, refined with --refine (and its report).
    let export = |result: &PlanResult| -> Result<Exported> {
        let mut sim = contactplan::dynamics::Simulator::new(m, task.dynamics.clone());
        let t = Trajectory::from_path(&mut sim, &result.nodes, &result.path)
            .map_err(|e| anyhow!("the path's trajectory: {e}"))?;
        Ok(if a.refine {
            let (t, report) = super::refine::refine_trajectory(&task, &t, &goal);
            (t, Some(report))
        } else {
            (t, None)
        })
    };
    // One run: the result, the log written, and the trajectory when --trajectory or --refine
    // asks for it (computed once, before the log closes, so that the log can replay it).
    let run_one = |seed: u64,
                   log_path: Option<PathBuf>|
     -> Result<(PlanResult, Option<PathBuf>, Option<Exported>)> {
        // The sinks (file and/or live view) and the log drawing into them.
        let mut rec = a.live.recorder(log_path.as_deref())?;
        let mut log = match rec.as_mut() {
            Some(r) => {
                let mut parameters = BTreeMap::new();
                parameters.insert("planner".to_string(), serde_json::to_string(&settings)?);
                parameters.insert("start".to_string(), serde_json::to_string(&start)?);
                parameters.insert("goal".to_string(), serde_json::to_string(&goal)?);
                parameters.insert("seed".to_string(), seed.to_string());
                RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters }.write(r)?;
                // The channels exist before the live server starts.
                let log = PlanLog::new(r, m, &goal);
                a.live.start(r, &interrupt)?;
                Some(log)
            }
            None => None,
        };
        let bar = super::common::progress_bar(settings.max_nodes as u64, "planning");
        let result = {
            let mut obs = Observers { log: log.as_mut(), bar: &bar, announce: &announce };
            with_threads(a.threads, || plan(&problem, seed, Some(&interrupt.flag), &mut obs))?
                .map_err(|e| anyhow!("{e}"))?
        };
        bar.finish_and_clear();
        let exported = if a.trajectory.is_some() || a.refine { Some(export(&result)?) } else { None };
        // The refined trajectory is replayed in the same log after the path.
        if a.refine
            && let (Some(log), Some((t, _))) = (log.as_mut(), &exported)
        {
            log.trajectory_replay("refined", &t.steps.iter().map(|s| s.q.clone()).collect::<Vec<_>>());
        }
        drop(log);
        let written = match rec.as_mut() {
            Some(r) => {
                let written = r.finish_file()?;
                a.live.linger(r, &interrupt)?;
                written
            }
            None => None,
        };
        Ok((result, written, exported))
    };
    if let Some(n) = a.seeds {
        if n == 0 {
            return Err(anyhow!("--seeds = 0: must be >= 1"));
        }
        if a.log.is_some() {
            return Err(anyhow!(
                "--log names one file; with --seeds each run logs to logs/<task>-<seed>.mcap (or use --no-log)"
            ));
        }
        return seeds_summary(
            &a,
            n,
            |seed| run_one(seed, (!a.no_log).then(|| default_log(seed))).map(|(r, log, _)| (r, log)),
            &interrupt.flag,
        );
    }
    let log_path = if a.no_log { None } else { Some(a.log.clone().unwrap_or_else(|| default_log(a.seed))) };
    let (result, written, exported) = run_one(a.seed, log_path)?;
    let trajectory = match (&a.trajectory, &exported) {
        (Some(file), Some((t, _))) => {
            t.write(file).map_err(|e| anyhow!("--trajectory {}: cannot write: {e}", file.display()))?;
            Some((file.display().to_string(), t.steps.len()))
        }
        _ => None,
    };
    let refine_report = exported.and_then(|(_, r)| r);
    // The reported path: consecutive regrasps at one object pose collapsed into the last (the
    // tree and the log keep them all).
    let reported = collapse_regrasps(&result.nodes, &result.path, m.n_u_obj);
    let collapsed = result.path.len() - reported.len();
    let path: Vec<Value> = reported
        .iter()
        .map(|&i| {
            let n = &result.nodes[i];
            match &n.edge {
                Edge::Root => json!({"node": i, "q": n.q, "start": true}),
                Edge::Command(u) => json!({"node": i, "q": n.q, "u": u}),
                Edge::Regrasp => json!({"node": i, "q": n.q, "regrasp": true}),
            }
        })
        .collect();
    if a.json {
        print_json(&json!({
            "status": result.status.as_str(),
            "nodes": result.nodes.len(),
            "iterations": result.iterations,
            "regrasps": result.regrasps,
            "time_s": result.time_s,
            "final_distance": finite_or_null(result.final_distance),
            "path": path,
            "collapsed_regrasps": collapsed,
            "log": written.as_ref().map(|p| p.display().to_string()),
            "trajectory": trajectory.as_ref().map(|(p, _)| p),
            "refine": refine_report,
            "task": m.name,
            "seed": a.seed,
            "goal": goal,
            "failures": result.failures,
            "nearest_time_s": result.nearest.total_s,
            "nearest_seconds_cumulative": result.nearest.cumulative_s,
            "nearest_seconds_per_1000_nodes": result.nearest.per_block_s(),
            "peak_rss_bytes": peak_rss_bytes(),
        }));
    } else {
        println!("task {} ({}), seed {}", m.name, task.origin, a.seed);
        println!(
            "start {} -> goal {} (tolerance {})",
            vector(&start),
            vector(&goal),
            num(settings.tolerance)
        );
        println!(
            "{}: {} nodes, {} iterations, {} regrasps in {} s; final distance {}",
            result.status,
            result.nodes.len(),
            result.iterations,
            result.regrasps,
            num(result.time_s),
            num(result.final_distance)
        );
        let steps = reported.len().saturating_sub(1);
        let regrasps = reported.iter().filter(|&&i| matches!(result.nodes[i].edge, Edge::Regrasp)).count();
        let note = if collapsed > 0 {
            format!(
                "; {collapsed} consecutive regrasps at the same object pose collapsed, the tree keeps them"
            )
        } else {
            String::new()
        };
        println!("path: {steps} steps ({regrasps} regrasps{note})");
        let f = &result.failures;
        println!(
            "failures: {} commands, {} rollouts, {} linearizations, {} regrasps, {} without progress, {} out of bounds",
            f.command, f.rollout, f.linearization, f.regrasp, f.no_progress, f.out_of_bounds
        );
        if let Some(r) = &refine_report {
            super::refine::print_report(r);
        }
        if let Some((p, n)) = &trajectory {
            println!("trajectory: {p} ({n} steps of {} s)", num(task.dynamics.h));
        }
        if let Some(p) = &written {
            println!("log: {}", p.display());
            super::common::hint(&format!(
                "open the log in Foxglove with the layout {}",
                super::common::layout_path(contactplan::viz::layout_file(m)).display()
            ));
        }
    }
    not_reached(&[result.status])
}

/// A run's path as a trajectory (refined with `--refine`) and the refinement's report.
type Exported = (Trajectory, Option<RefineReport>);

/// The peak resident set size of this process so far (bytes): `VmHWM` of `/proc/self/status` on
/// Linux, `None` elsewhere or when it cannot be read.
fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.trim_start_matches("VmHWM:").trim().strip_suffix("kB")?.trim().parse().ok()?;
    Some(kib * 1024)
}

/// The default log path of a run: `logs/<task>-<seed>.mcap`.
fn default_log_path(task: &str, seed: u64) -> PathBuf {
    PathBuf::from(format!("logs/{task}-{seed}.mcap"))
}

/// Exit code 3 (see `cli::exit`) unless every run reached the goal.
fn not_reached(statuses: &[contactplan::planner::PlanStatus]) -> Result<()> {
    use contactplan::planner::PlanStatus;
    let missed: Vec<&PlanStatus> = statuses.iter().filter(|s| **s != PlanStatus::Reached).collect();
    match missed.first() {
        None => Ok(()),
        Some(s) => Err(super::common::NotReached {
            status: s.as_str().to_string(),
            unreached: (missed.len(), statuses.len()),
        }
        .into()),
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

/// Runs seeds `a.seed..a.seed + n` and prints a per-seed table and a summary. Unreached runs count
/// as infinitely many nodes in `median_nodes` (null when more than half fail).
fn seeds_summary(
    a: &PlanArgs,
    n: u64,
    mut run_one: impl FnMut(u64) -> Result<(PlanResult, Option<PathBuf>)>,
    interrupt: &AtomicBool,
) -> Result<()> {
    let mut runs = Vec::new();
    for seed in a.seed..a.seed + n {
        let (r, log) = run_one(seed)?;
        if !a.json {
            println!(
                "seed {seed:4}: {:<15} {:6} nodes {:7} iterations {:5} regrasps {:>8} s  distance {}",
                r.status.as_str(),
                r.nodes.len(),
                r.iterations,
                r.regrasps,
                fixed(r.time_s, 3),
                num(r.final_distance)
            );
        }
        let interrupted = r.status == contactplan::planner::PlanStatus::Interrupted;
        runs.push((seed, r, log));
        if interrupted || interrupt.load(Ordering::SeqCst) {
            break;
        }
    }
    let reached: Vec<&PlanResult> = runs
        .iter()
        .map(|(_, r, _)| r)
        .filter(|r| r.status == contactplan::planner::PlanStatus::Reached)
        .collect();
    let all_nodes: Vec<f64> = runs
        .iter()
        .map(|(_, r, _)| {
            if r.status == contactplan::planner::PlanStatus::Reached {
                r.nodes.len() as f64
            } else {
                f64::INFINITY
            }
        })
        .collect();
    let median_nodes = median(all_nodes).filter(|v| v.is_finite());
    let median_nodes_reached = median(reached.iter().map(|r| r.nodes.len() as f64).collect());
    let median_time_reached = median(reached.iter().map(|r| r.time_s).collect());
    let (its, secs) = runs.iter().fold((0usize, 0.0), |(i, t), (_, r, _)| (i + r.iterations, t + r.time_s));
    let per_1000 = if its > 0 { secs / its as f64 * 1000.0 } else { f64::NAN };
    let num = |v: Option<f64>| v.map_or(Value::Null, |x| json!(x));
    if a.json {
        let rows: Vec<Value> = runs
            .iter()
            .map(|(seed, r, log)| {
                json!({
                    "seed": seed, "status": r.status.as_str(), "nodes": r.nodes.len(), "iterations": r.iterations,
                    "regrasps": r.regrasps, "time_s": r.time_s,
                    "final_distance": finite_or_null(r.final_distance),
                    "log": log.as_ref().map(|p| p.display().to_string()),
                })
            })
            .collect();
        print_json(&json!({
            "runs": rows,
            "summary": {
                "seeds": runs.len(), "reached": reached.len(), "median_nodes": num(median_nodes),
                "median_nodes_reached": num(median_nodes_reached), "median_time_s_reached": num(median_time_reached),
                "time_per_1000_iterations_s": finite_or_null(per_1000),
            }
        }));
    } else {
        println!(
            "reached {}/{}; median nodes {} (reached runs: {}); median time to goal {}; {} s per 1000 iterations",
            reached.len(),
            runs.len(),
            median_nodes.map_or("-".into(), super::format::num),
            median_nodes_reached.map_or("-".into(), super::format::num),
            median_time_reached.map_or("-".into(), |v| format!("{} s", super::format::num(v))),
            if per_1000.is_finite() { super::format::num(per_1000) } else { "-".into() }
        );
    }
    let statuses: Vec<_> = runs.iter().map(|(_, r, _)| r.status).collect();
    not_reached(&statuses)
}
