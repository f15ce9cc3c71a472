//! `contactplan plan`: the global planner, the project's main job.

use super::common::{
    Interrupt, LiveArgs, finite_or_null, flag_error, load_task, named, parse_vec, print_json, with_threads,
};
use super::format::{fixed, num, plural, plural_noun, vector};
use anyhow::{Result, anyhow};
use contactplan::planner::{
    Edge, Iteration, Node, PlanObserver, PlanProblem, PlanResult, PlannerSettings, RegraspMode, RolloutMode,
    check_start, collapse_regrasps, plan,
};
use contactplan::trajectory::refine::RefineReport;
use contactplan::trajectory::{Trajectory, TransitionCounts};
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
    /// The goal: --goal, --goal-rpy or --goal-points.
    #[command(flatten)]
    goal: super::common::GoalArgs,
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
    /// Export the regrasps as teleports (the robot placed at the new grasp, no command), the raw
    /// export [default: every regrasp of `--trajectory` becomes a transition motion: lift off,
    /// collision-free move, close, every step an exact step].
    #[arg(long, conflicts_with = "seeds")]
    teleports: bool,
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
    let mut task = check_inputs(&a)?;
    let goal = a.goal.apply(&mut task)?;
    let job = Job::new(&a, &task, goal)?;
    if let Some(n) = a.seeds {
        let log = |seed| (!a.no_log).then(|| default_log_path(&task.model.name, seed));
        return seeds_summary(&a, n, |seed| job.run_one(seed, log(seed)), &job.interrupt.flag);
    }
    let log_path = if a.no_log {
        None
    } else {
        Some(a.log.clone().unwrap_or_else(|| default_log_path(&task.model.name, a.seed)))
    };
    let run = job.run_one(a.seed, log_path)?;
    let trajectory = write_trajectory(a.trajectory.as_deref(), run.exported.as_ref())?;
    if a.json {
        print_plan_json(&job, &run, trajectory.as_ref());
    } else {
        print_plan_text(&job, &run, trajectory.as_ref());
    }
    not_reached(&[run.result.status])?;
    // A plan that reached, whose `--refine` was interrupted: exit code 3 as `refine`'s.
    match run.exported.as_ref().and_then(|(_, report, _)| report.as_ref()) {
        Some(r) if r.status == contactplan::trajectory::refine::RefineStatus::Interrupted => {
            Err(super::refine::Interrupted { passes: r.passes }.into())
        }
        _ => Ok(()),
    }
}

/// The checks before any work: the output paths, the live and thread flags, `--seeds` with its
/// logs, the task; creates the default log folder when it is used.
fn check_inputs(a: &PlanArgs) -> Result<contactplan::task::Task> {
    super::common::set_quiet(a.quiet);
    super::output::check_optional("--log", a.log.as_deref())?;
    super::output::check_optional("--trajectory", a.trajectory.as_deref())?;
    a.live.check()?;
    super::common::check_threads(a.threads)?;
    if let Some(n) = a.seeds {
        if n == 0 {
            return Err(anyhow!("--seeds = 0: must be >= 1"));
        }
        if a.log.is_some() {
            return Err(anyhow!(
                "--log names one file; with --seeds each run logs to logs/<task>-<seed>.mcap (or use --no-log)"
            ));
        }
    }
    let task = load_task(a.task.as_deref())?;
    if a.refine && task.planner.increments > 1 {
        return Err(anyhow!("--refine: {}", super::refine::increments_unsupported(task.planner.increments)));
    }
    if !a.no_log && a.log.is_none() {
        let n = a.seeds.unwrap_or(1).max(1);
        for seed in a.seed..a.seed.saturating_add(n) {
            super::output::prepare_default_log(&default_log_path(&task.model.name, seed))?;
        }
    }
    Ok(task)
}

/// One planning job: the task with the checked start, goal and settings that every run (every
/// seed) shares, and the Ctrl-C handler.
struct Job<'a> {
    a: &'a PlanArgs,
    task: &'a contactplan::task::Task,
    start: Vec<f64>,
    goal: Vec<f64>,
    goal_cost: contactplan::goal::GoalCost,
    settings: PlannerSettings,
    /// Ctrl-C (or SIGTERM) stops the planner after the current iteration; the log is then
    /// finished normally.
    interrupt: Interrupt,
    /// Whether the "started" line is still to be printed (once per process).
    announce: AtomicBool,
}

/// What one run gives: the planner's result, the log written, and the trajectory when
/// `--trajectory` or `--refine` asks for it.
struct Run {
    result: PlanResult,
    log: Option<PathBuf>,
    exported: Option<Exported>,
}

impl<'a> Job<'a> {
    /// The start (`--start` or the task's, checked admissible), the goal and the settings.
    fn new(a: &'a PlanArgs, task: &'a contactplan::task::Task, goal: Vec<f64>) -> Result<Self> {
        let m = &task.model;
        let names = m.coordinate_names();
        let start = match a.start.as_deref() {
            Some(t) => parse_vec("--start", t, Some((m.n_q, &names.join(", "))))?,
            None => task.query.start.clone(),
        };
        let start_flag = if a.start.is_some() { "--start" } else { "query.start" };
        check_start(m, &task.query.object_bounds, &start, task.planner.start_penetration, start_flag)
            .map_err(|e| super::common::start_error(task, &start, e))?;
        let settings = settings_from(task, a)?;
        let goal_cost = task.goal_cost(&goal);
        let interrupt = Interrupt::install();
        Ok(Job { a, task, start, goal, goal_cost, settings, interrupt, announce: AtomicBool::new(true) })
    }

    /// One run: plans with `seed`, logging to `log_path` (and the live view); the trajectory is
    /// computed once, before the log closes, so that the log can replay the refined one.
    fn run_one(&self, seed: u64, log_path: Option<PathBuf>) -> Result<Run> {
        let a = self.a;
        // The sinks (file and/or live view) and the log drawing into them.
        let mut rec = a.live.recorder(log_path.as_deref())?;
        let mut log = match rec.as_mut() {
            Some(r) => Some(self.open_log(r, seed)?),
            None => None,
        };
        let bar = super::common::progress_bar(self.settings.max_nodes as u64, "planning");
        let result = {
            let problem = PlanProblem {
                settings: &self.settings,
                start: &self.start,
                ..self.task.plan_problem(&self.goal_cost)
            };
            let mut obs = Observers { log: log.as_mut(), bar: &bar, announce: &self.announce };
            let flag = Some(&*self.interrupt.flag);
            with_threads(a.threads, || plan(&problem, seed, flag, &mut obs))?.map_err(|e| anyhow!("{e}"))?
        };
        bar.finish_and_clear();
        let exported =
            if a.trajectory.is_some() || a.refine { Some(self.export(&result, seed)?) } else { None };
        // The refined trajectory is replayed in the same log after the path.
        if a.refine
            && let (Some(log), Some((t, _, _))) = (log.as_mut(), &exported)
        {
            log.trajectory_replay("refined", &t.steps.iter().map(|s| s.q.clone()).collect::<Vec<_>>());
        }
        drop(log);
        let written = match rec.as_mut() {
            Some(r) => {
                let written = r.finish_file()?;
                a.live.linger(r, &self.interrupt)?;
                written
            }
            None => None,
        };
        Ok(Run { result, log: written, exported })
    }

    /// Writes the run's metadata to the recorder, makes the plan log's channels, then starts the
    /// live server (the channels exist before it starts).
    fn open_log<'m>(&'m self, r: &'m mut contactplan::log::Recorder, seed: u64) -> Result<PlanLog<'m>> {
        let mut parameters = BTreeMap::new();
        parameters.insert("planner".to_string(), serde_json::to_string(&self.settings)?);
        parameters.insert("start".to_string(), serde_json::to_string(&self.start)?);
        parameters.insert("goal".to_string(), serde_json::to_string(&self.goal)?);
        parameters.insert("seed".to_string(), seed.to_string());
        let task = self.task;
        RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters }.write(r)?;
        let log = PlanLog::new(r, &task.model, &self.goal).with_goal_points(&task.query.goal_points);
        self.a.live.start(r, &self.interrupt)?;
        Ok(log)
    }

    /// The path as a trajectory, refined with `--refine` (and its report), its regrasps made
    /// transition motions (drawn from `seed`, refined: from `[refine] seed`) unless `--teleports`.
    fn export(&self, result: &PlanResult, seed: u64) -> Result<Exported> {
        let task = self.task;
        let mut sim = contactplan::dynamics::Simulator::new(&task.model, task.dynamics.clone());
        let t = Trajectory::from_path(&mut sim, &result.nodes, &result.path, self.settings.increments)
            .map_err(|e| anyhow!("the path's trajectory: {e}"))?;
        let (t, report) = if self.a.refine {
            // The readiness signal of the refinement (the interruption test waits for it).
            super::common::hint("refining: started (Ctrl-C stops it and writes the best result so far)");
            let (t, report) =
                super::refine::refine_trajectory_until(task, &t, &self.goal, &self.interrupt.flag);
            (t, Some(report))
        } else {
            (t, None)
        };
        if self.a.teleports {
            // The raw export: the planner's checked transition motions as teleports too.
            let t = t.with_teleports(&mut sim).map_err(|e| anyhow!("the path's trajectory: {e}"))?;
            return Ok((t, report, None));
        }
        // Refined: the draws of `refine --trajectory`, so that both write the same file.
        let seed = if self.a.refine { task.refine.seed } else { seed };
        let (t, mut counts) = super::refine::with_transitions(task, &t, seed)?;
        if !self.a.refine {
            // The planner's checked regrasps are transition motions already: counted with those
            // made for the regrasps it did not check.
            (counts.inserted, counts.steps) = t.transition_motions();
        }
        Ok((t, report, Some(counts)))
    }
}

/// Writes the trajectory to `--trajectory`; its path and number of steps.
fn write_trajectory(
    file: Option<&std::path::Path>,
    exported: Option<&Exported>,
) -> Result<Option<(String, usize)>> {
    match (file, exported) {
        (Some(file), Some((t, _, _))) => {
            t.write(file).map_err(|e| anyhow!("--trajectory {}: cannot write: {e}", file.display()))?;
            Ok(Some((file.display().to_string(), t.steps.len())))
        }
        _ => Ok(None),
    }
}

/// The reported path: consecutive regrasps at one object pose collapsed into the last (the tree
/// and the log keep them all).
fn reported_path(job: &Job, r: &PlanResult) -> Vec<usize> {
    collapse_regrasps(&r.nodes, &r.path, job.task.model.n_u_obj)
}

/// The run as one JSON object.
fn print_plan_json(job: &Job, run: &Run, trajectory: Option<&(String, usize)>) {
    let result = &run.result;
    let reported = reported_path(job, result);
    let path: Vec<Value> = reported
        .iter()
        .map(|&i| {
            let n = &result.nodes[i];
            match &n.edge {
                Edge::Root => json!({"node": i, "q": n.q, "start": true}),
                Edge::Command(u) => json!({"node": i, "q": n.q, "u": u}),
                Edge::Regrasp => {
                    json!({"node": i, "q": n.q, "regrasp": true, "transition_steps": n.motion.len()})
                }
            }
        })
        .collect();
    print_json(json!({
        "status": result.status.as_str(),
        "nodes": result.nodes.len(),
        "iterations": result.iterations,
        "regrasps": result.regrasps,
        "time_s": result.time_s,
        "final_distance": finite_or_null(result.final_distance),
        "path": path,
        "collapsed_regrasps": result.path.len() - reported.len(),
        "log": run.log.as_ref().map(|p| p.display().to_string()),
        "trajectory": trajectory.map(|(p, _)| p),
        "refine": run.exported.as_ref().and_then(|(_, r, _)| r.as_ref()),
        "transitions": run.exported.as_ref().and_then(|(_, _, c)| c.as_ref()),
        "task": job.task.model.name,
        "seed": job.a.seed,
        "goal": job.goal,
        "goal_points": super::common::goal_points_json(job.task),
        "failures": result.failures,
        "nearest_time_s": result.nearest.total_s,
        "nearest_seconds_cumulative": result.nearest.cumulative_s,
        "nearest_seconds_per_1000_nodes": result.nearest.per_block_s(),
        "peak_rss_bytes": peak_rss_bytes(),
    }));
}

/// The run as text: task, query, outcome, path, failures, refinement, outputs.
fn print_plan_text(job: &Job, run: &Run, trajectory: Option<&(String, usize)>) {
    let (task, m, result) = (job.task, &job.task.model, &run.result);
    outln!("task {} ({}), seed {}", m.name, task.origin, job.a.seed);
    outln!(
        "start {} -> goal {} (tolerance {})",
        vector(&job.start),
        super::common::goal_text(task, &job.goal),
        num(job.settings.tolerance)
    );
    outln!(
        "{}: {}, {}, {} in {} s; final distance {}",
        result.status,
        plural(result.nodes.len(), "node"),
        plural(result.iterations, "iteration"),
        plural(result.regrasps, "regrasp"),
        num(result.time_s),
        num(result.final_distance)
    );
    let reported = reported_path(job, result);
    let collapsed = result.path.len() - reported.len();
    let steps = reported.len().saturating_sub(1);
    let regrasps = reported.iter().filter(|&&i| matches!(result.nodes[i].edge, Edge::Regrasp)).count();
    let note = if collapsed > 0 {
        format!(
            "; {} at the same object pose collapsed (kept in the tree)",
            plural(collapsed, "consecutive regrasp")
        )
    } else {
        String::new()
    };
    outln!("path: {} ({}{note})", plural(steps, "step"), plural(regrasps, "regrasp"));
    let f = &result.failures;
    outln!(
        "failures: {}, {}, {}, {}, {} without progress, {} out of bounds, {} across a gap, {} beyond effort limits, {} without a transition",
        plural(f.command, "command"),
        plural(f.rollout, "rollout"),
        plural(f.linearization, "linearization"),
        plural(f.regrasp, "regrasp"),
        f.no_progress,
        f.out_of_bounds,
        f.gap,
        f.effort,
        f.transition
    );
    if let Some((_, Some(r), _)) = &run.exported {
        super::refine::print_report(r);
    }
    if let Some((p, n)) = trajectory {
        let regrasps = match run.exported.as_ref().and_then(|(_, _, c)| c.as_ref()) {
            Some(c) => super::refine::transitions_text(c),
            None => "regrasps as teleports".to_string(),
        };
        outln!("trajectory: {p} ({} of {} s; {regrasps})", plural(*n, "step"), num(task.dynamics.h));
    }
    if let Some(p) = &run.log {
        outln!("log: {}", p.display());
        super::common::hint(&format!(
            "open the log in Foxglove with the layout {}",
            super::common::layout_path(contactplan::viz::layout_file(m)).display()
        ));
    }
}

/// A run's path as a trajectory (refined with `--refine`), the refinement's report, and the
/// transition motions inserted (none with `--teleports`).
type Exported = (Trajectory, Option<RefineReport>, Option<TransitionCounts>);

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

/// Runs seeds `a.seed..a.seed + n` (until Ctrl-C) and prints a per-seed table and a summary.
fn seeds_summary(
    a: &PlanArgs,
    n: u64,
    mut run_one: impl FnMut(u64) -> Result<Run>,
    interrupt: &AtomicBool,
) -> Result<()> {
    let mut runs = Vec::new();
    let mut interrupted = false;
    for seed in a.seed..a.seed + n {
        let run = run_one(seed)?;
        let r = &run.result;
        if !a.json {
            outln!(
                "seed {seed:4}: {:<15} {:6} {:<5} {:7} {:<10} {:5} {:<8} {:>8} s  distance {}",
                r.status.as_str(),
                r.nodes.len(),
                plural_noun(r.nodes.len(), "node"),
                r.iterations,
                plural_noun(r.iterations, "iteration"),
                r.regrasps,
                plural_noun(r.regrasps, "regrasp"),
                fixed(r.time_s, 3),
                num(r.final_distance)
            );
        }
        interrupted =
            r.status == contactplan::planner::PlanStatus::Interrupted || interrupt.load(Ordering::SeqCst);
        runs.push((seed, run.result, run.log));
        if interrupted {
            break;
        }
    }
    let summary = SeedsSummary::of(&runs, n, interrupted);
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
        print_json(json!({ "runs": rows, "summary": summary.json() }));
    } else {
        outln!("{}", summary.text());
    }
    let statuses: Vec<_> = runs.iter().map(|(_, r, _)| r.status).collect();
    not_reached(&statuses)
}

/// The summary of `plan --seeds`.
#[derive(Debug, PartialEq)]
struct SeedsSummary {
    /// Seeds asked for (`--seeds`).
    asked: u64,
    /// Runs done (fewer than asked after Ctrl-C).
    runs: usize,
    /// Whether Ctrl-C (or SIGTERM) stopped the runs.
    interrupted: bool,
    /// Runs that reached the goal.
    reached: usize,
    /// Median nodes over every run, a run that did not reach counting as infinitely many: `None`
    /// when half of the runs or more did not reach.
    median_nodes: Option<f64>,
    /// Median nodes over the runs that reached (`None` without any).
    median_nodes_reached: Option<f64>,
    /// Median time to the goal over the runs that reached (s).
    median_time_reached: Option<f64>,
    /// Planning time per 1000 iterations over every run (s; NaN without iterations).
    per_1000: f64,
}

impl SeedsSummary {
    fn of(runs: &[(u64, PlanResult, Option<PathBuf>)], asked: u64, interrupted: bool) -> Self {
        use contactplan::planner::PlanStatus;
        let reached: Vec<&PlanResult> =
            runs.iter().map(|(_, r, _)| r).filter(|r| r.status == PlanStatus::Reached).collect();
        let all_nodes: Vec<f64> = runs
            .iter()
            .map(
                |(_, r, _)| {
                    if r.status == PlanStatus::Reached { r.nodes.len() as f64 } else { f64::INFINITY }
                },
            )
            .collect();
        let (its, secs) =
            runs.iter().fold((0usize, 0.0), |(i, t), (_, r, _)| (i + r.iterations, t + r.time_s));
        SeedsSummary {
            asked,
            runs: runs.len(),
            interrupted,
            reached: reached.len(),
            median_nodes: median(all_nodes).filter(|v| v.is_finite()),
            median_nodes_reached: median(reached.iter().map(|r| r.nodes.len() as f64).collect()),
            median_time_reached: median(reached.iter().map(|r| r.time_s).collect()),
            per_1000: if its > 0 { secs / its as f64 * 1000.0 } else { f64::NAN },
        }
    }

    fn json(&self) -> Value {
        let num = |v: Option<f64>| v.map_or(Value::Null, |x| json!(x));
        json!({
            "seeds": self.runs, "seeds_asked": self.asked, "interrupted": self.interrupted,
            "reached": self.reached, "median_nodes": num(self.median_nodes),
            "median_nodes_reached": num(self.median_nodes_reached),
            "median_time_s_reached": num(self.median_time_reached),
            "time_per_1000_iterations_s": finite_or_null(self.per_1000),
        })
    }

    /// One line: `reached 3/20; median nodes 668 (...)`; `-` where a median has no value, the
    /// line says why.
    fn text(&self) -> String {
        let dash = |v: Option<f64>, unit: &str| v.map_or("-".into(), |x| format!("{}{unit}", num(x)));
        let mut line = String::new();
        if self.interrupted {
            line.push_str(&format!(
                "interrupted after {} of {}; ",
                self.runs,
                plural(self.asked as usize, "run")
            ));
        }
        line.push_str(&format!("reached {}/{}; ", self.reached, self.runs));
        if self.reached == self.runs {
            line.push_str(&format!(
                "median nodes {}; median time to goal {}",
                dash(self.median_nodes, ""),
                dash(self.median_time_reached, " s")
            ));
        } else if self.reached == 0 {
            line.push_str("median nodes and time to goal - (no run reached)");
        } else {
            line.push_str(&format!(
                "median nodes {} (a run that did not reach counts as unlimited; - when half or more did not), \
                 {} over the {} that reached; median time to goal {} (the reached runs)",
                dash(self.median_nodes, ""),
                dash(self.median_nodes_reached, ""),
                plural(self.reached, "run"),
                dash(self.median_time_reached, " s")
            ));
        }
        let per_1000 = if self.per_1000.is_finite() { num(self.per_1000) } else { "-".into() };
        line.push_str(&format!("; {per_1000} s per 1000 iterations"));
        line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(runs: usize, reached: usize, interrupted: bool) -> SeedsSummary {
        SeedsSummary {
            asked: 20,
            runs,
            interrupted,
            reached,
            median_nodes: (2 * reached > runs).then_some(668.0),
            median_nodes_reached: (reached > 0).then_some(668.0),
            median_time_reached: (reached > 0).then_some(1.5),
            per_1000: 0.25,
        }
    }

    #[test]
    fn the_seeds_summary_explains_its_medians() {
        let t = summary(20, 20, false).text();
        assert_eq!(
            t,
            "reached 20/20; median nodes 668; median time to goal 1.5 s; 0.25 s per 1000 iterations"
        );
        let t = summary(20, 3, false).text();
        assert!(
            t.starts_with("reached 3/20; median nodes - (a run that did not reach counts as unlimited"),
            "{t}"
        );
        assert!(t.contains("668 over the 3 runs that reached"), "{t}");
        let t = summary(20, 1, false).text();
        assert!(t.contains("over the 1 run that reached"), "{t}");
        let t = summary(2, 0, true).text();
        assert!(t.starts_with("interrupted after 2 of 20 runs; reached 0/2; "), "{t}");
        assert!(t.contains("median nodes and time to goal - (no run reached)"), "{t}");
        let j = summary(2, 0, true).json();
        assert_eq!(
            (j["interrupted"].as_bool(), j["seeds"].as_u64(), j["seeds_asked"].as_u64()),
            (Some(true), Some(2), Some(20))
        );
    }
}
