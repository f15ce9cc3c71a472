//! Regrasp transitions as feasible motions: the robot lifts off the object, moves clear of it to
//! the new configuration's pre-grasp, and closes, every waypoint checked with the signed
//! distances and every step an exact step (so the motion replays bit for bit).
//!
//! Lift-off and pre-grasp follow the robot-object signed distances uphill (the gradient over the
//! robot coordinates of their sum capped at `clearance` each, by central differences of the
//! model's own signed distances, so that every finger of a grasp lifts at once) in steps of at
//! most `u_max` per coordinate until the robot is `clearance` from the object; the move between
//! them is a straight line in joint space, in steps of at most `u_max`, or two such lines through
//! an intermediate configuration drawn within the joint limits when the straight one would touch
//! the object (each line checked at a quarter of a step). The closing goes from the last
//! pre-grasp waypoint to the grasp in `closing_steps` equal steps: one long step would linearize
//! the signed distances far from the contact and shove the object (measured on the planar hand,
//! seed 1, 215 regrasps: a median 16 mm or mrad and up to 0.15 in one step, none at the median and
//! at most 0.03 in 4). Every waypoint before the closing keeps `clearance` from the object and no
//! pair penetrates by more than the planner's start tolerance; the object must not move before
//! the closing (after a release, by more than [`SETTLED`] in a step).
//!
//! An elastic object held bent springs back when the robot lets go (the rope: a hinge bent by 1
//! rad pushes with 0.4 N at a link's end, twice what the table's friction holds). With
//! `settle_steps > 0` ([`TransitionSettings::released`]) a regrasp first releases the object: the
//! robot lifts off with the object free to move, holds still until the object comes to rest (a
//! step that moves no object coordinate by more than [`SETTLED`]), and the new grasp is chosen for,
//! and reached around, the object where it came to rest. With `settle_steps = 0` (the default) a
//! transition is refused as soon as the object moves before the closing.

use crate::dynamics::Simulator;
use crate::sampler::Admissible;
use rand::{Rng, RngExt};

/// The caps and tolerances of a transition motion: those of the refinement's stall regrasps
/// ([`TransitionSettings::of_task`]), which the planner's regrasp check and the executable export
/// share.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransitionSettings {
    /// Cap on `|u - q_a|` per robot coordinate and step (m or rad per step of length `h`), > 0.
    pub u_max: f64,
    /// Distance (m) the robot keeps from the object from lift-off to closing, > 0.
    pub clearance: f64,
    /// Penetration (m, >= 0) allowed at any waypoint of the motion.
    pub penetration: f64,
    /// Motions tried, each with new intermediate configurations, before there is none, >= 1 (one
    /// try's [`MAX_VIA_DRAWS`] draws find a way around the box of planar pushing about 60% of
    /// the times there is one).
    pub attempts: usize,
    /// Equal steps of the closing, from the last pre-grasp waypoint to the grasp, >= 1
    /// (`[refine] closing_steps`, default [`CLOSING_STEPS`]).
    pub closing_steps: usize,
    /// Steps of `h` the object may take to come to rest after the robot releases it, >= 0
    /// (`[refine] settle_steps`): 0 refuses a transition whose lift-off moves the object.
    pub settle_steps: usize,
}

impl TransitionSettings {
    /// The settings of `task`'s stall regrasps: the refinement's command cap (`[refine]
    /// max_speed h`, else `[trajopt] u_max`), `[refine] clearance` and `closing_steps`, and
    /// `[planner] start_penetration`.
    pub fn of_task(task: &crate::task::Task) -> Self {
        TransitionSettings {
            u_max: task.refine.max_speed.map_or(task.trajopt.u_max, |v| v * task.dynamics.h),
            clearance: task.refine.clearance,
            penetration: task.planner.start_penetration,
            attempts: TRANSITION_ATTEMPTS,
            closing_steps: task.refine.closing_steps,
            settle_steps: task.refine.settle_steps,
        }
    }

    /// Checks every field's range (field names `transition.<field>`).
    pub fn validate(&self) -> Result<(), crate::model::FieldError> {
        crate::model::check_positive("transition.u_max", self.u_max)?;
        crate::model::check_positive("transition.clearance", self.clearance)?;
        crate::model::check_nonnegative("transition.penetration", self.penetration)?;
        if self.attempts == 0 {
            return Err(crate::model::FieldError::new("transition.attempts", self.attempts, "must be >= 1"));
        }
        if self.closing_steps == 0 {
            return Err(crate::model::FieldError::new(
                "transition.closing_steps",
                self.closing_steps,
                "must be >= 1",
            ));
        }
        Ok(())
    }

    /// The state a regrasp starts its transition from, and the motion to it: with settling
    /// (`settle_steps` above 0), `from` after the release (the robot lifts off to `clearance`
    /// with the object free to move, then holds still until the object comes to rest; again
    /// while it came to rest within `clearance` of the robot, up to 3 times; `None` when it does
    /// not come to rest); otherwise `from` itself and no motion.
    pub fn released(
        &self,
        sim: &mut Simulator<'_>,
        limits: &[[f64; 2]],
        from: &[f64],
    ) -> Option<(Vec<f64>, Moves)> {
        if self.settle_steps == 0 {
            return Some((from.to_vec(), Vec::new()));
        }
        let moves = release(sim, limits, self, from)?;
        let end = moves.last().map_or_else(|| from.to_vec(), |(q, _)| q.clone());
        Some((end, moves))
    }

    /// A regrasp from the state `from` with its motion: [`Self::released`], then `grasp` (given
    /// the released state and `rng`) chooses the new robot configuration and
    /// [`Self::transition`] reaches it. The whole motion (release first), or why there is none.
    pub fn regrasp<R: Rng>(
        &self,
        sim: &mut Simulator<'_>,
        limits: &[[f64; 2]],
        from: &[f64],
        rng: &mut R,
        grasp: impl FnOnce(&[f64], &mut R) -> Option<Vec<f64>>,
    ) -> Result<Moves, Refused> {
        let (start, mut moves) = self.released(sim, limits, from).ok_or(Refused::Motion)?;
        let qa = grasp(&start, rng).ok_or(Refused::Grasp)?;
        moves.extend(self.transition(sim, limits, &start, &qa, rng).ok_or(Refused::Motion)?);
        Ok(moves)
    }

    /// [`transition`] with these settings, tried up to `attempts` times.
    pub fn transition(
        &self,
        sim: &mut Simulator<'_>,
        limits: &[[f64; 2]],
        from: &[f64],
        qa_new: &[f64],
        rng: &mut impl Rng,
    ) -> Option<Vec<(Vec<f64>, Vec<f64>)>> {
        (0..self.attempts.max(1)).find_map(|_| transition(sim, limits, self, from, qa_new, rng))
    }
}

/// The states after each exact step of a motion, with the step's command.
pub type Moves = Vec<(Vec<f64>, Vec<f64>)>;

/// Why [`TransitionSettings::regrasp`] found no regrasp.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refused {
    /// The grasp chooser found no configuration.
    Grasp,
    /// No release or transition motion reaches it.
    Motion,
}

/// Largest change (m or rad) of any object coordinate in one step at which a released object
/// counts as at rest.
pub const SETTLED: f64 = 1e-6;
/// Lift-offs tried by [`release`] (a second one when the object came to rest closer than the
/// clearance to the robot).
const RELEASE_ROUNDS: usize = 3;

/// Transition motions tried by [`TransitionSettings::of_task`]'s settings.
pub const TRANSITION_ATTEMPTS: usize = 8;
/// The default of `[refine] closing_steps`. Regrasp ablation, goal regrasps, 20 seeds: the
/// planar hand (3000 nodes) reaches 12, 13-15 and 14 goals with 1, 4 and 8 steps, the Allegro
/// hand (1000 nodes) 13, 10 and 11: within the RRT's seed-to-seed spread, but the planar hand's
/// closing shoves the free ball by a median 16 mm in one step and not at all in 4.
pub const CLOSING_STEPS: usize = 4;
/// Longest lift-off or pre-grasp, in steps.
const MAX_RETREAT_STEPS: usize = 30;
/// Times a step that moves the object before the closing step is halved before the transition
/// gives up.
const MAX_SPLITS: usize = 3;
/// Intermediate configurations drawn before a transition gives up.
pub const MAX_VIA_DRAWS: usize = 200;

/// Waypoints from `qa` (excluded) uphill in the robot-object distance until it is at least
/// `clearance`; `None` when it does not get there.
fn retreat(
    adm: &mut Admissible<'_>,
    x: &[f64],
    qa: &[f64],
    step: f64,
    clearance: f64,
) -> Option<Vec<Vec<f64>>> {
    let limits = adm.bounds.clone();
    let mut q = qa.to_vec();
    let mut out = Vec::new();
    let h = 1e-6;
    for _ in 0..MAX_RETREAT_STEPS {
        let phi = adm.movable_object_phi(x, &q);
        if phi >= clearance {
            return Some(out);
        }
        // Uphill in the sum of the robot-object distances capped at `clearance`: every robot
        // geometry closer than that moves away at once (the smallest distance alone would move
        // one finger of a grasp per step, the others still touching).
        let mut capped = |q: &[f64]| adm.movable_object_phis(x, q).map(|p| p.min(clearance)).sum::<f64>();
        let mut g = vec![0.0; q.len()];
        for j in 0..q.len() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let (fp, fm) = (capped(&qp), capped(&qm));
            g[j] = if fp.is_finite() && fm.is_finite() { (fp - fm) / (2.0 * h) } else { 0.0 };
        }
        let gmax = g.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if gmax < 1e-12 {
            return None;
        }
        for ((qj, gj), l) in q.iter_mut().zip(&g).zip(&limits) {
            *qj = (*qj + step * gj / gmax).clamp(l[0], l[1]);
        }
        out.push(q.clone());
    }
    None
}

/// The release of the object from the state `from`: the robot lifts off to `clearance` (the
/// object free to move, every step an exact step), then holds still until the object comes to
/// rest within `settle_steps` steps (the step that finds it at rest is not kept), again while the
/// object came to rest within `clearance` of the robot, up to [`RELEASE_ROUNDS`] times. `None`
/// when it does not come to rest away from the robot or a step fails.
fn release(
    sim: &mut Simulator<'_>,
    limits: &[[f64; 2]],
    s: &TransitionSettings,
    from: &[f64],
) -> Option<Moves> {
    let model = sim.model();
    let no = model.n_u_obj;
    let mut adm = Admissible::new(model, limits.to_vec(), 0.0);
    let mut q = from.to_vec();
    let mut out = Vec::new();
    for _ in 0..RELEASE_ROUNDS {
        let lift = retreat(&mut adm, &q[..no], &q[no..], s.u_max, s.clearance)?;
        let hold = lift.last().cloned().unwrap_or_else(|| q[no..].to_vec());
        for w in lift {
            let u = toward(&q[no..], &w, s.u_max);
            q = exact_step(sim, &q, &u)?;
            out.push((q.clone(), u));
        }
        let mut at_rest = false;
        for _ in 0..=s.settle_steps {
            let u = toward(&q[no..], &hold, s.u_max);
            let next = exact_step(sim, &q, &u)?;
            if farthest(&next, &q) <= SETTLED {
                at_rest = true;
                break;
            }
            q = next;
            out.push((q.clone(), u));
        }
        if !at_rest {
            return None;
        }
        if adm.movable_object_phi(&q[..no], &q[no..]) >= s.clearance {
            return Some(out);
        }
    }
    None
}

/// The command towards the waypoint `w` from the robot configuration `q_a`: `w` itself when it is
/// within `u_max` of `q_a` in every coordinate (up to rounding), else the step of `u_max` towards it (a robot held
/// back from its last waypoint, by the other finger or a springing object, stays within the cap).
fn toward(q_a: &[f64], w: &[f64], u_max: f64) -> Vec<f64> {
    if farthest(q_a, w) <= u_max * (1.0 + 1e-12) {
        return w.to_vec();
    }
    q_a.iter().zip(w).map(|(a, b)| a + (b - a).clamp(-u_max, u_max)).collect()
}

/// The state after one exact step from `q` with command `u`; `None` when it fails or is not
/// finite.
fn exact_step(sim: &mut Simulator<'_>, q: &[f64], u: &[f64]) -> Option<Vec<f64>> {
    super::step_command(sim, q, u, 1).ok().filter(|next| next.iter().all(|v| v.is_finite()))
}

/// The largest coordinate difference between `a` and `b`.
fn farthest(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Joint-space waypoints from `a` (excluded) to `b` (included), each coordinate changing by at
/// most `step` per waypoint.
fn line(a: &[f64], b: &[f64], step: f64) -> Vec<Vec<f64>> {
    let n = (farthest(a, b) / step).ceil().max(1.0) as usize;
    (1..=n).map(|k| a.iter().zip(b).map(|(x, y)| x + (y - x) * k as f64 / n as f64).collect()).collect()
}

/// The transition (one attempt, with the caps and tolerances of `s`) from the state `from` to the
/// robot configuration `qa_new` with the object where it is: the states after each step and the
/// commands (`(q, u)` pairs, the last one at the new grasp), or `None` when no collision-free
/// motion of this form exists.
pub fn transition(
    sim: &mut Simulator<'_>,
    limits: &[[f64; 2]],
    s: &TransitionSettings,
    from: &[f64],
    qa_new: &[f64],
    rng: &mut impl Rng,
) -> Option<Vec<(Vec<f64>, Vec<f64>)>> {
    let (u_max, clearance, penetration) = (s.u_max, s.clearance, s.penetration);
    let model = sim.model();
    let no = model.n_u_obj;
    let x = &from[..no];
    let mut adm = Admissible::new(model, limits.to_vec(), 0.0);
    let lift = retreat(&mut adm, x, &from[no..], u_max, clearance)?;
    let mut pre = retreat(&mut adm, x, qa_new, u_max, clearance)?;
    let lifted = lift.last().cloned().unwrap_or_else(|| from[no..].to_vec());
    let pre_grasp = pre.last().cloned().unwrap_or_else(|| qa_new.to_vec());
    // The move: a straight line in joint space when it stays clear (checked at a quarter of a
    // step), else through one intermediate configuration drawn within the limits.
    let clear = |adm: &mut Admissible<'_>, a: &[f64], b: &[f64]| {
        line(a, b, 0.25 * u_max)
            .iter()
            .all(|w| adm.movable_object_phi(x, w) >= clearance && adm.min_phi(x, w) >= -penetration - 1e-12)
    };
    let mut waypoints = lift;
    if clear(&mut adm, &lifted, &pre_grasp) {
        waypoints.extend(line(&lifted, &pre_grasp, u_max));
    } else {
        let via = (0..MAX_VIA_DRAWS).find_map(|_| {
            let v: Vec<f64> = limits.iter().map(|l| rng.random_range(l[0]..=l[1])).collect();
            (clear(&mut adm, &lifted, &v) && clear(&mut adm, &v, &pre_grasp)).then_some(v)
        })?;
        waypoints.extend(line(&lifted, &via, u_max));
        waypoints.extend(line(&via, &pre_grasp, u_max));
    }
    pre.reverse();
    let approach: Vec<Vec<f64>> = pre.into_iter().skip(1).collect();
    waypoints.extend(approach);
    // The closing: from the last approach waypoint to the grasp in `closing_steps` equal steps
    // (waypoints from `last` on).
    let last = waypoints.len();
    let near = waypoints.last().cloned().unwrap_or_else(|| from[no..].to_vec());
    let far = farthest(&near, qa_new);
    waypoints.extend(line(&near, qa_new, (far / s.closing_steps.max(1) as f64).max(1e-12)));
    // Collision-free until the closing waypoints.
    for (k, w) in waypoints.iter().enumerate() {
        if k < last && adm.movable_object_phi(x, w) < 0.5 * clearance {
            return None;
        }
        if adm.min_phi(x, w) < -penetration - 1e-12 {
            return None;
        }
    }
    // The exact step linearizes the signed distances at its start, so a long step that passes
    // close to the object can push it although no waypoint touches it: such a step is split in
    // halves (in joint space, from where the robot is), up to MAX_SPLITS times.
    let mut q = from.to_vec();
    let mut out = Vec::with_capacity(waypoints.len());
    let mut pending: std::collections::VecDeque<(Vec<f64>, usize, bool)> =
        waypoints.into_iter().enumerate().map(|(k, w)| (w, 0, k >= last)).collect();
    while let Some((w, splits, closing)) = pending.pop_front() {
        let u = toward(&q[no..], &w, u_max);
        let next = exact_step(sim, &q, &u)?;
        // Still: within 1e-9 of where the motion started, or, when the object was let settle,
        // within SETTLED of where the step started (a resting object's exact step creeps by
        // the solver's tolerance: 3e-7 m per step on the rope).
        let (reference, still) = if s.settle_steps > 0 { (&q[..no], SETTLED) } else { (x, 1e-9) };
        if !closing && farthest(&next[..no], reference) > still {
            if splits == MAX_SPLITS {
                return None;
            }
            let mid: Vec<f64> = q[no..].iter().zip(&w).map(|(a, b)| 0.5 * (a + b)).collect();
            pending.push_front((w, splits + 1, false));
            pending.push_front((mid, splits + 1, false));
            continue;
        }
        q = next;
        out.push((q.clone(), u));
    }
    Some(out)
}
