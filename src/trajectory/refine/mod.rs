//! Refinement of a planned trajectory by trajectory optimization on the smoothed dynamics
//! (Pang et al. refine their RRT paths the same way, `refine_rrt_with_traj_opt.py`).
//!
//! The path is split at its regrasps into contact segments, and each segment is first cut where
//! its object has settled: within a tenth of `segment_tolerance` of its end pose (RRT extensions
//! often end with the robot wandering off, or the object creeping the last micrometres, before
//! the next regrasp teleports the robot). Then, from the first segment on, one optimized segment
//! replaces a run of up to `merge` original segments (the longest run first, the regrasps inside
//! it dropped): its commands `U = [u_1 .. u_T]` are optimized by Levenberg-Marquardt
//! (Gauss-Newton with an adaptive damping, the trust region) on
//!
//! `C(U) = w max(0, d(x_T, target) - r)^2 + lambda sum_k |u_{k+1} - u_k|^2`
//!
//! where `x_T` is the exact-dynamics rollout of `U` from the run's first regrasp, `target` the
//! run's last original end pose (the final goal for the last segment), `d` the goal-weighted
//! distance and the sum the command changes. The Jacobian of `x_T` comes from the smoothed
//! dynamics' `A` and `B` along the exact rollout (`dx_T/du_k = A_T .. A_{k+1} B_k`; each
//! smoothed step's Newton starts from its velocity at the previous iteration), so the model is
//! the smoothed one and every accepted step lowers the exact cost. The optimization's own
//! rollouts use the fast exact step ([`StepRequest::fast`](crate::dynamics::StepRequest::fast):
//! contact subsets, tolerance 1e-9, several times faster on the planar hand's 51 contacts in
//! range); a candidate that passes the
//! checks below is rolled out again under the exact step and checked again, so what is kept
//! replays bit for bit. Commands are kept within the joint limits and within a cap of the
//! robot's position at each step (`max_speed h`, or the planner's `u_max`) while rolling out,
//! and commands at that cap are held in a step that would push them further (a projected step). The Gauss-Newton matrix is a band (command
//! changes couple neighbouring steps) plus a term of the object's rank, solved in time linear in
//! the horizon. Horizons of `shorten` fractions of the run's steps are tried before its own; a
//! candidate gives up when its distance beyond the accepted one stops falling. The first kept
//! candidate is optimized again from its original commands low-pass filtered (`low_pass`), and
//! the smoothest kept result wins.
//!
//! A run is kept when its exact end is within `segment_tolerance` of the original end pose (the
//! last: no farther from the goal than the original's end) and the next regrasp is free of
//! penetration beyond the planner's start tolerance. A segment whose start moved (because the
//! one before it was refined) and that cannot be brought back to its original end undoes the
//! refinements back to the last segment that started where its original did. The refined
//! trajectory as a whole is kept only when its final distance to the goal is no worse than the
//! original's and every regrasp state is admissible; otherwise the refinement is retried with
//! `merge = 1`, then without shorter horizons, then with only the cuts, and the original is
//! returned with the reason if none succeeds. Up to `passes - 1` further passes refine the
//! result again (its merged segments merge further; the intermediate targets are then the
//! previous pass's end poses, the last one still the original's final distance), each kept
//! while it lowers steps times smoothness; `variants` repeats the whole with fewer low-pass
//! guesses and keeps the best.
//!
//! Candidates are optimized in parallel: the workers pull them in a fixed order from a shared
//! queue, the ones after a kept one are cancelled, and the first kept one in that order wins, so
//! the result does not depend on the thread count. Optimizations are memoized by their inputs
//! across passes and variants (they are pure functions of them).
//!
//! When the refined trajectory still ends outside the goal tolerance, contact-sampling
//! trajectory optimization continues from its end: optimized chunks in the current contact while
//! they make progress, and goal-conditioned sampler regrasps reached by transition motions when
//! they stall (`stall.rs`).
//!
//! [`refine_interruptible`] stops at the next safe point once its flag is set (between
//! segments, candidates and passes; an optimization in progress is cancelled) and returns the
//! last completed pass (the original when none completed), which replays exactly.
//!
//! The stages, one file each: `settings` (what the refinement reads), `segments` (the segments
//! and their cuts, the output being built), `optimize` (Levenberg-Marquardt on one horizon),
//! `search` (one refined segment's candidates), `stall` (stall regrasps and transitions),
//! `passes` (one refinement, its attempts and further passes) and `report`; this file is the
//! driver over the variants.

mod optimize;
mod passes;
mod report;
mod search;
mod segments;
mod settings;
mod stall;

pub use optimize::smoothness;
/// The MPC controller ([`crate::execute`]) rolls out and linearizes as the refinement does.
pub(crate) use optimize::{Rollout, error_jacobian, rollout};
pub use report::{RefineReport, RefineStatus, SegmentReport};
pub use settings::{RefineProblem, RefineSettings};

use super::Trajectory;
use crate::dynamics::Simulator;
use optimize::Memo;
use passes::{Context, Outcome, refine_passes};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Refines `traj` (see the module documentation); `sim` must be the task's simulator. When the
/// refinement has to return the original (a later regrasp would penetrate, or the final
/// distance got worse), it is run again with one refined segment per original segment, and
/// then with the original horizons only, and last with only the idle steps removed: the first
/// of these that refines is returned (`attempts` in the report). Up to `passes - 1` further
/// passes with the settings that succeeded then refine the result again; with `variants > 1`
/// the whole runs again with fewer low-pass guesses, and the best result is returned.
pub fn refine(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
) -> (Trajectory, RefineReport) {
    refine_interruptible(sim, traj, p, s, &AtomicBool::new(false))
}

/// [`refine`], stopped at the next safe point once `interrupt` is set (between segments,
/// candidates and passes; an optimization in progress is cancelled): the best result completed
/// before is returned (the last pass kept of the best variant, or `traj` itself when no pass
/// had completed), with the status [`RefineStatus::Interrupted`]. It replays exactly like any
/// refined trajectory. Never set: the same as [`refine`], bit for bit. A `traj` with transition
/// motions is refined as [`Trajectory::with_teleports`] of it (and that is the original returned).
/// A `traj` of incremental rollouts (`increments > 1`) is returned as it is (status
/// [`RefineStatus::Unchanged`], `passes` 0): the refinement optimizes one exact step per command.
pub fn refine_interruptible(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    p: &RefineProblem<'_>,
    s: &RefineSettings,
    interrupt: &AtomicBool,
) -> (Trajectory, RefineReport) {
    let clock = Instant::now();
    if traj.increments > 1 {
        return (traj.clone(), RefineReport { passes: 0, ..report::unchanged(traj, p, clock) });
    }
    // Transition motions (an executable export) are split back into teleport regrasps: the
    // refinement works on contact segments between regrasps.
    let teleported = traj.steps.iter().any(|s| s.transition).then(|| traj.with_teleports(sim).ok()).flatten();
    let traj = teleported.as_ref().unwrap_or(traj);
    let memo = Memo::default();
    let c = Context { p, memo: &memo, interrupt };
    // Refined first, then the lower steps times smoothness, then fewer steps.
    let key = |r: &RefineReport| {
        (r.status != RefineStatus::Refined, r.steps_after as f64 * r.smoothness_after, r.steps_after)
    };
    let mut best: Option<Outcome> = None;
    for k in 0..s.variants.min(s.low_pass.len() + 1) {
        let v = RefineSettings { low_pass: s.low_pass[..s.low_pass.len() - k].to_vec(), ..s.clone() };
        let out = refine_passes(sim, traj, &c, &v);
        let interrupted = out.2;
        // An interrupted variant that completed nothing does not replace a completed one.
        let counts = !interrupted || out.1.passes > 0 || best.is_none();
        if counts && best.as_ref().is_none_or(|(_, b, _)| key(&out.1) < key(b)) {
            best = Some(out);
        }
        if interrupted {
            best.as_mut().expect("one variant").2 = true;
            break;
        }
    }
    let (t, mut r, interrupted) = best.expect("one variant");
    if interrupted {
        // A variant whose verdict kept the original counts no pass kept (its report says 1).
        if r.status != RefineStatus::Refined {
            r.passes = 0;
        }
        r.status = RefineStatus::Interrupted;
    }
    r.time_s = clock.elapsed().as_secs_f64();
    (t, r)
}
