//! `contactplan sample`: the goal-conditioned contact sampler.

use super::common::{
    Interrupt, LiveArgs, flag_error, load_task, named, object_pose, print_json, progress_bar, with_threads,
};
use anyhow::Result;
use contactplan::sampler::{
    self, Aggregation, Command, Method, Optimizer, SamplerProblem, SamplerSettings, Schedule,
};
use contactplan::task::Task;
use contactplan::trajopt::{OneStep, evaluate_all, metric};
use contactplan::viz::sampler_log::SamplerLog;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `contactplan sample` (every sampler parameter defaults to the task's `[sampler]`).
#[derive(clap::Args, Debug)]
pub struct SampleArgs {
    /// Task file (or `planar_pushing` / `planar_hand`); default: planar pushing.
    #[arg(long)]
    pub task: Option<PathBuf>,
    /// Object pose x (default: the task's start).
    #[arg(long, allow_hyphen_values = true)]
    pub x: Option<String>,
    /// Goal object pose (default: the task's goal).
    #[arg(long, allow_hyphen_values = true)]
    pub goal: Option<String>,
    /// Gradient estimator.
    #[arg(long, value_parser = named::<Method>(Method::NAMES))]
    pub method: Option<Method>,
    /// Number of initial samples M.
    #[arg(long)]
    pub samples: Option<usize>,
    /// Descent iterations.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Number N of results (and of the n-best metric).
    #[arg(long)]
    pub best: Option<usize>,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Position perturbation standard deviation (randomized).
    #[arg(long)]
    pub sigma_q: Option<f64>,
    /// Command perturbation standard deviation (randomized).
    #[arg(long)]
    pub sigma_u: Option<f64>,
    /// Perturbation pairs per estimate (randomized).
    #[arg(long)]
    pub pairs: Option<usize>,
    /// Sub-steps per rollout (randomized).
    #[arg(long)]
    pub increments: Option<usize>,
    /// Aggregation of the rolled-out costs (randomized).
    #[arg(long, value_parser = named::<Aggregation>(Aggregation::NAMES))]
    pub aggregation: Option<Aggregation>,
    /// Barrier weight (analytic).
    #[arg(long, allow_hyphen_values = true)]
    pub kappa: Option<f64>,
    /// Command of the analytic cost: `nominal` (u = q) or `capped` (u = q + u_r*).
    #[arg(long, value_parser = named::<Command>(Command::NAMES))]
    pub command: Option<Command>,
    /// Step size (gd) or learning rate (adam).
    #[arg(long, allow_hyphen_values = true)]
    pub step_size: Option<f64>,
    /// Update rule.
    #[arg(long, value_parser = named::<Optimizer>(Optimizer::NAMES))]
    pub optimizer: Option<Optimizer>,
    /// Smoothing schedule.
    #[arg(long, value_parser = named::<Schedule>(Schedule::NAMES))]
    pub schedule: Option<Schedule>,
    /// Final kappa of the geometric schedule (analytic).
    #[arg(long)]
    pub kappa_final: Option<f64>,
    /// Final sigma factor of the geometric schedule (randomized).
    #[arg(long)]
    pub sigma_final_scale: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the descent trajectories to this MCAP log.
    #[arg(long)]
    pub log: Option<PathBuf>,
    #[command(flatten)]
    pub live: LiveArgs,
    /// Draw the descent (trajectories, cost histogram, cost per iteration) to this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// The sampler settings: the task's, overridden by the flags.
pub fn settings_from(task: &Task, a: &SampleArgs) -> Result<SamplerSettings> {
    let mut s = task.sampler.clone();
    macro_rules! set {
        ($($f:ident),*) => { $( if let Some(v) = a.$f { s.$f = v; } )* };
    }
    set!(
        method,
        samples,
        iterations,
        best,
        sigma_q,
        sigma_u,
        pairs,
        increments,
        aggregation,
        kappa,
        command,
        step_size,
        optimizer,
        schedule,
        kappa_final,
        sigma_final_scale
    );
    s.validate(task.model.n_a).map_err(|e| flag_error(e, "sampler"))?;
    Ok(s)
}

fn metric_json(m: (f64, f64)) -> serde_json::Value {
    json!({ "smoothed": finite_or_null(m.0), "exact": finite_or_null(m.1) })
}

fn finite_or_null(v: f64) -> serde_json::Value {
    if v.is_finite() { json!(v) } else { serde_json::Value::Null }
}

pub fn run(a: SampleArgs) -> Result<()> {
    let task = load_task(a.task.as_deref())?;
    let m = &task.model;
    let x = object_pose(&task, "--x", a.x.as_deref(), &task.query.start[..m.n_u_obj])?;
    let goal_pose = object_pose(&task, "--goal", a.goal.as_deref(), &task.query.goal)?;
    let settings = settings_from(&task, &a)?;
    let goal = task.goal_cost(&goal_pose);
    let problem = SamplerProblem {
        model: m,
        dynamics: &task.dynamics,
        x: &x,
        goal: &goal,
        settings: &settings,
        trajopt: &task.trajopt,
    };
    // The sinks (file and/or live view); the descent is logged after the run.
    let interrupt = Interrupt::install();
    let mut rec = a.live.recorder(a.log.as_deref())?;
    let log = match rec.as_mut() {
        Some(r) => {
            super::sample_output::metadata(r, &task, &x, &goal_pose, &settings, a.seed)?;
            let log = SamplerLog::new(r);
            a.live.start(r, &interrupt)?;
            Some(log)
        }
        None => None,
    };
    let record = rec.is_some() || a.plot.is_some();
    let pb = progress_bar(settings.samples as u64, "sampling");
    let t0 = Instant::now();
    let result = with_threads(a.threads, || sampler::run(&problem, a.seed, record, Some(&|| pb.inc(1))))?;
    pb.finish_and_clear();
    let run = result?;
    let time_s = t0.elapsed().as_secs_f64();
    // The n-best metric on the final and the initial samples.
    let t1 = Instant::now();
    let full = |qa: &[f64]| -> Vec<f64> { x.iter().chain(qa).copied().collect() };
    let finals: Vec<Vec<f64>> = run.samples.iter().map(|s| full(&s.final_q)).collect();
    let initials: Vec<Vec<f64>> = run.samples.iter().map(|s| full(&s.initial)).collect();
    let (fe, ie): (Vec<OneStep>, Vec<OneStep>) = with_threads(a.threads, || {
        (
            evaluate_all(m, &task.dynamics, &goal, &task.trajopt, &finals),
            evaluate_all(m, &task.dynamics, &goal, &task.trajopt, &initials),
        )
    })?;
    let metric_time_s = t1.elapsed().as_secs_f64();
    let best_idx = run.best(settings.best).to_vec();
    let metric_failures = fe.iter().chain(&ie).filter(|e| !e.status.is_ok()).count();
    if let Some(path) = &a.plot {
        super::sample_output::plot(path, &task, &x, &goal_pose, &settings, &run, &best_idx)?;
    }
    let log_path = match (rec.as_mut(), &log) {
        (Some(r), Some(log)) => {
            log.log(m, &x, &goal_pose, &run);
            let written = r.finish_file()?;
            a.live.linger(r, &interrupt)?;
            written
        }
        _ => None,
    };
    if a.json {
        let best: Vec<_> = best_idx
            .iter()
            .map(|&i| {
                json!({
                    "q": finals[i],
                    "cost": finite_or_null(run.samples[i].cost),
                    "u_r": fe[i].u_r,
                    "metric_cost": finite_or_null(fe[i].cost_smoothed),
                    "metric_cost_exact": finite_or_null(fe[i].cost_exact),
                })
            })
            .collect();
        print_json(&json!({
            "best": best,
            "metric": metric_json(metric(&fe, settings.best)),
            "initial_metric": metric_json(metric(&ie, settings.best)),
            "time_s": time_s,
            "sampler_time_s": run.time_s,
            "metric_time_s": metric_time_s,
            "method": settings.method.as_str(),
            "samples": settings.samples,
            "iterations": settings.iterations,
            "seed": a.seed,
            "failures": { "dynamics": run.failures(), "metric": metric_failures },
            "no_admissible_start": run.no_admissible_start,
            "log": log_path.map(|p| p.display().to_string()),
        }));
    } else {
        let names = m.coordinate_names();
        println!("task {} ({}), x = {x:?}, goal = {goal_pose:?}", m.name, task.origin);
        println!(
            "{} sampler: {} samples x {} iterations in {:.3} s ({} failed dynamics evaluations, {} samples without an admissible start)",
            settings.method,
            settings.samples,
            settings.iterations,
            run.time_s,
            run.failures(),
            run.no_admissible_start
        );
        println!(
            "best {}: (cost = the estimator's; metric = cost after the capped command u_r*)",
            best_idx.len()
        );
        for &i in &best_idx {
            let q = &finals[i];
            let qs: Vec<String> =
                names.iter().zip(q).skip(m.n_u_obj).map(|(n, v)| format!("{n}={v:.4}")).collect();
            println!(
                "  {}  cost {:.6}  metric {:.6} (exact {:.6})  u_r {:?}",
                qs.join(" "),
                run.samples[i].cost,
                fe[i].cost_smoothed,
                fe[i].cost_exact,
                fe[i].u_r.iter().map(|v| (v * 1e4).round() / 1e4).collect::<Vec<_>>()
            );
        }
        let (fm, im) = (metric(&fe, settings.best), metric(&ie, settings.best));
        println!(
            "n-best metric (N = {}): initial {:.6} -> final {:.6} (exact {:.6} -> {:.6})",
            settings.best, im.0, fm.0, im.1, fm.1
        );
        if let Some(p) = log_path {
            println!("log: {}", p.display());
        }
    }
    Ok(())
}
