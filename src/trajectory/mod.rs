//! Robot-ready trajectories: a planned path as time-stamped states and commands, written as JSON
//! or CSV and read back.
//!
//! A [`Trajectory`] is what a position-controlled robot consumes: steps `k = 0, 1, ...` at times
//! `t_k = k h`, each with the full state `q`, the contact segment it belongs to, and two flags.
//! `steps[k + 1].u` is the command that takes `steps[k].q` to `steps[k + 1].q` in one exact step of
//! length `h` (or over [`Trajectory::increments`] of them); it is absent on the first step and on
//! regrasp steps. A regrasp step (`regrasp`)
//! moves the robot to a new grasp with the object still, and starts a new segment; `transition`
//! marks steps of a collision-free regrasp motion (lift off, move, close) between two segments.
//! The exact-step property holds bit for bit: [`Trajectory::from_path`] re-simulates every
//! command with the exact step, and [`Trajectory::replay_error`] checks it.
//! [`Trajectory::with_transitions`] (the default export of `plan` and `refine`) replaces every
//! regrasp by a transition motion whose steps all have commands; [`Trajectory::with_teleports`]
//! goes back.
//!
//! JSON: `{"task", "h", "coordinates", "commands", "increments", "steps": [{"t", "q", "u",
//! "segment", "regrasp", "transition"}]}` (`coordinates`/`commands`: the names of `q` and `u`;
//! `increments` only when a command is reached over more than one exact step). CSV: a first
//! line `# contactplan trajectory: task <name>, h <h>` (then `, increments <n>` when more than
//! one), a header `t,segment,regrasp,transition,
//! q_<name>...,u_<name>...`, one row per step, flags 0/1, empty `u` cells where there is no
//! command. Numbers are written in Rust's shortest round-trip form, so both files read back to the
//! same bits.

pub mod executable;
pub mod refine;
pub mod transition;

pub use executable::TransitionCounts;
pub use transition::TransitionSettings;

use crate::dynamics::{Simulator, StepRequest};
use crate::model::Model;
use crate::planner::{Edge, Node, collapse_regrasps};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Whether step `k` of `steps` starts a new segment: a regrasp, or the first step of a transition
/// motion.
pub(crate) fn starts_segment(steps: &[TrajectoryStep], k: usize) -> bool {
    let s = &steps[k];
    s.regrasp || (s.transition && !(k > 0 && steps[k - 1].transition))
}

/// Command `u` from `q` over `n` exact steps ([`crate::dynamics::command_over`]): the state it
/// ends in, or why a step failed.
pub(crate) fn step_command(
    sim: &mut Simulator<'_>,
    q: &[f64],
    u: &[f64],
    n: usize,
) -> Result<Vec<f64>, String> {
    let mut out = crate::dynamics::StepOutput::default();
    crate::dynamics::command_over(sim, q, u, n, &StepRequest::exact(), &mut out)
}

/// One time-stamped step of a [`Trajectory`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryStep {
    /// Time (s): `k h` for step `k`.
    pub t: f64,
    /// Full state (object then robot coordinates).
    pub q: Vec<f64>,
    /// The robot command (joint position targets) that takes the previous step's `q` to this
    /// one in one exact step; `None` on the first step and on regrasp steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u: Option<Vec<f64>>,
    /// Contact segment index: 0 from the start, + 1 at every regrasp and at the first step of
    /// every transition motion.
    pub segment: usize,
    /// This step is a regrasp: the robot is placed at a new grasp, the object does not move.
    pub regrasp: bool,
    /// This step is part of a regrasp transition motion (lift off, move, close).
    pub transition: bool,
}

/// A time-stamped trajectory of states and commands (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// Task name.
    pub task: String,
    /// Time step (s), > 0.
    pub h: f64,
    /// Names of the coordinates of `q`.
    pub coordinates: Vec<String>,
    /// Names of the commanded (robot) coordinates of `u`.
    pub commands: Vec<String>,
    /// Exact steps of `h` per contact step, >= 1: each command is reached over this many, step
    /// `k` of `n` commanding `q_a + k / n (u - q_a)` (`[planner] increments`; transition steps are
    /// always one exact step). 1 when absent.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub increments: usize,
    /// The steps, in time order.
    pub steps: Vec<TrajectoryStep>,
}

fn one() -> usize {
    1
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

/// Why a trajectory could not be made from a path.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// The path is empty or does not start at a root.
    #[error("the path is empty or does not start at the tree's root")]
    BadPath,
    /// The exact step of a command failed (status or input error) while re-simulating.
    #[error("step {step}: the exact step of the command failed ({reason})")]
    Step {
        /// Step index in the trajectory.
        step: usize,
        /// Status or error.
        reason: String,
    },
}

impl Trajectory {
    /// The trajectory of a planner path (`path`: node indices from the root, as
    /// [`crate::planner::PlanResult::path`]). Consecutive regrasps at one object pose are
    /// collapsed into the last. Commands are re-simulated with the exact step from the first
    /// state. A regrasp node with a transition motion ([`Node::motion`], the planner's checked
    /// regrasps) becomes that motion, its commands re-simulated too and its steps flagged
    /// `transition`; one without becomes a teleport (a `regrasp` step: the re-simulated object
    /// pose with the node's robot configuration). With exact rollouts in the planner this
    /// reproduces the tree's states bit for bit, with smoothed rollouts it gives the
    /// exact-dynamics states of the same commands.
    pub fn from_path(
        sim: &mut Simulator<'_>,
        nodes: &[Node],
        path: &[usize],
        increments: usize,
    ) -> Result<Trajectory, TrajectoryError> {
        let model = sim.model();
        let h = sim.settings().h;
        let no = model.n_u_obj;
        let reported = collapse_regrasps(nodes, path, no);
        let Some(&first) = reported.first() else { return Err(TrajectoryError::BadPath) };
        if !matches!(nodes[first].edge, Edge::Root) {
            return Err(TrajectoryError::BadPath);
        }
        let step = |q, u, transition| TrajectoryStep { t: 0.0, q, u, segment: 0, regrasp: false, transition };
        let mut steps = vec![step(nodes[first].q.clone(), None, false)];
        let exact = |sim: &mut Simulator<'_>, prev: &[f64], u: &[f64], n: usize, k: usize| {
            step_command(sim, prev, u, n).map_err(|reason| TrajectoryError::Step { step: k, reason })
        };
        for &i in reported.iter().skip(1) {
            let prev = steps.last().expect("the first step").q.clone();
            match &nodes[i].edge {
                Edge::Command(u) => {
                    let q = exact(sim, &prev, u, increments, steps.len())?;
                    steps.push(step(q, Some(u.clone()), false));
                }
                Edge::Regrasp | Edge::Root if !nodes[i].motion.is_empty() => {
                    let mut q = prev;
                    for (_, u) in &nodes[i].motion {
                        q = exact(sim, &q, u, 1, steps.len())?;
                        steps.push(step(q.clone(), Some(u.clone()), true));
                    }
                }
                Edge::Regrasp | Edge::Root => {
                    let mut q = nodes[i].q.clone();
                    q[..no].copy_from_slice(&prev[..no]);
                    steps.push(TrajectoryStep { regrasp: true, ..step(q, None, false) });
                }
            }
        }
        executable::renumber(&mut steps, h);
        Ok(Trajectory {
            task: model.name.clone(),
            h,
            coordinates: model.coordinate_names(),
            commands: command_names(model),
            increments,
            steps,
        })
    }

    /// Exact steps per command of step `s`: [`Trajectory::increments`], one on transition steps.
    pub fn increments_of(&self, s: &TrajectoryStep) -> usize {
        if s.transition { 1 } else { self.increments }
    }

    /// The commands of each segment, in order (index = segment).
    pub fn segment_commands(&self) -> Vec<Vec<Vec<f64>>> {
        let mut out: Vec<Vec<Vec<f64>>> = Vec::new();
        for s in &self.steps {
            if out.len() <= s.segment {
                out.resize(s.segment + 1, Vec::new());
            }
            if let Some(u) = &s.u {
                out[s.segment].push(u.clone());
            }
        }
        out
    }

    /// The largest absolute difference between a step's `q` and the exact step of its command
    /// from the previous step's `q` (0 when the trajectory replays bit for bit; infinite when a
    /// step fails or a regrasp moves the object).
    pub fn replay_error(&self, sim: &mut Simulator<'_>) -> f64 {
        let no = sim.model().n_u_obj;
        let mut worst: f64 = 0.0;
        for w in self.steps.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            match &b.u {
                Some(u) => match step_command(sim, &a.q, u, self.increments_of(b)) {
                    Ok(q) => {
                        for (x, y) in q.iter().zip(&b.q) {
                            worst = worst.max((x - y).abs());
                        }
                    }
                    _ => return f64::INFINITY,
                },
                None => {
                    if a.q[..no] != b.q[..no] {
                        return f64::INFINITY;
                    }
                }
            }
        }
        worst
    }

    /// Checks the trajectory against `model`: names, lengths, times `k h`, finite numbers,
    /// segments that start at 0 and grow by one at each regrasp. Errors name the step and field.
    pub fn validate(&self, model: &Model) -> Result<(), String> {
        let names = model.coordinate_names();
        if self.coordinates != names {
            return Err(format!("coordinates = {:?}: the task's are {names:?}", self.coordinates));
        }
        let commands = command_names(model);
        if self.commands != commands {
            return Err(format!("commands = {:?}: the task's are {commands:?}", self.commands));
        }
        if !(self.h.is_finite() && self.h > 0.0) {
            return Err(format!("h = {}: must be finite and > 0", self.h));
        }
        if self.steps.is_empty() {
            return Err("steps = []: a trajectory has at least its start".into());
        }
        let mut segment = 0;
        for (k, s) in self.steps.iter().enumerate() {
            let at = |f: &str| format!("steps[{k}].{f}");
            if s.q.len() != model.n_q || s.q.iter().any(|x| !x.is_finite()) {
                return Err(format!("{}: expected {} finite values, got {:?}", at("q"), model.n_q, s.q));
            }
            let t = k as f64 * self.h;
            if (s.t - t).abs() > 1e-9 * t.max(1.0) {
                return Err(format!("{} = {}: expected k h = {t}", at("t"), s.t));
            }
            if let Some(u) = &s.u {
                if k == 0 || s.regrasp {
                    return Err(format!("{}: no command on the first step or a regrasp", at("u")));
                }
                if u.len() != model.n_a || u.iter().any(|x| !x.is_finite()) {
                    return Err(format!("{}: expected {} finite values, got {u:?}", at("u"), model.n_a));
                }
            }
            if starts_segment(&self.steps, k) {
                segment += 1;
            }
            if s.segment != segment {
                return Err(format!("{} = {}: expected {segment}", at("segment"), s.segment));
            }
        }
        Ok(())
    }

    /// Writes the trajectory as JSON (`.json`) or CSV (any other extension, normally `.csv`).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let text = if is_json(path) {
            serde_json::to_string_pretty(self).map_err(std::io::Error::other)? + "\n"
        } else {
            self.to_csv()
        };
        std::fs::write(path, text)
    }

    /// Reads a trajectory written by [`Trajectory::write`] (JSON or CSV by the extension).
    pub fn read(path: &Path) -> Result<Trajectory, String> {
        let text =
            std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let r = if is_json(path) {
            serde_json::from_str(&text).map_err(|e| e.to_string())
        } else {
            Self::from_csv(&text)
        };
        r.map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The CSV text (see the module documentation).
    pub fn to_csv(&self) -> String {
        let mut s = format!("# contactplan trajectory: task {}, h {}", self.task, self.h);
        if self.increments != 1 {
            s += &format!(", increments {}", self.increments);
        }
        s.push('\n');
        let mut header = vec!["t".to_string(), "segment".into(), "regrasp".into(), "transition".into()];
        header.extend(self.coordinates.iter().map(|n| format!("q_{n}")));
        header.extend(self.commands.iter().map(|n| format!("u_{n}")));
        s += &header.join(",");
        s.push('\n');
        for st in &self.steps {
            let mut row = vec![
                st.t.to_string(),
                st.segment.to_string(),
                u8::from(st.regrasp).to_string(),
                u8::from(st.transition).to_string(),
            ];
            row.extend(st.q.iter().map(|x| x.to_string()));
            match &st.u {
                Some(u) => row.extend(u.iter().map(|x| x.to_string())),
                None => row.extend(std::iter::repeat_n(String::new(), self.commands.len())),
            }
            s += &row.join(",");
            s.push('\n');
        }
        s
    }

    /// Parses the CSV text of [`Trajectory::to_csv`]; errors name the line and column.
    pub fn from_csv(text: &str) -> Result<Trajectory, String> {
        let mut lines = text.lines().enumerate();
        let (_, first) = lines.next().ok_or("empty file")?;
        let rest = first
            .strip_prefix("# contactplan trajectory: task ")
            .ok_or("line 1: expected `# contactplan trajectory: task <name>, h <h>`")?;
        let (rest, increments) = match rest.rsplit_once(", increments ") {
            Some((r, n)) => {
                let n: usize =
                    n.trim().parse().map_err(|_| format!("line 1: increments = {n:?} is not a count"))?;
                (r, n)
            }
            None => (rest, 1),
        };
        let (task, h) = rest.rsplit_once(", h ").ok_or("line 1: expected `, h <h>` after the task name")?;
        let h: f64 = h.trim().parse().map_err(|_| format!("line 1: h = {h:?} is not a number"))?;
        let (_, header) = lines.next().ok_or("line 2: missing header")?;
        let cols: Vec<&str> = header.split(',').collect();
        if cols.len() < 4 || cols[..4] != ["t", "segment", "regrasp", "transition"] {
            return Err("line 2: the header must start with t,segment,regrasp,transition".into());
        }
        let coordinates: Vec<String> =
            cols[4..].iter().filter_map(|c| c.strip_prefix("q_")).map(str::to_string).collect();
        let commands: Vec<String> =
            cols[4..].iter().filter_map(|c| c.strip_prefix("u_")).map(str::to_string).collect();
        if 4 + coordinates.len() + commands.len() != cols.len() {
            return Err("line 2: every column after the first four is q_<name> or u_<name>".into());
        }
        let (nq, nu) = (coordinates.len(), commands.len());
        let mut steps = Vec::new();
        for (i, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != cols.len() {
                return Err(format!("line {}: {} cells, the header has {}", i + 1, cells.len(), cols.len()));
            }
            let num = |c: usize| -> Result<f64, String> {
                cells[c].parse().map_err(|_| {
                    format!("line {}, column {}: {:?} is not a number", i + 1, cols[c], cells[c])
                })
            };
            let flag = |c: usize| -> Result<bool, String> {
                match cells[c] {
                    "0" => Ok(false),
                    "1" => Ok(true),
                    v => Err(format!("line {}, column {}: {v:?}: expected 0 or 1", i + 1, cols[c])),
                }
            };
            let segment = cells[1]
                .parse()
                .map_err(|_| format!("line {}, column segment: {:?} is not a count", i + 1, cells[1]))?;
            let q = (4..4 + nq).map(num).collect::<Result<Vec<_>, _>>()?;
            let u = if cells[4 + nq..].iter().all(|c| c.is_empty()) {
                None
            } else {
                Some((4 + nq..4 + nq + nu).map(num).collect::<Result<Vec<_>, _>>()?)
            };
            steps.push(TrajectoryStep { t: num(0)?, q, u, segment, regrasp: flag(2)?, transition: flag(3)? });
        }
        Ok(Trajectory { task: task.to_string(), h, coordinates, commands, increments, steps })
    }
}

/// The names of the commanded coordinates (the robot joints, in `q_a` order).
fn command_names(model: &Model) -> Vec<String> {
    model.robot_joints().iter().map(|j| j.name.clone()).collect()
}

fn is_json(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"))
}
