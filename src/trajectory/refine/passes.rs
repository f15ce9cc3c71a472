//! Stage 5 of the refinement: one refinement of a trajectory (its segments in order, each
//! refined, repaired or kept, undoing refinements when a moved segment cannot be brought back,
//! then the stall search and the verdict), the attempts with simpler settings when it has to
//! keep the original, and the further passes over its result.

use super::optimize::{Memo, rollout};
use super::report::{
    RefineReport, RefineStatus, SegmentReport, command_count, compose, last_state, unchanged,
};
use super::search::Search;
use super::segments::{Originals, Output};
use super::settings::{RefineProblem, RefineSettings};
use super::stall::Stall;
use crate::dynamics::Simulator;
use crate::sampler::Admissible;
use crate::trajectory::Trajectory;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Relative decrease of steps times smoothness below which a further pass is not kept.
const PASS_MIN_DECREASE: f64 = 1e-3;

/// The refinement was interrupted: what it was doing is dropped.
#[derive(Clone, Copy, Debug)]
pub(super) struct Interrupted;

/// `Err` once `interrupt` is set.
fn check(interrupt: &AtomicBool) -> Result<(), Interrupted> {
    if interrupt.load(Ordering::Relaxed) { Err(Interrupted) } else { Ok(()) }
}

/// What one refinement reads beside the trajectory and the simulator.
pub(super) struct Context<'c, 'p> {
    /// The task's part.
    pub p: &'c RefineProblem<'p>,
    /// Optimizations by their inputs, shared by every refinement of one [`super::refine`].
    pub memo: &'c Memo,
    /// Set when the refinement is to stop.
    pub interrupt: &'c AtomicBool,
}

/// A refinement's outcome: the trajectory, the report, and whether it was interrupted (the
/// trajectory and report are then the last completed pass's, or the original's).
pub(super) type Outcome = (Trajectory, RefineReport, bool);

/// [`super::refine`] with one set of low-pass guesses: the attempts, then the further passes.
pub(super) fn refine_passes(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    c: &Context<'_, '_>,
    s: &RefineSettings,
) -> Outcome {
    let clock = Instant::now();
    let tries = [
        (s.clone(), true),
        (RefineSettings { merge: 1, ..s.clone() }, true),
        (RefineSettings { merge: 1, shorten: Vec::new(), ..s.clone() }, true),
        (s.clone(), false),
    ];
    let failed = |r: &RefineReport| {
        matches!(r.status, RefineStatus::RegraspPenetrates | RefineStatus::WorseFinalDistance)
    };
    let mut results: Vec<(Trajectory, RefineReport)> = Vec::new();
    for (k, v) in tries.iter().enumerate() {
        if k > 0 && *v == tries[k - 1] {
            continue;
        }
        let Ok(out) = refine_once(sim, traj, c, &v.0, v.1, None) else {
            // Interrupted before an attempt completed: the original.
            let report = RefineReport { attempts: results.len(), passes: 0, ..unchanged(traj, c.p, clock) };
            return (traj.clone(), report, true);
        };
        let done = !failed(&out.1);
        results.push(out);
        if done {
            break;
        }
    }
    let attempts = results.len();
    // All failed: the first attempt's reason.
    let (t, mut r) = if results.last().is_some_and(|(_, r)| failed(r)) {
        results.swap_remove(0)
    } else {
        results.pop().expect("one attempt")
    };
    r.attempts = attempts;
    let (used, optimized) = &tries[attempts - 1];
    if r.status == RefineStatus::Refined && *optimized {
        further_passes(sim, (t, r), c, used)
    } else {
        (t, r, false)
    }
}

/// Up to `s.passes - 1` further passes over the refined `(t, r)`, each kept while it has no
/// more steps and lowers steps times smoothness.
fn further_passes(
    sim: &mut Simulator<'_>,
    (mut t, mut r): (Trajectory, RefineReport),
    c: &Context<'_, '_>,
    s: &RefineSettings,
) -> Outcome {
    for _ in 1..s.passes {
        let Ok((t2, r2)) = refine_once(sim, &t, c, s, true, Some(r.final_distance_before)) else {
            return (t, r, true);
        };
        let (n1, n2) = (r.steps_after as f64, r2.steps_after as f64);
        let (s1, s2) = (r.smoothness_after, r2.smoothness_after);
        let better = n2 <= n1 && (n2 * s2 < (1.0 - PASS_MIN_DECREASE) * n1 * s1 || (n2 < n1 && s2 <= s1));
        if r2.status != RefineStatus::Refined || !better {
            break;
        }
        r = RefineReport {
            segments: compose(&r.segments, r2.segments),
            steps_after: r2.steps_after,
            final_distance_after: r2.final_distance_after,
            smoothness_after: r2.smoothness_after,
            passes: r.passes + 1,
            ..r
        };
        t = t2;
    }
    (t, r, false)
}

/// One refinement with the settings `s`; without `optimize_segments`, the segments are only
/// trimmed of their idle steps (and a stall continued). `limit`: a final distance to the goal
/// the result may reach beside the original's. `Err` when interrupted.
fn refine_once(
    sim: &mut Simulator<'_>,
    traj: &Trajectory,
    c: &Context<'_, '_>,
    s: &RefineSettings,
    optimize_segments: bool,
    limit: Option<f64>,
) -> Result<(Trajectory, RefineReport), Interrupted> {
    let clock = Instant::now();
    let p = c.p;
    if traj.steps.iter().any(|st| st.transition) {
        // Already refined (it has transition motions): returned as it is.
        return Ok((traj.clone(), unchanged(traj, p, clock)));
    }
    let kappa = s.kappa.unwrap_or(p.trajopt.kappa);
    let seg_tol = s.segment_tolerance.unwrap_or(0.01 * p.tolerance());
    let o = Originals::new(sim, p, traj, seg_tol, limit);
    let mut out = Output::new(traj);
    let mut adm = Admissible::new(sim.model(), p.limits.clone(), 0.0);
    let pass = Pass { c, s, kappa, o: &o, optimize_segments };
    pass.segments(sim, &mut out, &mut adm)?;
    // Stalled: the trajectory ends outside the goal tolerance. Contact-sampling trajectory
    // optimization from its end state.
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    if p.goal.distance(&out.current) > p.tolerance() {
        let segment = out.steps.last().map_or(0, |st| st.segment);
        let contact =
            out.steps.iter().filter(|st| st.segment == segment).filter_map(|st| st.u.clone()).collect();
        let stall = Stall { p, s, kappa, stop: p.tolerance(), interrupt: c.interrupt };
        stall.run(sim, &mut out, contact, &mut rng);
    }
    check(c.interrupt)?;
    Ok(verdict(&o, out, p, &mut adm, clock))
}

/// One refinement's segment loop.
struct Pass<'c, 'p, 't> {
    c: &'c Context<'c, 'p>,
    s: &'c RefineSettings,
    kappa: f64,
    o: &'c Originals<'t>,
    optimize_segments: bool,
}

impl Pass<'_, '_, '_> {
    /// The segments in order: from each original segment `i` one refined segment replaces a
    /// run `i..=j` (or the original is kept, re-simulated from a moved start, or repaired); a
    /// moved segment that cannot be brought back undoes the refinements back to the last
    /// segment that started where its original did, and is taken again.
    fn segments(
        &self,
        sim: &mut Simulator<'_>,
        out: &mut Output,
        adm: &mut Admissible<'_>,
    ) -> Result<(), Interrupted> {
        let (o, p, interrupt) = (self.o, self.c.p, self.c.interrupt);
        let mut i = 0;
        let mut dropped_from: Option<usize> = None;
        // The segment last undone to.
        let mut backtracked: Option<usize> = None;
        while i < o.segs.len() {
            check(interrupt)?;
            let seg_clock = Instant::now();
            if o.dropped[i] {
                // A regrasp whose segment does nothing: dropped (the object has not moved, so the
                // next segment's regrasp and target still hold); reported with the next span.
                dropped_from.get_or_insert(i);
                i += 1;
                continue;
            }
            let first = dropped_from.unwrap_or(i);
            let (start, segment) = out.begin(first, &o.segs[i].start, o.no);
            let moved = start != o.segs[i].start;
            let search =
                Search { p, s: self.s, kappa: self.kappa, memo: self.c.memo, interrupt, o, i, start: &start };
            let (mut best, mut iterations) =
                if self.optimize_segments { search.best_span(sim, adm) } else { (None, 0) };
            check(interrupt)?;
            let refined = best.is_some();
            if best.is_none() && moved && !o.trimmed(i).is_empty() {
                let (repaired, it) = search.repair(sim, adm);
                (best, iterations) = (repaired, iterations + it);
                check(interrupt)?;
            }
            // Still not within reach, from a moved start: undo.
            if best.is_none()
                && moved
                && backtracked != Some(i)
                && let Some(root) = out.marks[..out.marks.len() - 1].iter().rposition(|m| m.unmoved)
            {
                self.backtrack(sim, out, root, i);
                dropped_from = None;
                backtracked = Some(i);
                continue;
            }
            let (j, rollout_) = match (best, o.cut(i)) {
                (Some(b), _) => b,
                (None, Some(r)) if !moved => (i, r.clone()),
                (None, _) => (i, self.replay_original(sim, i, &start)),
            };
            out.extend(&rollout_, segment, start);
            let from = dropped_from.take().unwrap_or(i);
            let us = &rollout_.1;
            let refined = refined || us.len() < o.segs[i].commands.len();
            let time_s = seg_clock.elapsed().as_secs_f64();
            out.reports.push(o.span_report(
                p,
                segment,
                [from, j],
                us,
                &out.current,
                refined,
                iterations,
                time_s,
            ));
            i = j + 1;
        }
        Ok(())
    }

    /// Original segment `k`'s cut commands rolled out from `start` (only `start` when a step
    /// fails).
    fn replay_original(
        &self,
        sim: &mut Simulator<'_>,
        k: usize,
        start: &[f64],
    ) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        rollout(sim, self.c.p, start, self.o.trimmed(k), false).unwrap_or((vec![start.to_vec()], Vec::new()))
    }

    /// Undoes the refined segments from the one marked `root` (the last that started where its
    /// original did) and replays the originals from there up to segment `i` (they end where
    /// segment `i`'s original starts).
    fn backtrack(&self, sim: &mut Simulator<'_>, out: &mut Output, root: usize, i: usize) {
        let (o, p) = (self.o, self.c.p);
        let m = out.marks[root];
        out.steps.truncate(m.steps);
        out.reports.truncate(m.reports);
        out.marks.truncate(root);
        out.current = out.steps.last().map_or_else(|| o.traj.steps[0].q.clone(), |st| st.q.clone());
        for k in (m.first..i).filter(|&k| k == m.first || !o.dropped[k]) {
            let (start, segment) = out.begin(k, &o.segs[k].start, o.no);
            let r = self.replay_original(sim, k, &start);
            out.extend(&r, segment, start);
            let last_k = (k + 1..i).find(|&x| !o.dropped[x]).map_or(i - 1, |x| x - 1);
            let refined = r.1.len() < o.segs[k].commands.len();
            out.reports.push(o.span_report(p, segment, [k, last_k], &r.1, &out.current, refined, 0, 0.0));
        }
    }
}

/// The verdict on one refinement of `o`'s trajectory whose steps and segment reports are `out`:
/// the refined trajectory when it is kept (every regrasp state admissible, the final distance
/// within the limit, some segment refined), else the original, and the report.
pub(super) fn verdict(
    o: &Originals<'_>,
    out: Output,
    p: &RefineProblem<'_>,
    adm: &mut Admissible<'_>,
    clock: Instant,
) -> (Trajectory, RefineReport) {
    let (traj, no, limit, final_before) = (o.traj, o.no, o.limit, o.final_before);
    let Output { mut steps, reports, .. } = out;
    for (k, st) in steps.iter_mut().enumerate() {
        st.t = k as f64 * traj.h;
    }
    let refined = Trajectory { steps, ..traj.clone() };
    let final_after = p.goal.distance(&last_state(&refined));
    let status = if refined.steps.iter().any(|st| st.regrasp && !p.admissible(adm, &st.q, no)) {
        RefineStatus::RegraspPenetrates
    } else if final_after > limit + 1e-12 {
        RefineStatus::WorseFinalDistance
    } else if !reports.iter().any(|r| r.refined) {
        RefineStatus::Unchanged
    } else {
        RefineStatus::Refined
    };
    let smooth_total = |f: &dyn Fn(&SegmentReport) -> f64| reports.iter().map(f).sum::<f64>();
    let out = if status == RefineStatus::Refined { refined } else { traj.clone() };
    let report = RefineReport {
        status,
        steps_before: command_count(traj),
        steps_after: command_count(&out),
        final_distance_before: final_before,
        final_distance_after: p.goal.distance(&last_state(&out)),
        smoothness_before: smooth_total(&|r| r.smoothness_before),
        smoothness_after: if status == RefineStatus::Refined {
            smooth_total(&|r| r.smoothness_after)
        } else {
            smooth_total(&|r| r.smoothness_before)
        },
        segments: reports,
        attempts: 1,
        passes: 1,
        time_s: clock.elapsed().as_secs_f64(),
    };
    (out, report)
}
