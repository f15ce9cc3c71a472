//! `contactplan execute`: runs a trajectory in the second-order simulator and reports how far the
//! object ends from the plan and from the goal.

use super::common::{Interrupt, load_trajectory, print_json, progress_bar};
use super::format::{fixed, num, plural};
use anyhow::{Result, anyhow, bail};
use contactplan::execute::{
    Controller, ExecuteOptions, ExecutionReport, ExecutionStatus, MpcModel, MpcSettings, Reset, execute,
};
use contactplan::task::Task;
use contactplan::trajectory::Trajectory;
use std::path::{Path, PathBuf};

/// The controller that runs the trajectory.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerArg {
    /// Open loop: each joint's PD tracks the first-order hold of the planned commands.
    Open,
    /// Model-predictive control: every step, a short-horizon Levenberg-Marquardt optimization of
    /// the commands from the measured state (on the momentum model, or the quasi-dynamic one with
    /// --mpc-model) tracks the planned object trajectory; its first command is tracked as in open
    /// loop (transition steps run open loop).
    Mpc,
}

/// Where each contact segment starts.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResetArg {
    /// Run through the whole trajectory from its first state, as a robot would.
    Never,
    /// Reset the plant to each segment's planned first state at rest: the per-segment agreement.
    Segments,
}

/// `--mpc-model`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum MpcModelArg {
    /// The measured object velocity carried in, the true object mass, sub-steps.
    Momentum,
    /// The planner's quasi-dynamic step.
    QuasiDynamic,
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
    /// MPC: trajectory steps optimized at every step, >= 1 (clipped at the segment's end)
    /// [default: 5].
    #[arg(long, allow_hyphen_values = true)]
    horizon: Option<usize>,
    /// MPC: Levenberg-Marquardt iterations per step at most, >= 1 [default: 5].
    #[arg(long, allow_hyphen_values = true)]
    mpc_iterations: Option<usize>,
    /// MPC: weight of the squared deviation of the commands from the plan's (per squared m or
    /// rad, against 1 per unit of the goal-weighted squared object error), >= 0 [default: 1e-3].
    #[arg(long, allow_hyphen_values = true)]
    command_weight: Option<f64>,
    /// MPC: fraction of the last step's prediction error (measured minus predicted object pose)
    /// assumed to recur at every step of the horizon, in [0, 1] [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    disturbance_gain: Option<f64>,
    /// MPC: solves per trajectory step, >= 1; with N > 1 the controller re-solves every h / N
    /// seconds from the measured state [default: 1].
    #[arg(long, value_name = "N")]
    replans: Option<usize>,
    /// MPC: the model the commands are optimized on: `momentum` (the measured object velocity
    /// carried in, the true object mass, --mpc-substeps sub-steps per step) or `quasi-dynamic`
    /// (the planner's step) [default: momentum].
    #[arg(long, value_enum)]
    mpc_model: Option<MpcModelArg>,
    /// MPC, momentum model: sub-steps per trajectory step, >= 1 [default: 10].
    #[arg(long, value_name = "N")]
    mpc_substeps: Option<usize>,
    /// MPC, momentum model: weight of the object's velocity (times h, in the goal weights'
    /// units) at a segment's last step, >= 0 [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    velocity_weight: Option<f64>,
    /// MPC: barrier weight of the smoothed dynamics whose gradients are used, > 0 [default: the
    /// task's refine.kappa, else trajopt.kappa].
    #[arg(long, allow_hyphen_values = true)]
    kappa: Option<f64>,
    /// MPC: cap on |u - q_a| per step, as a speed (m/s or rad/s), > 0 [default: the
    /// refinement's, refine.max_speed or trajopt.u_max per step].
    #[arg(long, allow_hyphen_values = true)]
    max_speed: Option<f64>,
    /// Second-order time step (s), > 0, dividing the trajectory's h [default: the task's
    /// dynamics.second_order.dt, 1e-3].
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<f64>,
    /// Slow motion: every trajectory step of length h runs over SCALE h seconds, > 0, with
    /// SCALE h a whole multiple of the time step [default: 1, the plan's speed].
    #[arg(long, value_name = "SCALE", allow_hyphen_values = true)]
    time_scale: Option<f64>,
    /// Damping ratio of the joint PD controllers, >= 0 (1: critical) [default: the task's
    /// dynamics.second_order.damping_ratio].
    #[arg(long, allow_hyphen_values = true)]
    damping_ratio: Option<f64>,
    /// Ignore the joints' effort limits (the torques are not clamped).
    #[arg(long)]
    no_effort_limits: bool,
    /// The goal: --goal, --goal-rpy or --goal-points.
    #[command(flatten)]
    goal: super::common::GoalArgs,
    /// Write an MCAP log replaying the executed trajectory and, translucent beside it, the planned
    /// one on `/scene` (their object-space lines on `/tree`); its folder must exist [default: no
    /// log].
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
    let (traj, mut task) = load_trajectory(&a.trajectory, a.task.as_deref())?;
    let goal = a.goal.apply(&mut task)?;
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
        write_log(path, &task, &opts, &traj, &states)?;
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
        return Err(Interrupted { steps: report.steps, total: traj.steps.len() - 1 }.into());
    }
    Ok(())
}

/// `execute` was interrupted (Ctrl-C or SIGTERM): not an error, exit code 3 (see `cli::exit`);
/// its report, log and executed states cover the steps done.
#[derive(Debug)]
pub struct Interrupted {
    /// Trajectory steps executed.
    pub steps: usize,
    /// Trajectory steps with a state after the first.
    pub total: usize,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "execute: interrupted after {} of {} (reported and written); exit code 3",
            self.steps,
            plural(self.total, "step")
        )
    }
}

impl std::error::Error for Interrupted {}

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
    let time_scale = a.time_scale.unwrap_or(1.0);
    if !(time_scale.is_finite() && time_scale > 0.0) {
        bail!("--time-scale = {time_scale}: must be finite and > 0");
    }
    let substeps = settings.substeps(time_scale * traj.h).map_err(|e| anyhow!("--dt / --time-scale: {e}"))?;
    let reset = match a.reset {
        ResetArg::Never => Reset::Never,
        ResetArg::Segments => Reset::Segments,
    };
    let controller = match a.controller {
        ControllerArg::Open => {
            let mpc_flags = [
                ("--horizon", a.horizon.is_some()),
                ("--mpc-iterations", a.mpc_iterations.is_some()),
                ("--command-weight", a.command_weight.is_some()),
                ("--kappa", a.kappa.is_some()),
                ("--max-speed", a.max_speed.is_some()),
                ("--disturbance-gain", a.disturbance_gain.is_some()),
                ("--replans", a.replans.is_some()),
                ("--mpc-model", a.mpc_model.is_some()),
                ("--mpc-substeps", a.mpc_substeps.is_some()),
                ("--velocity-weight", a.velocity_weight.is_some()),
            ];
            if let Some((flag, _)) = mpc_flags.iter().find(|f| f.1) {
                return Err(anyhow!("{flag} needs --controller mpc"));
            }
            Controller::Open
        }
        ControllerArg::Mpc => {
            let s = mpc_settings(a)?;
            if substeps % s.replans != 0 {
                bail!(
                    "--replans = {}: must divide the {substeps} second-order steps of a trajectory step",
                    s.replans
                );
            }
            Controller::Mpc(s)
        }
    };
    Ok(ExecuteOptions { settings, reset, goal, controller, time_scale })
}

/// The MPC settings: the defaults with the flags applied, checked.
fn mpc_settings(a: &ExecuteArgs) -> Result<MpcSettings> {
    let mut s = MpcSettings::default();
    if let Some(h) = a.horizon {
        s.horizon = h;
    }
    if let Some(n) = a.mpc_iterations {
        s.iterations = n;
    }
    if let Some(w) = a.command_weight {
        s.command_weight = w;
    }
    if let Some(g) = a.disturbance_gain {
        s.disturbance_gain = g;
    }
    if let Some(n) = a.replans {
        s.replans = n;
    }
    if let Some(m) = a.mpc_model {
        s.model = match m {
            MpcModelArg::Momentum => MpcModel::Momentum,
            MpcModelArg::QuasiDynamic => MpcModel::QuasiDynamic,
        };
    }
    if let Some(n) = a.mpc_substeps {
        s.substeps = n;
    }
    if let Some(w) = a.velocity_weight {
        s.velocity_weight = w;
    }
    s.kappa = a.kappa.or(s.kappa);
    s.max_speed = a.max_speed.or(s.max_speed);
    s.validate().map_err(|e| {
        let flag = match e.field.as_str() {
            "mpc.iterations" => "--mpc-iterations".to_string(),
            "mpc.substeps" => "--mpc-substeps".to_string(),
            f => f.replace("mpc.", "--").replace('_', "-"),
        };
        anyhow!("{flag} = {}: {}", e.value, e.reason)
    })?;
    Ok(s)
}

fn print_report(r: &ExecutionReport) {
    outln!(
        "executed {} of {} in second-order dynamics (dt {} s{}, {}, reset {}): {}",
        r.steps,
        plural(r.steps, "step"),
        num(r.dt),
        if r.time_scale == 1.0 { String::new() } else { format!(", slow motion x{}", num(r.time_scale)) },
        if r.controller == "mpc" { "MPC" } else { "open loop" },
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
        let name = if s.transition { format!("{} (transition)", s.segment) } else { s.segment.to_string() };
        outln!(
            "{:>7}  {:>5}  {:>20}  {:>19}  {:>16}  {:>11}",
            name,
            s.commanded_steps,
            fixed(s.rotation_error, 3),
            fixed(1e3 * s.position_error, 1),
            fixed(1e3 * s.penetration, 2),
            fixed(s.peak_torque, 2)
        );
    }
    outln!(
        "contact segment ends against the plan: rotation median {} rad (90th percentile {}), position median {} mm; {} of {} within 0.1 rad and 10 mm",
        fixed(r.rotation_error.median, 3),
        fixed(r.rotation_error.p90, 3),
        fixed(1e3 * r.position_error.median, 1),
        r.segments_within,
        r.segments.len() - r.transition_segments
    );
    if r.transition_segments > 0 {
        outln!(
            "{}: the object ends at most {} rad from the plan",
            plural(r.transition_segments, "transition motion"),
            fixed(r.transition_rotation_error, 3)
        );
    }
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
    if let Some(m) = &r.mpc {
        outln!(
            "MPC ({} model, {}): {} solves, {} iterations, {} fell back to the plan's command; tracking cost {} -> {} on average; {} ms per solve (longest {} ms)",
            m.model.name(),
            plural(m.substeps, "sub-step"),
            m.solves,
            m.iterations,
            m.fallbacks,
            num(m.mean_initial_cost),
            num(m.mean_final_cost),
            fixed(1e3 * m.mean_solve_s, 1),
            fixed(1e3 * m.max_solve_s, 1)
        );
    }
}

/// The log of `execute --log`: the planned trajectory, then the executed states, one after the
/// other on `/scene`.
fn write_log(
    path: &Path,
    task: &Task,
    opts: &ExecuteOptions,
    traj: &Trajectory,
    executed: &[Vec<f64>],
) -> Result<()> {
    use contactplan::log::Recorder;
    use contactplan::viz::RunInfo;
    use contactplan::viz::plan_log::PlanLog;
    let mut rec = Recorder::new().write_to(path)?;
    let mut parameters = std::collections::BTreeMap::new();
    parameters.insert("second_order".to_string(), serde_json::to_string(&opts.settings)?);
    parameters.insert("controller".to_string(), format!("{:?}", opts.controller));
    parameters.insert("reset".to_string(), serde_json::to_string(&opts.reset)?);
    parameters.insert("goal".to_string(), serde_json::to_string(&opts.goal)?);
    RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters }.write(&rec)?;
    let mut log = PlanLog::new(&rec, &task.model, &opts.goal);
    let planned: Vec<Vec<f64>> = traj.steps.iter().map(|s| s.q.clone()).collect();
    log.side_by_side_replay(&planned, executed);
    drop(log);
    rec.finish_file()?;
    Ok(())
}
