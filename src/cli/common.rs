//! Helpers shared by the subcommands: task loading, vector flags, JSON output, Ctrl-C, the live
//! view.

use anyhow::{Result, anyhow, bail};
use contactplan::log::{Recorder, Wakeup};
use contactplan::task::Task;
use contactplan::trajectory::Trajectory;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Loads `--task` (a path, or the name of a built-in task); default: built-in planar pushing. A
/// name that is neither a file nor a built-in task gets the closest built-in name (else the
/// shipped task file it names, `planners/<name>.toml`) and the list.
pub fn load_task(task: Option<&Path>) -> Result<Task> {
    let task = find_and_load(task)?;
    warn_skipped_geometry(&task);
    Ok(task)
}

/// [`load_task`] before its warnings.
fn find_and_load(task: Option<&Path>) -> Result<Task> {
    match task {
        None => Ok(Task::builtin("planar_pushing").expect("built-in task")),
        Some(p) => {
            if !p.exists() {
                let text = p.to_str().unwrap_or_default();
                if let Some(t) = Task::builtin(text) {
                    return Ok(t);
                }
                let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
                let list = Task::BUILTIN_NAMES.join(", ");
                let near =
                    super::suggest::closest(stem, &Task::BUILTIN_NAMES).map(str::to_string).or_else(|| {
                        super::suggest::task_file(stem).filter(|f| f != p).map(|f| f.display().to_string())
                    });
                if let Some(near) = near {
                    bail!(
                        "task `{}`: no such file or built-in task; did you mean {near}? (built-in tasks: {list})",
                        p.display()
                    );
                }
                if p.extension().is_none() && p.components().count() == 1 {
                    bail!("task `{}`: no such file or built-in task (built-in tasks: {list})", p.display());
                }
            }
            Ok(Task::load(p)?)
        }
    }
}

/// Reads a trajectory file (`plan --trajectory`, JSON or CSV) and its task (`task`, or the
/// built-in task the trajectory names), and checks the one against the other: coordinates,
/// commands and the time step.
pub fn load_trajectory(path: &Path, task: Option<&Path>) -> Result<(Trajectory, Task)> {
    let traj = Trajectory::read(path).map_err(|e| anyhow!("{e}"))?;
    let task = match task {
        Some(t) => load_task(Some(t))?,
        None => Task::builtin(&traj.task).ok_or_else(|| {
            anyhow!(
                "{}: task \"{}\" is not a built-in task; give its task file with --task",
                path.display(),
                traj.task
            )
        })?,
    };
    traj.validate(&task.model).map_err(|e| anyhow!("{}: {e} (task {})", path.display(), task.origin))?;
    if traj.h != task.dynamics.h {
        bail!("{}: h = {}: the task's time step is {}", path.display(), traj.h, task.dynamics.h);
    }
    Ok((traj, task))
}

/// The collision geometry that `skip_unsupported_geometry` left out of the tasks this command
/// loaded (`None`: no task loaded): every `--json` object says it (see [`print_json`]).
static SKIPPED_GEOMETRY: std::sync::Mutex<Option<Vec<String>>> = std::sync::Mutex::new(None);

/// Names on stderr (even with `--quiet`: the task is not the one written) each collision
/// geometry that `skip_unsupported_geometry` left out of the task's model files, and keeps them
/// for the command's `--json`.
fn warn_skipped_geometry(task: &Task) {
    if let Ok(mut kept) = SKIPPED_GEOMETRY.lock() {
        kept.get_or_insert_with(Vec::new).extend(task.skipped_geometry().iter().cloned());
    }
    for line in task.skipped_geometry() {
        errln!("warning: skipped unsupported geometry: {line}");
    }
}

/// An inadmissible start (`check_start`'s error, its field `--start` or `query.start`): names
/// where it came from (the flag, or the task file), the coordinate or the penetrating pair, and a
/// fix.
pub fn start_error(task: &Task, start: &[f64], e: contactplan::model::FieldError) -> anyhow::Error {
    let from_flag = e.field.starts_with("--");
    let (place, fix) = if from_flag {
        (String::new(), "give another --start".to_string())
    } else {
        (format!("{}: ", task.origin), format!("edit query.start in {}, or give --start", task.origin))
    };
    let hint = if e.reason.contains("penetrates") {
        format!("move the robot out of the object, or the objects apart; {fix}")
    } else if e.reason.contains("limits") || e.reason.contains("bounds") {
        format!("use a value inside the range; {fix}")
    } else {
        fix
    };
    // A whole-vector error shows the vector as `(a, b, c)`, not as Rust prints it.
    let value = if e.field.ends_with(']') { e.value.clone() } else { super::format::vector(start) };
    anyhow!("{place}{} = {value}: {} (fix: {hint})", e.field, e.reason)
}

/// Whether `--quiet` was given: no progress bar, no hints, only results and errors.
static QUIET: AtomicBool = AtomicBool::new(false);
/// Whether the command's work (the computation) has started: errors before it are bad input
/// (exit 2), errors after it failures (exit 1).
static WORKING: AtomicBool = AtomicBool::new(false);

/// Sets `--quiet` for this process.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::SeqCst);
}

/// Whether `--quiet` was given.
pub fn quiet() -> bool {
    QUIET.load(Ordering::SeqCst)
}

/// Marks the start of the work: every input and output has been checked.
pub fn start_work() {
    WORKING.store(true, Ordering::SeqCst);
}

/// Whether [`start_work`] was called.
pub fn work_started() -> bool {
    WORKING.load(Ordering::SeqCst)
}

/// A hint for a person (not a result): on stderr, unless `--quiet`.
pub fn hint(text: &str) {
    if !quiet() {
        errln!("{text}");
    }
}

/// `plan` finished without reaching the goal: not an error, exit code 3 (see `cli::exit`).
#[derive(Debug)]
pub struct NotReached {
    /// The planner's final status (`node_limit`, `time_limit`, `interrupted`, ...).
    pub status: String,
    /// How many runs of `--seeds` did not reach, and of how many (1 of 1 for one run).
    pub unreached: (usize, usize),
}

impl std::fmt::Display for NotReached {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (n, of) = self.unreached;
        if of == 1 {
            write!(f, "plan: the goal was not reached (status {}); exit code 3", self.status)
        } else {
            write!(f, "plan: {n} of {of} runs did not reach the goal; exit code 3")
        }
    }
}

impl std::error::Error for NotReached {}

/// The Foxglove layout `file` (a name under `planners/`, `contactplan::viz::layout_file`) of the
/// logs, as an absolute path so that the log hint works from any folder: in the source tree the
/// binary was built from (`cargo run`), else next to the binary (`target/release/contactplan` ->
/// `planners/` two levels up), else the path in the source tree.
pub fn layout_path(file: &str) -> std::path::PathBuf {
    let rel = Path::new("planners").join(file);
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join(&rel);
    let beside_exe = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().and_then(Path::parent).and_then(Path::parent).map(|d| d.join(&rel)));
    [Some(source.clone()), beside_exe].into_iter().flatten().find(|p| p.is_file()).unwrap_or(source)
}

/// Parses a comma-separated vector flag such as `--q 0,0,0,-0.65,0`, checking its length (if
/// given) and that every value is finite and at most [`contactplan::task::MAX_MAGNITUDE`] in
/// magnitude (the bound of task files).
pub fn parse_vec(flag: &str, text: &str, len: Option<(usize, &str)>) -> Result<Vec<f64>> {
    let mut v = Vec::new();
    for part in text.split(',') {
        let p = part.trim();
        let x: f64 = p.parse().map_err(|_| anyhow!("{flag} = {text:?}: `{p}` is not a number"))?;
        if !x.is_finite() {
            return Err(anyhow!("{flag} = {text:?}: every value must be finite (got `{p}`)"));
        }
        let max = contactplan::task::MAX_MAGNITUDE;
        if x.abs() > max {
            return Err(anyhow!("{flag} = {text:?}: `{p}` is beyond +-{max:e} (SI units)"));
        }
        v.push(x);
    }
    if let Some((n, what)) = len
        && v.len() != n
    {
        return Err(anyhow!("{flag} = {text:?}: expected {n} values ({what}), got {}", v.len()));
    }
    Ok(v)
}

/// `v` as a JSON number, or `null` when it is not finite (JSON has no inf or NaN).
pub fn finite_or_null(v: f64) -> serde_json::Value {
    if v.is_finite() { serde_json::json!(v) } else { serde_json::Value::Null }
}

/// Prints a JSON value on stdout. An object printed by a command that loaded a task gets the
/// field `skipped_geometry`: the collision geometry `skip_unsupported_geometry` left out (one
/// line each; empty when none was).
pub fn print_json(mut v: serde_json::Value) {
    if let (serde_json::Value::Object(fields), Ok(kept)) = (&mut v, SKIPPED_GEOMETRY.lock())
        && let Some(skipped) = kept.as_ref()
    {
        fields.entry("skipped_geometry").or_insert_with(|| serde_json::json!(skipped));
    }
    outln!("{}", serde_json::to_string_pretty(&v).expect("JSON values serialize"));
}

/// The template of the progress line: labelled fields around a bar that takes the rest of the
/// terminal line, so the line fits 80 columns (and any wider terminal).
const PROGRESS_TEMPLATE: &str = "{prefix} [{wide_bar}] {pos}/{len} {msg}, {elapsed} elapsed, eta {eta}";

/// The label of the counted unit of a progress bar by its task.
fn progress_unit(what: &str) -> &'static str {
    match what {
        "planning" => "nodes",
        "sampling" => "samples",
        "landscape" => "rows",
        _ => "done",
    }
}

/// A progress bar on stderr when it is a terminal and `--quiet` is not given (hidden otherwise):
/// `planning [=====>    ] 120/2000 nodes, best 0.42, 3s elapsed, eta 40s`. Creating it marks
/// the start of the work ([`start_work`]).
pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    start_work();
    if quiet() || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(PROGRESS_TEMPLATE)
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_prefix(what.to_string());
    pb.set_message(progress_unit(what));
    pb
}

/// Sets the message of a progress bar: its unit, then `extra` (`best 0.42`).
pub fn progress_message(pb: &indicatif::ProgressBar, what: &str, extra: &str) {
    pb.set_message(format!("{}, {extra}", progress_unit(what)));
}

/// Checks `--threads` before any work.
pub fn check_threads(threads: Option<usize>) -> Result<()> {
    match threads {
        Some(0) => Err(anyhow!("--threads = 0: must be >= 1")),
        _ => Ok(()),
    }
}

/// Runs `f` on a worker of a rayon pool of `threads` threads (default: one per core); marks the start
/// of the work ([`start_work`]).
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    check_threads(threads)?;
    // `f` always runs on a worker of the pool (`install`), never beside it on the main thread:
    // otherwise the main thread and every worker compete for the cores whenever `f` does
    // serial work between parallel sections (the planner between regrasps, its log), and the
    // workers' spinning slows that serial work down (measured: 20 pushing seeds with the log
    // 1.2-1.3x the time without it on the global pool of 2 threads, 1.1x on this pool).
    // 0 threads: rayon's default, one per core.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    start_work();
    Ok(pool.install(f))
}

/// The object pose flag (`--x` or `--goal`): parsed, checked against the task's object bounds;
/// `default` when absent.
pub fn object_pose(
    task: &contactplan::task::Task,
    flag: &str,
    text: Option<&str>,
    default: &[f64],
) -> Result<Vec<f64>> {
    let m = &task.model;
    let names = m.coordinate_names();
    let v = match text {
        Some(t) => parse_vec(flag, t, Some((m.n_u_obj, &names[..m.n_u_obj].join(", "))))?,
        None => default.to_vec(),
    };
    task.check_object_pose(flag, &v).map_err(|e| anyhow!("{e}"))?;
    let mut v = v;
    m.object_layout().normalize(&mut v);
    Ok(v)
}

/// The goal flags of the commands that take a goal.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct GoalArgs {
    /// Goal object pose, comma-separated object coordinates (a free body: qw, qx, qy, qz, x, y, z) [default: the task file's [query] goal].
    #[arg(long, allow_hyphen_values = true)]
    pub goal: Option<String>,
    /// Goal object pose with each free body's orientation as roll, pitch, yaw (rad): r, p, y, x, y, z
    /// [default: --goal]
    #[arg(long, allow_hyphen_values = true, conflicts_with = "goal")]
    pub goal_rpy: Option<String>,
    /// Goal points instead of a pose: a JSON array of {"body", "point", "target", "weight"}, the
    /// fields of [query] goal_points [default: the task file's goal]
    #[arg(long, value_name = "FILE.json", conflicts_with_all = ["goal", "goal_rpy"])]
    pub goal_points: Option<PathBuf>,
}

impl GoalArgs {
    /// Applies the flags to `task` and returns the goal pose: `--goal-points` makes the goal
    /// those points (the pose then one that meets them), `--goal` / `--goal-rpy` a pose (also
    /// for a task whose file gives goal points); neither keeps the task's goal.
    pub fn apply(&self, task: &mut contactplan::task::Task) -> Result<Vec<f64>> {
        if let Some(path) = &self.goal_points {
            let specs =
                contactplan::task::read_goal_points(path).map_err(|e| anyhow!("--goal-points: {e}"))?;
            task.set_goal_points(&format!("--goal-points {}", path.display()), &specs)
                .map_err(|e| anyhow!("{e}"))?;
            return Ok(task.query.goal.clone());
        }
        if self.goal.is_some() || self.goal_rpy.is_some() {
            task.query.goal_points.clear();
        }
        goal_pose(task, self.goal.as_deref(), self.goal_rpy.as_deref())
    }
}

/// The goal as text: the pose, or with goal points their number and the pose that meets them.
pub fn goal_text(task: &Task, goal_pose: &[f64]) -> String {
    let v = super::format::vector(goal_pose);
    match task.query.goal_points.len() {
        0 => v,
        n => format!("{} (met at {v})", contactplan::text::plural(n, "goal point")),
    }
}

/// The goal points as JSON (`null` for a pose goal): body name, point and target (3D, m),
/// weight.
pub fn goal_points_json(task: &Task) -> serde_json::Value {
    if task.query.goal_points.is_empty() {
        return serde_json::Value::Null;
    }
    let points = task.query.goal_points.iter().map(|p| {
        serde_json::json!({
            "body": task.model.bodies[p.body].name, "point": p.point, "target": p.target, "weight": p.weight,
        })
    });
    serde_json::Value::Array(points.collect())
}

/// The goal pose from `--goal` (object coordinates: a quaternion `qw, qx, qy, qz` then the
/// position for a free body) or `--goal-rpy` (roll, pitch, yaw in rad then the position, per free
/// body; other object coordinates as they are); the task's goal when neither is given.
pub fn goal_pose(
    task: &contactplan::task::Task,
    goal: Option<&str>,
    goal_rpy: Option<&str>,
) -> Result<Vec<f64>> {
    let m = &task.model;
    let Some(text) = goal_rpy else {
        return object_pose(task, "--goal", goal, &task.query.goal);
    };
    if goal.is_some() {
        return Err(anyhow!("--goal-rpy: give either --goal or --goal-rpy, not both"));
    }
    if m.object_layout().balls == 0 {
        return Err(anyhow!(
            "--goal-rpy = \"{text}\": the task's objects have no quaternion (free) joint; give the goal with --goal"
        ));
    }
    let s = parse_vec(
        "--goal-rpy",
        text,
        Some((m.n_v_obj, "roll, pitch, yaw (rad), then x, y, z (m) for each free body")),
    )?;
    check_rpy_bounds(task, text, &s)?;
    let v = m.object_from_sampling(&s);
    task.check_object_pose("--goal-rpy", &v).map_err(|e| anyhow!("{e}"))?;
    Ok(v)
}

/// Checks the roll, pitch and yaw of each free body in `--goal-rpy` (sampling coordinates `s`,
/// `text` as given) against the task's `query.object_bounds`, as positions are: the error names
/// the flag, the coordinate (and its joint), the value and the bound.
fn check_rpy_bounds(task: &contactplan::task::Task, text: &str, s: &[f64]) -> Result<()> {
    use contactplan::model::ObjectBlock;
    let m = &task.model;
    let bounds = &task.query.object_bounds;
    for b in &m.object_layout().blocks {
        let ObjectBlock::Ball { q, v } = *b else { continue };
        let joint = m.joints.iter().find(|j| j.q_index == q).map_or("", |j| j.name.as_str());
        for (k, name) in ["roll", "pitch", "yaw"].into_iter().enumerate() {
            let (x, [lo, hi]) = (s[v + k], bounds[v + k]);
            if x < lo || x > hi {
                let f = super::format::num;
                bail!(
                    "--goal-rpy = \"{text}\": {name} = {} (of joint {joint}) is outside the object bounds [{}, {}] (query.object_bounds[{}] of the task)",
                    f(x),
                    f(lo),
                    f(hi),
                    v + k
                );
            }
        }
    }
    Ok(())
}

/// Whether robot coordinates `axes` are translations along the plane's two axes (the pusher):
/// then pictures over them share the object's coordinates, in metres.
pub fn plane_translation_axes(m: &contactplan::model::Model, axes: [usize; 2]) -> bool {
    use contactplan::model::JointKind;
    m.plane.axes().is_some_and(|(e1, e2)| {
        let j = |k: usize| m.robot_joints().get(axes[k]).map(|j| j.kind);
        matches!((j(0), j(1)), (Some(JointKind::Prismatic { axis: a0 }), Some(JointKind::Prismatic { axis: a1 })) if a0 == e1 && a1 == e2)
    })
}

/// The unit of robot coordinate `k` (`m` or `rad`).
pub fn robot_unit(m: &contactplan::model::Model, k: usize) -> &'static str {
    match m.robot_joints()[k].kind {
        contactplan::model::JointKind::Prismatic { .. } => "m",
        _ => "rad",
    }
}

/// Outlines of the object at `x` (solid black) and at the goal (dashed green), with the robot at
/// `qa`, in plane coordinates.
pub fn object_and_goal_outlines(
    m: &contactplan::model::Model,
    x: &[f64],
    goal: &[f64],
    qa: &[f64],
) -> Vec<contactplan::plot::Outline> {
    use contactplan::geometry::role_outlines;
    use contactplan::model::Role;
    use contactplan::plot::Outline;
    let mut out = Vec::new();
    for (pose, color, dashed, label) in [(x, [0, 0, 0], false, "object"), (goal, [0, 150, 0], true, "goal")] {
        let q: Vec<f64> = pose.iter().chain(qa).copied().collect();
        for o in role_outlines(m, &q, Role::Object, 64) {
            out.push(Outline { points: o, closed: true, color, dashed, label: Some(label.into()) });
        }
    }
    out
}

/// A settings error about `<section>.<field>`, named as the flag that set it (`--field-name`),
/// with its value and reason unchanged.
pub fn flag_error(e: contactplan::model::FieldError, section: &str) -> anyhow::Error {
    let field = match e.field.strip_prefix(section).and_then(|f| f.strip_prefix('.')) {
        Some(f) => format!("--{}", f.replace('_', "-")),
        None => e.field.clone(),
    };
    anyhow!("{field} = {}: {}", e.value, e.reason)
}

/// The value parser of a flag that takes one of a library enum's named values (`T::NAMES`):
/// `--help` lists them, and the flag parses through the enum's `FromStr`, so the library's
/// settings types need no clap derives.
pub fn named<T>(names: &'static [&'static str]) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: std::str::FromStr<Err = contactplan::model::UnknownName> + Clone + Send + Sync + 'static,
{
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(names).try_map(|s| s.parse::<T>())
}

/// Ctrl-C and SIGTERM: the flag the planner polls, and a wakeup for those who wait (the live
/// view's `--live-wait` and `--live-linger`).
#[derive(Clone)]
pub struct Interrupt {
    /// Set once a signal arrived.
    pub flag: Arc<AtomicBool>,
    /// Notified when a signal arrives.
    pub wakeup: Arc<Wakeup>,
}

impl Interrupt {
    /// Installs the handler (once per process; a second call only returns a new, unconnected
    /// flag, which is fine for the one-command-per-process CLI).
    pub fn install() -> Interrupt {
        let i = Interrupt { flag: Arc::new(AtomicBool::new(false)), wakeup: Wakeup::new() };
        let h = i.clone();
        let _ = ctrlc::set_handler(move || {
            h.flag.store(true, Ordering::SeqCst);
            h.wakeup.notify();
        });
        i
    }

    /// Whether a signal arrived.
    pub fn is_set(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }
}

/// The live-view flags of `plan` and `sample`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct LiveArgs {
    /// Serve the run live to Foxglove (WebSocket) on ADDR, default 127.0.0.1:8765; port 0 picks a
    /// free port. The bound address is printed on stderr.
    #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_name = "ADDR")]
    pub live: Option<String>,
    /// With --live: wait until a client subscribes before starting.
    #[arg(long, requires = "live")]
    pub live_wait: bool,
    /// With --live: after the run, keep serving for S seconds (default: until Ctrl-C).
    #[arg(long, requires = "live", value_name = "S", allow_hyphen_values = true)]
    pub live_linger: Option<f64>,
}

impl LiveArgs {
    /// Checks the live flags (address, linger) before any work.
    pub fn check(&self) -> Result<()> {
        self.addr()?;
        self.linger_duration()?;
        Ok(())
    }

    fn addr(&self) -> Result<Option<SocketAddr>> {
        let Some(text) = &self.live else { return Ok(None) };
        let bad = || anyhow!("--live = \"{text}\": expected HOST:PORT, e.g. 127.0.0.1:8765");
        let addr = text.to_socket_addrs().map_err(|_| bad())?.next().ok_or_else(bad)?;
        Ok(Some(addr))
    }

    fn linger_duration(&self) -> Result<Option<Duration>> {
        match self.live_linger {
            None => Ok(None),
            Some(s) if s.is_finite() && s >= 0.0 => Ok(Some(Duration::from_secs_f64(s))),
            Some(s) => Err(anyhow!(
                "--live-linger = {}: must be a finite number of seconds >= 0",
                super::format::num(s)
            )),
        }
    }

    /// The sinks of a run: the MCAP file at `log` (if any), and a recorder at all when there is
    /// a file or `--live` (the live server starts in [`LiveArgs::start`], once the channels
    /// exist). `None` when there is neither.
    pub fn recorder(&self, log: Option<&Path>) -> Result<Option<Recorder>> {
        self.check()?;
        if log.is_none() && self.live.is_none() {
            return Ok(None);
        }
        let mut rec = Recorder::new();
        if let Some(p) = log {
            rec = rec.write_to(p)?;
        }
        Ok(Some(rec))
    }

    /// With `--live`: starts the live server (after the run's channels are made), prints its
    /// address on stderr, and with `--live-wait` blocks until a client subscribes to a channel
    /// (or Ctrl-C).
    pub fn start(&self, rec: &mut Recorder, interrupt: &Interrupt) -> Result<()> {
        let Some(addr) = self.addr()? else { return Ok(()) };
        rec.serve(addr, interrupt.wakeup.clone())?;
        let bound = rec.live_addr().expect("serving");
        errln!("live view: ws://{bound} (Foxglove: Open connection -> Foxglove WebSocket)");
        if self.live_wait {
            errln!("live view: waiting for a client to subscribe");
            interrupt.wakeup.wait_while(None, || rec.live_subscriptions() == 0 && !interrupt.is_set());
        }
        Ok(())
    }

    /// After the run: keeps the live server serving the final state for `--live-linger` seconds
    /// or until Ctrl-C.
    pub fn linger(&self, rec: &Recorder, interrupt: &Interrupt) -> Result<()> {
        if rec.live_addr().is_none() {
            return Ok(());
        }
        rec.resend_live();
        let linger = self.linger_duration()?;
        match linger {
            Some(d) if d.is_zero() => {}
            Some(d) => {
                errln!(
                    "live view: serving the final state for {} s (Ctrl-C stops)",
                    super::format::num(d.as_secs_f64())
                );
                interrupt.wakeup.wait_while(Some(d), || !interrupt.is_set());
            }
            None => {
                errln!("live view: serving the final state until Ctrl-C");
                interrupt.wakeup.wait_while(None, || !interrupt.is_set());
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_progress_line_fits_80_columns_with_room_for_the_bar() {
        // The widest realistic fields: the longest task, six-digit counts, plan's best distance,
        // an hour's elapsed and remaining time (indicatif prints them as `59m`).
        for what in ["planning", "sampling", "landscape"] {
            let line = PROGRESS_TEMPLATE
                .replace("{prefix}", what)
                .replace("{wide_bar}", "")
                .replace("{pos}", "100000")
                .replace("{len}", "100000")
                .replace("{msg}", &format!("{}, best 1.23e-5", progress_unit(what)))
                .replace("{elapsed}", "59m")
                .replace("{eta}", "59m");
            assert!(line.len() <= 70, "{} columns before the bar: {line}", line.len());
            assert!(line.contains("elapsed") && line.contains("eta"), "{line}");
        }
    }

    #[test]
    fn built_in_task_names_load() {
        for name in Task::BUILTIN_NAMES {
            assert!(Task::builtin(name).is_some(), "{name}");
        }
        let e = load_task(Some(Path::new("planar_pushin"))).unwrap_err().to_string();
        assert!(e.contains("did you mean planar_pushing?"), "{e}");
        let e = load_task(Some(Path::new("cube"))).unwrap_err().to_string();
        assert!(
            e.contains("built-in tasks: planar_pushing, planar_hand") && !e.contains("did you mean"),
            "{e}"
        );
    }
}
