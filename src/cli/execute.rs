//! `contactplan execute`: runs a trajectory in the second-order simulator and reports how far the
//! object ends from the plan and from the goal.

use super::common::{Interrupt, goal_pose, load_trajectory, print_json, progress_bar};
use super::format::{fixed, num, plural};
use anyhow::{Result, anyhow};
use contactplan::execute::{ExecuteOptions, ExecutionReport, ExecutionStatus, Reset, execute};
use contactplan::task::Task;
use contactplan::trajectory::Trajectory;
use std::path::{Path, PathBuf};

/// The controller that runs the trajectory.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerArg {
    /// Open loop: each joint's PD tracks the first-order hold of the planned commands.
    Open,
}

/// Where each contact segment starts.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResetArg {
    /// Run through the whole trajectory from its first state, as a robot would.
    Never,
    /// Reset the plant to each segment's planned first state at rest: the per-segment agreement.
    Segments,
}

/// Arguments of `contactplan execute`.
#[derive(clap::Args, Debug)]
pub struct ExecuteArgs {
    /// The trajectory to run: a file written by `plan --trajectory` or `refine --trajectory`.
    trajectory: PathBuf,
    /// Task file, or a built-in task name [default: the built-in task the trajectory names].
    #[arg(long)]
    task: Option<PathBuf>,
    /// The controller.
    #[arg(long, value_enum, default_value = "open")]
    controller: ControllerArg,
    /// Where segments start.
    #[arg(long, value_enum, default_value = "never")]
    reset: ResetArg,
    /// Second-order time step (s), > 0, dividing the trajectory's h [default: the task's
    /// dynamics.second_order.dt, 1e-3].
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<f64>,
    /// Damping ratio of the joint PD controllers, >= 0 (1: critical) [default: the task's
    /// dynamics.second_order.damping_ratio].
    #[arg(long, allow_hyphen_values = true)]
    damping_ratio: Option<f64>,
    /// Ignore the joints' effort limits (the torques are not clamped).
    #[arg(long)]
    no_effort_limits: bool,
    /// Goal object pose the final state is measured against [default: the task's query.goal].
    #[arg(long, allow_hyphen_values = true)]
    goal: Option<String>,
    /// Goal object pose with each free body's orientation as roll, pitch, yaw (rad).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "goal")]
    goal_rpy: Option<String>,
    /// Write an MCAP log replaying the planned and then the executed trajectory on `/scene`; its
    /// folder must exist [default: no log].
    #[arg(long)]
    log: Option<PathBuf>,
    /// Write no log (the default: `execute` logs only with `--log`).
    #[arg(long, conflicts_with = "log")]
    no_log: bool,
    /// Write the executed trajectory (the simulated state at every step, with the plan's times,
    /// commands and segments), JSON (`.json`) or CSV (other extensions); its folder must exist
    /// [default: none].
    #[arg(long, value_name = "FILE")]
    states: Option<PathBuf>,
    /// Print one JSON object (the report).
    #[arg(long)]
    json: bool,
    /// No hints: only results and errors.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: ExecuteArgs) -> Result<()> {
    super::common::set_quiet(a.quiet);
    super::output::check_optional("--log", a.log.as_deref())?;
    super::output::check_optional("--states", a.states.as_deref())?;
    let (traj, task) = load_trajectory(&a.trajectory, a.task.as_deref())?;
    let goal = goal_pose(&task, a.goal.as_deref(), a.goal_rpy.as_deref())?;
    let opts = options(&a, &task, &traj, goal)?;
    let interrupt = Interrupt::install();
    super::common::hint("executing: started (Ctrl-C stops it and reports the steps done)");
    let bar = progress_bar(traj.steps.len().saturating_sub(1) as u64, "executing");
    let mut states = Vec::with_capacity(traj.steps.len());
    let report = execute(&task, &traj, &opts, &interrupt.flag, &mut |s| {
        bar.set_position(s.step as u64);
        states.push(s.q.to_vec());
    })
    .map_err(|e| anyhow!("{}: {e}", a.trajectory.display()))?;
    bar.finish_and_clear();
    if let Some(path) = &a.log {
        write_log(path, &task, &opts.goal, &traj, &states)?;
    }
    if let Some(path) = &a.states {
        let mut executed = traj.clone();
        executed.steps.truncate(states.len());
        for (step, q) in executed.steps.iter_mut().zip(states) {
            step.q = q;
        }
        executed.write(path).map_err(|e| anyhow!("--states {}: cannot write: {e}", path.display()))?;
    }
    if a.json {
        print_json(serde_json::to_value(&report)?);
    } else {
        print_report(&report);
    }
    if report.status == ExecutionStatus::Interrupted {
        return Err(super::refine::Interrupted { passes: 0 }.into());
    }
    Ok(())
}

/// The task's second-order settings with the flags applied, checked.
fn options(a: &ExecuteArgs, task: &Task, traj: &Trajectory, goal: Vec<f64>) -> Result<ExecuteOptions> {
    let mut settings = task.dynamics.second_order.clone();
    if let Some(dt) = a.dt {
        settings.dt = dt;
    }
    if let Some(z) = a.damping_ratio {
        settings.damping_ratio = z;
    }
    settings.effort_limits &= !a.no_effort_limits;
    settings.validate(task.dynamics.h, &task.model).map_err(|e| {
        let flag = e.field.replace("dynamics.second_order.", "--").replace('_', "-");
        anyhow!("{flag} = {}: {}", e.value, e.reason)
    })?;
    settings.substeps(traj.h).map_err(|e| anyhow!("--dt: {e}"))?;
    let reset = match a.reset {
        ResetArg::Never => Reset::Never,
        ResetArg::Segments => Reset::Segments,
    };
    let ControllerArg::Open = a.controller;
    Ok(ExecuteOptions { settings, reset, goal })
}

fn print_report(r: &ExecutionReport) {
    outln!(
        "executed {} of {} in second-order dynamics (dt {} s, open loop, reset {}): {}",
        r.steps,
        plural(r.steps, "step"),
        num(r.dt),
        match r.reset {
            Reset::Never => "never",
            Reset::Segments => "at every segment",
        },
        match r.status {
            ExecutionStatus::Completed => "completed",
            ExecutionStatus::Interrupted => "interrupted",
        }
    );
    outln!("segment  steps  rotation error (rad)  position error (mm)  penetration (mm)  peak torque");
    for s in &r.segments {
        outln!(
            "{:>7}  {:>5}  {:>20}  {:>19}  {:>16}  {:>11}",
            s.segment,
            s.commanded_steps,
            fixed(s.rotation_error, 3),
            fixed(1e3 * s.position_error, 1),
            fixed(1e3 * s.penetration, 2),
            fixed(s.peak_torque, 2)
        );
    }
    outln!(
        "segment ends against the plan: rotation median {} rad (90th percentile {}), position median {} mm; {} of {} within 0.1 rad and 10 mm",
        fixed(r.rotation_error.median, 3),
        fixed(r.rotation_error.p90, 3),
        fixed(1e3 * r.position_error.median, 1),
        r.segments_within,
        r.segments.len()
    );
    outln!(
        "final object pose: {} rad and {} mm from the goal, {} rad and {} mm from the plan's end",
        fixed(r.goal_rotation_error, 3),
        fixed(1e3 * r.goal_position_error, 1),
        fixed(r.final_rotation_error, 3),
        fixed(1e3 * r.final_position_error, 1)
    );
    outln!(
        "deepest penetration {} mm, peak joint torque {}, {} at an effort limit, {} failed, {} teleports; {} s",
        fixed(1e3 * r.penetration, 2),
        fixed(r.peak_torque, 2),
        r.saturated_substeps,
        r.failed_substeps,
        r.teleports,
        fixed(r.time_s, 2)
    );
}

/// The log of `execute --log`: the planned trajectory, then the executed states, one after the
/// other on `/scene`.
fn write_log(path: &Path, task: &Task, goal: &[f64], traj: &Trajectory, executed: &[Vec<f64>]) -> Result<()> {
    use contactplan::log::Recorder;
    use contactplan::viz::RunInfo;
    use contactplan::viz::plan_log::PlanLog;
    let mut rec = Recorder::new().write_to(path)?;
    let mut parameters = std::collections::BTreeMap::new();
    parameters.insert("second_order".to_string(), serde_json::to_string(&task.dynamics.second_order)?);
    parameters.insert("goal".to_string(), serde_json::to_string(goal)?);
    RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters }.write(&rec)?;
    let mut log = PlanLog::new(&rec, &task.model, goal);
    let planned: Vec<Vec<f64>> = traj.steps.iter().map(|s| s.q.clone()).collect();
    log.trajectory_replay("planned", &planned);
    log.trajectory_replay("executed", executed);
    drop(log);
    rec.finish_file()?;
    Ok(())
}
