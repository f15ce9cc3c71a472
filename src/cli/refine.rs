//! `contactplan refine`: trajectory optimization of a planned trajectory (`plan --trajectory`),
//! segment by segment, and its report; `plan --refine` runs the same after planning.

use super::common::print_json;
use super::format::num;
use anyhow::{Result, anyhow, bail};
use contactplan::dynamics::Simulator;
use contactplan::task::Task;
use contactplan::text::{plural, plural_of};
use contactplan::trajectory::refine::{RefineReport, RefineStatus, refine_interruptible};
use contactplan::trajectory::{Trajectory, TrajectoryStep, TransitionCounts, TransitionSettings};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// Arguments of `contactplan refine`.
#[derive(clap::Args, Debug)]
pub struct RefineArgs {
    /// The trajectory to refine: a file written by `plan --trajectory` (JSON or CSV).
    trajectory: PathBuf,
    /// Task file, or `planar_pushing` / `planar_hand` [default: the built-in task the trajectory names].
    #[arg(long)]
    task: Option<PathBuf>,
    /// The goal: --goal, --goal-rpy or --goal-points.
    #[command(flatten)]
    goal: super::common::GoalArgs,
    /// Write the refined trajectory, JSON (`.json`) or CSV (other extensions); its folder must
    /// exist (`--out` is the same flag) [default: none].
    #[arg(long = "trajectory", visible_alias = "out", value_name = "FILE")]
    out: Option<PathBuf>,
    /// Draw the trajectory before (faint) and after (solid) refinement as a PNG: the distance to
    /// the goal and every command coordinate against time, the curves broken at each regrasp (a
    /// teleport) and the regrasps and transition motions shaded; its folder must exist
    /// [default: none].
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write an MCAP log that replays the planned and then the refined trajectory on `/scene`
    /// (their object-space lines on `/tree`); its folder must exist [default: no log].
    #[arg(long)]
    log: Option<PathBuf>,
    /// Write no log. `refine` writes a log only with `--log`, so this only makes the default
    /// explicit (every command that can log takes `--log` and `--no-log`).
    #[arg(long, conflicts_with = "log")]
    no_log: bool,
    /// Write `--trajectory` with its regrasps as teleports (the robot placed at the new grasp, no
    /// command), as before transition motions were inserted [default: every regrasp becomes a
    /// transition motion: lift off, collision-free move, close].
    #[arg(long)]
    teleports: bool,
    /// Print one JSON object (the report).
    #[arg(long)]
    json: bool,
    /// No hints: only results and errors.
    #[arg(long, short)]
    quiet: bool,
}

/// Refines `traj` on `task` towards `goal`, stopped at its next safe point once `interrupt` is
/// set (Ctrl-C, SIGTERM: the report's status is then `interrupted` and the trajectory is the best
/// one completed, which replays); the refined (or original) trajectory and the report.
pub fn refine_trajectory_until(
    task: &Task,
    traj: &Trajectory,
    goal: &[f64],
    interrupt: &AtomicBool,
) -> (Trajectory, RefineReport) {
    let goal_cost = task.goal_cost(goal);
    let problem = task.refine_problem(&goal_cost);
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    refine_interruptible(&mut sim, traj, &problem, &task.refine, interrupt)
}

/// `traj` made executable: every regrasp replaced by a transition motion with the settings of
/// `task`'s stall regrasps, its intermediate configurations drawn from `seed`
/// ([`Trajectory::with_transitions`]); the trajectory and the counts.
pub fn with_transitions(task: &Task, traj: &Trajectory, seed: u64) -> Result<(Trajectory, TransitionCounts)> {
    use rand::SeedableRng;
    let mut sim = Simulator::new(&task.model, task.dynamics.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    traj.with_transitions(&mut sim, &TransitionSettings::of_task(task), &mut rng)
        .map_err(|e| anyhow!("the trajectory's transition motions: {e}"))
}

/// Why a trajectory of incremental rollouts is not refined.
pub fn increments_unsupported(n: usize) -> String {
    format!(
        "increments = {n} (planner.increments): its steps are incremental rollouts, and the refinement optimizes one exact step per command; plan with increments = 1 to refine"
    )
}

/// The transition counts as text: `2 transition motions (31 steps)`, and the regrasps kept as
/// teleports when there are any.
pub fn transitions_text(c: &TransitionCounts) -> String {
    let mut t = format!("{} ({})", plural(c.inserted, "transition motion"), plural(c.steps, "step"));
    if c.teleports > 0 {
        t += &format!(", {} without a transition kept as teleports", plural(c.teleports, "regrasp"));
    }
    t
}

/// `refine` was interrupted (Ctrl-C or SIGTERM): not an error, exit code 3 (see `cli::exit`);
/// its results were written.
#[derive(Debug)]
pub struct Interrupted {
    /// Passes completed and kept (0: the original was written).
    pub passes: usize,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "refine: interrupted, {}; exit code 3", kept_after_interrupt(self.passes))
    }
}

impl std::error::Error for Interrupted {}

/// What an interrupted refinement returned: the last completed pass, or the original.
fn kept_after_interrupt(passes: usize) -> String {
    if passes == 0 {
        "kept the original (no pass had completed)".to_string()
    } else {
        format!("kept the last completed pass ({} kept)", plural_of(passes, "pass", "passes"))
    }
}

/// Prints the report as text.
pub fn print_report(r: &RefineReport) {
    outln!(
        "segment  replaces  steps before -> after  distance before -> after  smoothness before -> after  refined  time (s)"
    );
    for s in &r.segments {
        let replaces = match s.original_segments {
            Some([a, b]) if a == b => format!("{a}"),
            Some([a, b]) => format!("{a}-{b}"),
            None => format!("stall ({})", plural(s.transition_steps, "transition step")),
        };
        outln!(
            "{:>7}  {:>8}  {:>5} -> {:<5}  {:>12} -> {:<12}  {:>12} -> {:<12}  {:<7}  {}",
            s.segment,
            replaces,
            s.steps_before,
            s.steps_after,
            num(s.distance_before),
            num(s.distance_after),
            num(s.smoothness_before),
            num(s.smoothness_after),
            if s.refined { "yes" } else { "no" },
            num(s.time_s)
        );
    }
    let verdict = match r.status {
        RefineStatus::Refined => "refined",
        RefineStatus::WorseFinalDistance => "kept the original (the refined final distance was worse)",
        RefineStatus::RegraspPenetrates => "kept the original (a regrasp state penetrated after refinement)",
        RefineStatus::Unchanged => "kept the original (no segment improved)",
        RefineStatus::Interrupted => &format!("interrupted: {}", kept_after_interrupt(r.passes)),
    };
    outln!(
        "{verdict}: {} -> {} command steps, final distance {} -> {}, smoothness {} -> {}, {} in {} s",
        r.steps_before,
        r.steps_after,
        num(r.final_distance_before),
        num(r.final_distance_after),
        num(r.smoothness_before),
        num(r.smoothness_after),
        plural_of(r.passes, "pass", "passes"),
        num(r.time_s)
    );
}

/// Runs `contactplan refine`.
pub fn run(a: RefineArgs) -> Result<()> {
    super::common::set_quiet(a.quiet);
    super::output::check_optional("--trajectory", a.out.as_deref())?;
    super::output::check_optional("--plot", a.plot.as_deref())?;
    super::output::check_optional("--log", a.log.as_deref())?;
    let (traj, mut task) = super::common::load_trajectory(&a.trajectory, a.task.as_deref())?;
    if traj.increments > 1 {
        bail!("{}: {}", a.trajectory.display(), increments_unsupported(traj.increments));
    }
    let goal = a.goal.apply(&mut task)?;
    // Ctrl-C and SIGTERM stop the refinement at its next safe point; the best result so far
    // (the last completed pass, or the original) is written whole, with the figure and the log.
    // The line is the readiness signal the interruption tests wait for.
    let interrupt = super::common::Interrupt::install();
    super::common::hint(
        "refining: started (Ctrl-C stops it and writes the best result so far, with the figure and the log)",
    );
    let (refined, report) = refine_trajectory_until(&task, &traj, &goal, &interrupt.flag);
    // What is written is also what the figure and the log show.
    let (refined, transitions) = if a.out.is_none() || a.teleports {
        (refined, None)
    } else {
        let (t, counts) = with_transitions(&task, &refined, task.refine.seed)?;
        (t, Some(counts))
    };
    if let Some(out) = &a.out {
        refined.write(out).map_err(|e| anyhow!("--trajectory {}: cannot write: {e}", out.display()))?;
    }
    if let Some(plot) = &a.plot {
        plot_before_after(plot, &task, &goal, &traj, &refined).map_err(|e| anyhow!("--plot {e}"))?;
    }
    if let Some(path) = &a.log {
        write_replay_log(path, &task, &goal, &traj, &refined)?;
    }
    if a.json {
        let mut v = serde_json::to_value(&report)?;
        v["transitions"] = serde_json::to_value(transitions)?;
        print_json(v);
    } else {
        print_report(&report);
        if let (Some(out), Some(c)) = (&a.out, &transitions) {
            outln!("trajectory: {} ({})", out.display(), transitions_text(c));
        }
    }
    if report.status == RefineStatus::Interrupted {
        return Err(Interrupted { passes: report.passes }.into());
    }
    Ok(())
}

/// The log of `refine --log`: the run's task and parameters, then the planned and the refined
/// trajectory replayed one after the other (written after the refinement).
fn write_replay_log(
    path: &std::path::Path,
    task: &Task,
    goal: &[f64],
    before: &Trajectory,
    after: &Trajectory,
) -> Result<()> {
    use contactplan::log::Recorder;
    use contactplan::viz::RunInfo;
    use contactplan::viz::plan_log::PlanLog;
    let mut rec = Recorder::new().write_to(path)?;
    let mut parameters = std::collections::BTreeMap::new();
    parameters.insert("refine".to_string(), serde_json::to_string(&task.refine)?);
    parameters.insert("goal".to_string(), serde_json::to_string(goal)?);
    RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters }.write(&rec)?;
    let mut log = PlanLog::new(&rec, &task.model, goal).with_goal_points(&task.query.goal_points);
    let states = |t: &Trajectory| t.steps.iter().map(|s| s.q.clone()).collect::<Vec<_>>();
    log.trajectory_replay("planned", &states(before));
    log.trajectory_replay("refined", &states(after));
    drop(log);
    rec.finish_file()?;
    Ok(())
}

/// The before/after figure: the distance to the goal, then each command coordinate, against time.
/// The curves break at every regrasp (the robot teleports between two steps): a shaded band marks
/// each one, light for the planned trajectory's and dark for the refined one's, and a coloured
/// band marks the refined trajectory's transition motions (the robot moving clear of the object
/// to a new grasp).
pub fn plot_before_after(
    path: &std::path::Path,
    task: &Task,
    goal: &[f64],
    before: &Trajectory,
    after: &Trajectory,
) -> std::result::Result<(), String> {
    use contactplan::plot::simple::{Curve, Panel, render_panels};
    let g = task.goal_cost(goal);
    let steps = |t: &Trajectory| t.steps.iter().filter(|s| s.u.is_some()).count();
    let spans = [regrasp_spans(before, false), regrasp_spans(after, true), transition_spans(after)].concat();
    let dist =
        |t: &Trajectory, faint: bool, label: &str| pieces(t, |s| Some(g.distance(&s.q)), label, 0, faint);
    let mut panels = vec![Panel {
        title: format!(
            "{}: distance to the goal ({} -> {} command steps)",
            task.model.name,
            steps(before),
            steps(after)
        ),
        x_label: "time (s)".into(),
        y_label: "distance to the goal".into(),
        curves: [dist(before, true, "planned"), dist(after, false, "refined")].concat(),
        spans: spans.clone(),
    }];
    let mut curves: Vec<Curve> = Vec::new();
    for (j, name) in after.commands.iter().enumerate() {
        let command = |s: &TrajectoryStep| s.u.as_ref().map(|u| u[j]);
        curves.extend(pieces(before, command, "", j, true));
        curves.extend(pieces(after, command, name, j, false));
    }
    let marked = if after.steps.iter().any(|s| s.transition) {
        "shaded: regrasps (teleports) and transition motions"
    } else {
        "shaded: regrasps (teleports)"
    };
    panels.push(Panel {
        title: format!("commands: planned (faint) and refined (solid); {marked}"),
        x_label: "time (s)".into(),
        y_label: "command (m or rad)".into(),
        curves,
        spans,
    });
    render_panels(path, &panels, 900, 380)
}

/// The curve `(t, value(step))` of `t`'s steps, one piece per contact segment (a regrasp breaks
/// it: the robot teleports there), only the first piece labelled `label`. Steps without a value
/// are left out.
fn pieces(
    t: &Trajectory,
    value: impl Fn(&TrajectoryStep) -> Option<f64>,
    label: &str,
    color: usize,
    faint: bool,
) -> Vec<contactplan::plot::simple::Curve> {
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for s in &t.steps {
        if s.regrasp && runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
        if let (Some(v), Some(run)) = (value(s), runs.last_mut()) {
            run.push((s.t, v));
        }
    }
    runs.into_iter()
        .filter(|r| !r.is_empty())
        .enumerate()
        .map(|(k, points)| contactplan::plot::simple::Curve {
            points,
            label: if k == 0 { label.to_string() } else { String::new() },
            color,
            faint,
        })
        .collect()
}

/// A span over each regrasp of `t`: from the step before it to the regrasp state (the teleport);
/// dark for the refined trajectory, light for the planned one.
fn regrasp_spans(t: &Trajectory, refined: bool) -> Vec<contactplan::plot::simple::Span> {
    let (label, opacity) = if refined { ("regrasp (refined)", 0.35) } else { ("regrasp (planned)", 0.12) };
    t.steps
        .windows(2)
        .filter(|w| w[1].regrasp)
        .map(|w| contactplan::plot::simple::Span {
            x0: w[0].t,
            x1: w[1].t,
            color: (90, 90, 90),
            opacity,
            label: label.to_string(),
        })
        .collect()
}

/// A span over each transition motion of `t` (consecutive transition steps, from the step
/// before the first).
fn transition_spans(t: &Trajectory) -> Vec<contactplan::plot::simple::Span> {
    let mut spans: Vec<contactplan::plot::simple::Span> = Vec::new();
    for (k, s) in t.steps.iter().enumerate().skip(1).filter(|(_, s)| s.transition) {
        match spans.last_mut() {
            Some(b) if t.steps[k - 1].transition => b.x1 = s.t,
            _ => spans.push(contactplan::plot::simple::Span {
                x0: t.steps[k - 1].t,
                x1: s.t,
                color: (214, 39, 40),
                opacity: 0.15,
                label: "transition motion (refined)".to_string(),
            }),
        }
    }
    spans
}
