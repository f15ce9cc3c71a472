//! Executable trajectories: every regrasp of a trajectory (a teleport: the robot placed at a new
//! grasp with the object still) replaced by a transition motion ([`super::transition`]: lift off,
//! collision-free move, close), every step an exact step within the command cap, and back.
//!
//! A transition's closing step may nudge the object, so the contact commands after it are
//! re-simulated with the exact step from where the transition left the state: the result replays
//! bit for bit. A regrasp with no such motion (or whose contact commands then fail to step) stays
//! a teleport, with the object where the re-simulated state has it, and is counted.

use super::transition::TransitionSettings;
use super::{Trajectory, TrajectoryError, TrajectoryStep, starts_segment};
use crate::dynamics::Simulator;
use rand::Rng;

/// What [`Trajectory::with_transitions`] did with the regrasps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransitionCounts {
    /// Regrasps replaced by a transition motion (motions the input already had are not counted).
    pub inserted: usize,
    /// Regrasps kept as teleports: no transition motion was found from the state reached, or the
    /// contact commands after it failed to step from where it ended.
    pub teleports: usize,
    /// Steps of the inserted transition motions.
    pub steps: usize,
}

/// A teleport regrasp to the robot configuration of `s` with the object of `current`.
fn teleported(s: &TrajectoryStep, current: &[f64], no: usize) -> TrajectoryStep {
    let mut q = s.q.clone();
    q[..no].copy_from_slice(&current[..no]);
    TrajectoryStep { t: 0.0, q, u: None, segment: 0, regrasp: true, transition: false }
}

/// Whether step `s` is a teleport (a regrasp without a command).
fn teleport(s: &TrajectoryStep) -> bool {
    s.regrasp && s.u.is_none()
}

/// The commands of `run` (steps of the input from index `first`) re-simulated from `from`, each
/// over the exact steps `traj` gives it ([`Trajectory::increments_of`]), each step keeping its
/// flags.
fn resimulate(
    sim: &mut Simulator<'_>,
    from: &[f64],
    run: &[TrajectoryStep],
    first: usize,
    traj: &Trajectory,
) -> Result<Vec<TrajectoryStep>, TrajectoryError> {
    let mut q = from.to_vec();
    let mut out = Vec::with_capacity(run.len());
    for (k, s) in run.iter().enumerate() {
        let fail = |reason: String| TrajectoryError::Step { step: first + k, reason };
        let u = s.u.as_ref().ok_or_else(|| fail("no command on a step that is not a regrasp".into()))?;
        q = super::step_command(sim, &q, u, traj.increments_of(s)).map_err(fail)?;
        out.push(TrajectoryStep { q: q.clone(), ..s.clone() });
    }
    Ok(out)
}

/// Times `k h` and segment numbers by [`Trajectory::validate`]'s rule: + 1 at every regrasp and at
/// the first step of every transition motion.
pub(super) fn renumber(steps: &mut [TrajectoryStep], h: f64) {
    let starts: Vec<bool> = (0..steps.len()).map(|k| k > 0 && starts_segment(steps, k)).collect();
    let mut segment = 0;
    for (k, s) in steps.iter_mut().enumerate() {
        if starts[k] {
            segment += 1;
        }
        s.t = k as f64 * h;
        s.segment = segment;
    }
}

impl Trajectory {
    /// This trajectory with every teleport regrasp replaced by a transition motion from the state
    /// reached to the regrasp's robot configuration (`s`; `rng` draws its intermediate
    /// configurations), its steps flagged `transition` and starting a new segment; the contact
    /// commands after each are re-simulated from where it ended. A regrasp without a transition is
    /// kept as a teleport (see the module documentation) and counted. Steps already flagged
    /// `transition` (the refinement's stall regrasps) are re-simulated like contact steps.
    /// Errors: a command that fails to step even after a teleport (`step`: the input's index).
    pub fn with_transitions(
        &self,
        sim: &mut Simulator<'_>,
        s: &TransitionSettings,
        rng: &mut impl Rng,
    ) -> Result<(Trajectory, TransitionCounts), TrajectoryError> {
        let no = sim.model().n_u_obj;
        let limits = sim.model().robot_limits();
        let n = self.steps.len();
        let Some(first) = self.steps.first() else { return Err(TrajectoryError::BadPath) };
        let mut steps = vec![first.clone()];
        let mut counts = TransitionCounts::default();
        let mut k = 1;
        while k < n {
            // A run: an optional teleport at `k`, then the command steps up to the next teleport.
            let regrasp = teleport(&self.steps[k]);
            let start = k + usize::from(regrasp);
            let end = (start..n).find(|&j| teleport(&self.steps[j])).unwrap_or(n);
            let run = &self.steps[start..end];
            let current = steps.last().expect("the first step").q.clone();
            if !regrasp {
                steps.extend(resimulate(sim, &current, run, start, self)?);
                k = end;
                continue;
            }
            let qa = &self.steps[k].q[no..];
            let moved =
                s.regrasp(sim, &limits, &current, rng, |_, _| Some(qa.to_vec())).ok().and_then(|moves| {
                    let reached = &moves.last()?.0;
                    let rest = resimulate(sim, reached, run, start, self).ok()?;
                    Some((moves, rest))
                });
            match moved {
                Some((moves, rest)) => {
                    counts.inserted += 1;
                    counts.steps += moves.len();
                    steps.extend(moves.into_iter().map(|(q, u)| TrajectoryStep {
                        t: 0.0,
                        q,
                        u: Some(u),
                        segment: 0,
                        regrasp: false,
                        transition: true,
                    }));
                    steps.extend(rest);
                }
                None => {
                    counts.teleports += 1;
                    let mut q = self.steps[k].q.clone();
                    q[..no].copy_from_slice(&current[..no]);
                    steps.push(TrajectoryStep { q: q.clone(), ..self.steps[k].clone() });
                    steps.extend(resimulate(sim, &q, run, start, self)?);
                }
            }
            k = end;
        }
        renumber(&mut steps, self.h);
        Ok((Trajectory { steps, ..self.clone_header() }, counts))
    }

    /// This trajectory with every transition motion replaced by a teleport regrasp and its closing:
    /// the robot placed where the motion has it at its last step that leaves the object still (to
    /// 1e-9 per coordinate, the transition's rule; the object where it was before the motion),
    /// then the motion's remaining commands (the closing) as the segment's first contact steps, so
    /// that the object is nudged as the motion nudges it and the states after it are the
    /// motion's (to the object's drift during the motion, at most 1e-9 per coordinate, none
    /// without gravity). The commands after it are re-simulated with the exact step (the raw export
    /// of a trajectory with transitions, what the refinement splits into contact segments).
    /// Errors: a command that fails to step (`step`: the input's index).
    pub fn with_teleports(&self, sim: &mut Simulator<'_>) -> Result<Trajectory, TrajectoryError> {
        let no = sim.model().n_u_obj;
        let n = self.steps.len();
        let Some(first) = self.steps.first() else { return Err(TrajectoryError::BadPath) };
        let mut steps = vec![first.clone()];
        let mut k = 1;
        while k < n {
            let current = steps.last().expect("the first step").q.clone();
            let s = &self.steps[k];
            if !s.transition {
                if teleport(s) {
                    steps.push(teleported(s, &current, no));
                } else {
                    steps.extend(resimulate(sim, &current, std::slice::from_ref(s), k, self)?);
                }
                k += 1;
                continue;
            }
            // A motion `k..end`: still up to `still` (included), then its closing.
            let end = (k..n).find(|&j| !self.steps[j].transition).unwrap_or(n);
            let x = &current[..no];
            let still = (k..end)
                .take_while(|&j| self.steps[j].q[..no].iter().zip(x).all(|(a, b)| (a - b).abs() <= 1e-9))
                .last()
                .unwrap_or(k);
            steps.push(teleported(&self.steps[still], &current, no));
            let closing: Vec<TrajectoryStep> = self.steps[still + 1..end]
                .iter()
                .map(|s| TrajectoryStep { transition: false, ..s.clone() })
                .collect();
            let from = steps.last().expect("the teleport").q.clone();
            steps.extend(resimulate(sim, &from, &closing, still + 1, self)?);
            k = end;
        }
        renumber(&mut steps, self.h);
        Ok(Trajectory { steps, ..self.clone_header() })
    }

    /// The transition motions of the trajectory and their steps.
    pub fn transition_motions(&self) -> (usize, usize) {
        let steps = &self.steps;
        let motions = (0..steps.len()).filter(|&k| steps[k].transition && starts_segment(steps, k)).count();
        (motions, steps.iter().filter(|s| s.transition).count())
    }

    /// Whether the trajectory has a teleport regrasp (a regrasp step without a command).
    pub fn has_teleports(&self) -> bool {
        self.steps.iter().any(teleport)
    }

    /// The task, time step and names, without steps.
    fn clone_header(&self) -> Trajectory {
        Trajectory {
            task: self.task.clone(),
            h: self.h,
            coordinates: self.coordinates.clone(),
            commands: self.commands.clone(),
            increments: self.increments,
            steps: Vec::new(),
        }
    }
}
