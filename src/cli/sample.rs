//! `contactplan sample`: the goal-conditioned contact sampler.

use super::common::{
    Interrupt, LiveArgs, finite_or_null, flag_error, load_task, named, object_pose, print_json, progress_bar,
    with_threads,
};
use super::format::{fixed, num, plural, vector};
use anyhow::Result;
use contactplan::sampler::{
    self, Aggregation, Command, Method, Optimizer, SamplerProblem, SamplerSettings, Schedule,
};
use contactplan::task::Task;
use contactplan::trajopt::{NBest, OneStep, evaluate_all, n_best};
use contactplan::viz::sampler_log::SamplerLog;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `contactplan sample` (every sampler parameter defaults to the task's `[sampler]`).
#[derive(clap::Args, Debug)]
pub struct SampleArgs {
    /// Task file (or `planar_pushing` / `planar_hand`) [default: planar_pushing].
    #[arg(long)]
    pub task: Option<PathBuf>,
    /// Object pose x, comma-separated [default: the object part of the task file's [query] start].
    #[arg(long, allow_hyphen_values = true)]
    pub x: Option<String>,
    /// The goal: --goal, --goal-rpy or --goal-points.
    #[command(flatten)]
    pub goal: super::common::GoalArgs,
    /// Gradient estimator [default: the task file's [sampler] method].
    #[arg(long, value_parser = named::<Method>(Method::NAMES))]
    pub method: Option<Method>,
    /// Number of initial samples M, >= 1 [default: the task file's [sampler] samples].
    #[arg(long)]
    pub samples: Option<usize>,
    /// Descent iterations [default: the task file's [sampler] iterations].
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Number N of results (and of the n-best metric), >= 1 [default: the task file's [sampler]
    /// best].
    #[arg(long)]
    pub best: Option<usize>,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Position perturbation standard deviation, randomized (m or rad) [default: the task file's
    /// [sampler] sigma_q].
    #[arg(long)]
    pub sigma_q: Option<f64>,
    /// Command perturbation standard deviation, randomized (m or rad) [default: the task file's
    /// [sampler] sigma_u].
    #[arg(long)]
    pub sigma_u: Option<f64>,
    /// Perturbation pairs per estimate, randomized [default: the task file's [sampler] pairs].
    #[arg(long)]
    pub pairs: Option<usize>,
    /// Sub-steps per rollout, randomized [default: the task file's [sampler] increments].
    #[arg(long)]
    pub increments: Option<usize>,
    /// Aggregation of the rolled-out costs, randomized [default: the task file's [sampler]
    /// aggregation].
    #[arg(long, value_parser = named::<Aggregation>(Aggregation::NAMES))]
    pub aggregation: Option<Aggregation>,
    /// Barrier weight, analytic [default: the task file's [sampler] kappa].
    #[arg(long, allow_hyphen_values = true)]
    pub kappa: Option<f64>,
    /// Command of the analytic cost: `nominal` (u = q) or `capped` (u = q + u_r*) [default: the
    /// task file's [sampler] command].
    #[arg(long, value_parser = named::<Command>(Command::NAMES))]
    pub command: Option<Command>,
    /// Step size (gd) or learning rate (adam) [default: the task file's [sampler] step_size].
    #[arg(long, allow_hyphen_values = true)]
    pub step_size: Option<f64>,
    /// Update rule [default: the task file's [sampler] optimizer].
    #[arg(long, value_parser = named::<Optimizer>(Optimizer::NAMES))]
    pub optimizer: Option<Optimizer>,
    /// Smoothing schedule [default: the task file's [sampler] schedule].
    #[arg(long, value_parser = named::<Schedule>(Schedule::NAMES))]
    pub schedule: Option<Schedule>,
    /// Final kappa of the geometric schedule, analytic [default: the task file's [sampler]
    /// kappa_final].
    #[arg(long)]
    pub kappa_final: Option<f64>,
    /// Final sigma factor of the geometric schedule, randomized [default: the task file's [sampler]
    /// sigma_final_scale].
    #[arg(long)]
    pub sigma_final_scale: Option<f64>,
    /// Worker threads, >= 1 [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the descent trajectories to this MCAP log; its folder must exist [default: no log].
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Write no log (the default without --log: sample logs only when asked; as `plan --no-log`).
    #[arg(long, conflicts_with = "log")]
    pub no_log: bool,
    #[command(flatten)]
    pub live: LiveArgs,
    /// Draw the descent (trajectories, cost histogram, cost per iteration) to this PNG; its folder
    /// must exist [default: no picture].
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// No progress bar and no hints: only results and errors.
    #[arg(long, short)]
    pub quiet: bool,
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

fn metric_json(m: &NBest) -> serde_json::Value {
    json!({ "smoothed": finite_or_null(m.smoothed), "exact": finite_or_null(m.exact), "n": m.indices.len() })
}

/// How far from the object a sample is, in words: `in contact` or `no contact (0.53 m away)`.
pub(super) fn contact_text(in_contact: bool, phi: f64) -> String {
    if in_contact {
        "in contact".into()
    } else if phi.is_finite() {
        format!("no contact ({} m away)", num(phi))
    } else {
        "no contact".into()
    }
}

pub fn run(a: SampleArgs) -> Result<()> {
    // Outputs and live flags first: a bad path fails before any work.
    super::common::set_quiet(a.quiet);
    super::output::check_optional("--log", a.log.as_deref())?;
    super::output::check_optional("--plot", a.plot.as_deref())?;
    a.live.check()?;
    super::common::check_threads(a.threads)?;
    let mut task = load_task(a.task.as_deref())?;
    let x = object_pose(&task, "--x", a.x.as_deref(), &task.query.start[..task.model.n_u_obj])?;
    let goal_pose = a.goal.apply(&mut task)?;
    let m = &task.model;
    let settings = settings_from(&task, &a)?;
    let goal = task.goal_cost(&goal_pose);
    let q = Query { task: &task, x, goal_pose, goal, settings };
    // The sinks (file and/or live view); the descent is logged after the run.
    let interrupt = Interrupt::install();
    let mut rec = a.live.recorder(a.log.as_deref())?;
    let log = match rec.as_mut() {
        Some(r) => {
            super::sample_output::metadata(r, &task, &q.x, &q.goal_pose, &q.settings, a.seed)?;
            let log = SamplerLog::new(r);
            a.live.start(r, &interrupt)?;
            Some(log)
        }
        None => None,
    };
    let (run, time_s) = descend(&a, &q, rec.is_some() || a.plot.is_some())?;
    let s = evaluate(&a, &q, run, time_s)?;
    if let Some(path) = &a.plot {
        super::sample_output::plot(path, &task, &q.x, &q.goal_pose, &q.settings, &s.run, &s.best_idx)?;
    }
    let log_path = match (rec.as_mut(), &log) {
        (Some(r), Some(log)) => {
            log.log(m, &q.x, &q.goal_pose, &s.run);
            let written = r.finish_file()?;
            a.live.linger(r, &interrupt)?;
            written
        }
        _ => None,
    };
    if a.json {
        print_sample_json(&a, &q, &s, log_path)
    } else {
        print_sample_text(&q, &s, log_path)
    }
    Ok(())
}

/// What is sampled: the task, the object pose, the goal, the settings (flags over the task's).
struct Query<'a> {
    task: &'a Task,
    x: Vec<f64>,
    goal_pose: Vec<f64>,
    goal: contactplan::goal::GoalCost,
    settings: SamplerSettings,
}

/// The sampler's run with its n-best metric.
struct Sampled {
    run: sampler::SamplerRun,
    /// Wall time of the sampler and of the metric (s).
    time_s: f64,
    metric_time_s: f64,
    /// The final samples as full states, and their one-step evaluations.
    finals: Vec<Vec<f64>>,
    fe: Vec<OneStep>,
    /// The n-best metric of the final and of the initial samples.
    fm: NBest,
    im: NBest,
    /// The written "best": the configurations that define the reported metric.
    best_idx: Vec<usize>,
    /// Failed one-step evaluations (final and initial samples).
    metric_failures: usize,
    /// Samples in contact, and of them among the best.
    in_contact: usize,
    best_in_contact: usize,
}

/// Runs the sampler (with the progress bar; `record`: keep every iterate for the log and the
/// plot); its run and wall time (s).
fn descend(a: &SampleArgs, q: &Query, record: bool) -> Result<(sampler::SamplerRun, f64)> {
    let task = q.task;
    let problem = SamplerProblem {
        model: &task.model,
        dynamics: &task.dynamics,
        x: &q.x,
        goal: &q.goal,
        settings: &q.settings,
        trajopt: &task.trajopt,
    };
    let pb = progress_bar(q.settings.samples as u64, "sampling");
    // The readiness signal the interruption tests wait for: the handler is installed, so Ctrl-C
    // and SIGTERM no longer kill the process before its log is finished.
    pb.suspend(|| {
        super::common::hint(
            "sampling: started (Ctrl-C waits for the samples, then writes the results and the log)",
        )
    });
    let t0 = Instant::now();
    let result = with_threads(a.threads, || sampler::run(&problem, a.seed, record, Some(&|| pb.inc(1))))?;
    pb.finish_and_clear();
    let run = result?;
    Ok((run, t0.elapsed().as_secs_f64()))
}

/// The n-best metric on the final and the initial samples: the same evaluation and selection as
/// `contactplan metric` (trajopt::evaluate_all, trajopt::n_best), so that `metric` on the
/// configurations written reproduces these numbers exactly.
fn evaluate(a: &SampleArgs, q: &Query, run: sampler::SamplerRun, time_s: f64) -> Result<Sampled> {
    let (task, m, goal) = (q.task, &q.task.model, &q.goal);
    let t1 = Instant::now();
    let full = |qa: &[f64]| -> Vec<f64> { q.x.iter().chain(qa).copied().collect() };
    let finals: Vec<Vec<f64>> = run.samples.iter().map(|s| full(&s.final_q)).collect();
    let initials: Vec<Vec<f64>> = run.samples.iter().map(|s| full(&s.initial)).collect();
    let (fe, ie): (Vec<OneStep>, Vec<OneStep>) = with_threads(a.threads, || {
        (
            evaluate_all(m, &task.dynamics, goal, &task.trajopt, &finals),
            evaluate_all(m, &task.dynamics, goal, &task.trajopt, &initials),
        )
    })?;
    let metric_time_s = t1.elapsed().as_secs_f64();
    let (fm, im) = (n_best(&fe, q.settings.best), n_best(&ie, q.settings.best));
    let best_idx = fm.indices.clone();
    let metric_failures = fe.iter().chain(&ie).filter(|e| !e.status.is_ok()).count();
    let in_contact = run.samples.iter().filter(|s| s.in_contact).count();
    let best_in_contact = best_idx.iter().filter(|&&i| run.samples[i].in_contact).count();
    Ok(Sampled {
        run,
        time_s,
        metric_time_s,
        finals,
        fe,
        fm,
        im,
        best_idx,
        metric_failures,
        in_contact,
        best_in_contact,
    })
}

/// The run as one JSON object.
fn print_sample_json(a: &SampleArgs, q: &Query, s: &Sampled, log_path: Option<PathBuf>) {
    let (run, settings) = (&s.run, &q.settings);
    let best: Vec<_> = s
        .best_idx
        .iter()
        .map(|&i| {
            let t = &run.samples[i];
            json!({
                "q": s.finals[i],
                "sample": i,
                "cost": finite_or_null(t.cost),
                "u_r": s.fe[i].u_r,
                "metric_cost": finite_or_null(s.fe[i].cost_smoothed),
                "metric_cost_exact": finite_or_null(s.fe[i].cost_exact),
                "in_contact": t.in_contact,
                "signed_distance": finite_or_null(t.signed_distance),
            })
        })
        .collect();
    print_json(json!({
        "best": best,
        "metric": metric_json(&s.fm),
        "initial_metric": metric_json(&s.im),
        "metric_definition": METRIC_DEFINITION,
        "x": q.x,
        "goal": q.goal_pose,
        "goal_points": super::common::goal_points_json(q.task),
        "contact": {
            "distance": settings.contact_distance,
            "in_contact": s.in_contact,
            "samples": run.samples.len(),
            "fraction": finite_or_null(run.contact_fraction()),
            "best_in_contact": s.best_in_contact,
        },
        "time_s": s.time_s,
        "sampler_time_s": run.time_s,
        "metric_time_s": s.metric_time_s,
        "method": settings.method.as_str(),
        "samples": settings.samples,
        "iterations": settings.iterations,
        "seed": a.seed,
        "failures": { "dynamics": run.failures(), "metric": s.metric_failures },
        "no_admissible_start": run.no_admissible_start,
        "log": log_path.map(|p| p.display().to_string()),
    }));
}

/// The run as text: the query, the sampler, the best configurations, the metric, the contacts.
fn print_sample_text(q: &Query, s: &Sampled, log_path: Option<PathBuf>) {
    let (m, run, settings) = (&q.task.model, &s.run, &q.settings);
    let names = m.coordinate_names();
    outln!(
        "task {} ({}), x = {}, goal = {}",
        m.name,
        q.task.origin,
        vector(&q.x),
        super::common::goal_text(q.task, &q.goal_pose)
    );
    outln!(
        "{} sampler: {} x {} in {} s ({}, {} without an admissible start)",
        settings.method,
        plural(settings.samples, "sample"),
        plural(settings.iterations, "iteration"),
        fixed(run.time_s, 3),
        plural(run.failures(), "failed dynamics evaluation"),
        plural(run.no_admissible_start, "sample")
    );
    outln!(
        "best {} by metric cost (the configurations that define the n-best metric below; cost = the sampler's estimate, metric = smoothed cost after the capped command u_r*, exact = the same command on the exact dynamics):",
        s.best_idx.len()
    );
    for &i in &s.best_idx {
        let t = &run.samples[i];
        let qs: Vec<String> = names
            .iter()
            .zip(&s.finals[i])
            .skip(m.n_u_obj)
            .map(|(n, v)| format!("{n}={}", fixed(*v, 4)))
            .collect();
        outln!(
            "  {}  cost {}  metric {} (exact {})  u_r {}  {}",
            qs.join(" "),
            fixed(t.cost, 6),
            fixed(s.fe[i].cost_smoothed, 6),
            fixed(s.fe[i].cost_exact, 6),
            vector(&s.fe[i].u_r),
            contact_text(t.in_contact, t.signed_distance)
        );
    }
    let (fm, im) = (&s.fm, &s.im);
    let n_note = if fm.indices.len() < settings.best {
        format!(
            " of the {} asked for: only {} were evaluated",
            settings.best,
            plural(fm.indices.len(), "sample")
        )
    } else {
        String::new()
    };
    outln!(
        "n-best metric (N = {}{n_note}): initial {} -> final {} (smoothed, the report's definition); exact dynamics on the same configurations {} -> {}",
        fm.indices.len(),
        fixed(im.smoothed, 6),
        fixed(fm.smoothed, 6),
        fixed(im.exact, 6),
        fixed(fm.exact, 6)
    );
    outln!(
        "in contact (robot within {} m of the object): {} of {} ({}), {} of the {} best",
        num(settings.contact_distance),
        s.in_contact,
        plural(run.samples.len(), "sample"),
        if run.samples.is_empty() {
            "-".to_string()
        } else {
            format!("{}%", num(100.0 * run.contact_fraction()))
        },
        s.best_in_contact,
        s.best_idx.len()
    );
    if let Some(p) = log_path {
        outln!("log: {}", p.display());
    }
}

/// How the reported n-best metric is defined (written into the JSON output).
pub(super) const METRIC_DEFINITION: &str = "n-best metric: the N configurations with the lowest smoothed cost after the capped one-step command u_r*; smoothed = their mean smoothed cost (the report's definition), exact = the same configurations' mean cost after the same command on the exact dynamics";
