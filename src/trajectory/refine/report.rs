//! The last stage of the refinement: its report (per segment and whole) and the composition of
//! a further pass's segment reports with the previous pass's (the verdict that fills it is the
//! passes' stage).

use super::optimize::smoothness;
use super::settings::RefineProblem;
use crate::trajectory::Trajectory;
use serde::Serialize;
use std::time::Instant;

/// The outcome for one contact segment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SegmentReport {
    /// Segment index in the refined trajectory.
    pub segment: usize,
    /// The original segments `[first, last]` this one replaces (one optimized segment from the
    /// first's regrasp to the last's end pose, the regrasps between them dropped); `None` for a
    /// segment added at a stall.
    pub original_segments: Option<[usize; 2]>,
    /// Command steps before and after.
    pub steps_before: usize,
    /// Command steps after.
    pub steps_after: usize,
    /// Weighted distance of the segment's end to its target before (the original from its own
    /// start: 0 for intermediate segments) and after.
    pub distance_before: f64,
    /// Weighted distance after.
    pub distance_after: f64,
    /// Sum of squared command changes before.
    pub smoothness_before: f64,
    /// Sum of squared command changes after.
    pub smoothness_after: f64,
    /// Whether the refined segment was kept (else the original commands, re-simulated).
    pub refined: bool,
    /// This segment was added after the trajectory stalled: a goal-conditioned sampler regrasp,
    /// reached by a transition motion (`transition_steps` steps, counted in `steps_after`).
    pub stall_regrasp: bool,
    /// Steps of the transition motion into this segment.
    pub transition_steps: usize,
    /// Sum of squared command changes within the transition motion (not in `smoothness_after`,
    /// which is that of the commands in contact, the ones an original segment has).
    pub transition_smoothness: f64,
    /// Levenberg-Marquardt iterations over all horizons tried.
    pub iterations: usize,
    /// Wall time (s).
    pub time_s: f64,
}

/// Whether the refined trajectory replaced the original.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RefineStatus {
    /// The refined trajectory is returned.
    Refined,
    /// Its final distance to the goal was worse than the original's: the original is returned.
    WorseFinalDistance,
    /// A regrasp state penetrated after the segments before it moved: the original is returned.
    RegraspPenetrates,
    /// No segment improved, or the trajectory's steps are incremental rollouts (`increments >
    /// 1`, not refined): the original is returned.
    Unchanged,
    /// The refinement was interrupted (see [`refine_interruptible`](super::refine_interruptible)):
    /// the best result completed before is returned (the last pass kept, or the original when
    /// no pass had completed: `passes` 0).
    Interrupted,
}

/// The whole refinement's report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefineReport {
    /// Outcome.
    pub status: RefineStatus,
    /// Per segment.
    pub segments: Vec<SegmentReport>,
    /// Command steps (0.1 s each with `h = 0.1`) before and after (regrasp steps not counted).
    pub steps_before: usize,
    /// Command steps after.
    pub steps_after: usize,
    /// Final weighted distance to the goal before and after (exact dynamics).
    pub final_distance_before: f64,
    /// Final distance after.
    pub final_distance_after: f64,
    /// Sum over segments of squared command changes, before and after.
    pub smoothness_before: f64,
    /// Smoothness after.
    pub smoothness_after: f64,
    /// Refinements run (see [`refine`](super::refine)) in the first pass: 1, or up to 4 when the
    /// first had to keep the original (interrupted: those completed).
    pub attempts: usize,
    /// Passes kept (see [`RefineSettings::passes`](super::RefineSettings::passes)): 1 or more when refined (interrupted: 0 when
    /// none had completed).
    pub passes: usize,
    /// Wall time (s).
    pub time_s: f64,
}

/// The segment reports of a further pass (`next`, over the segments of the previous pass's
/// output) in terms of the original segments, through the previous pass's reports `prev`: the
/// original segments covered, and the steps, smoothness, distance, iterations and time before.
pub(super) fn compose(prev: &[SegmentReport], next: Vec<SegmentReport>) -> Vec<SegmentReport> {
    next.into_iter()
        .map(|mut r| {
            let Some([a, b]) = r.original_segments else { return r };
            let rows: Vec<&SegmentReport> = prev.iter().filter(|q| (a..=b).contains(&q.segment)).collect();
            let ends = (
                rows.first().and_then(|q| q.original_segments),
                rows.last().and_then(|q| q.original_segments),
            );
            r.original_segments = match ends {
                (Some([f, _]), Some([_, l])) => Some([f, l]),
                _ => None,
            };
            r.steps_before = rows.iter().map(|q| q.steps_before).sum();
            r.smoothness_before = rows.iter().map(|q| q.smoothness_before).sum();
            r.distance_before = rows.last().map_or(r.distance_before, |q| q.distance_before);
            r.refined |= rows.iter().any(|q| q.refined);
            r.iterations += rows.iter().map(|q| q.iterations).sum::<usize>();
            r.time_s += rows.iter().map(|q| q.time_s).sum::<f64>();
            r
        })
        .collect()
}

/// The last state of `t` (empty when it has none).
pub(super) fn last_state(t: &Trajectory) -> Vec<f64> {
    t.steps.last().map(|x| x.q.clone()).unwrap_or_default()
}

/// The command steps of `t` (regrasp steps not counted).
pub(super) fn command_count(t: &Trajectory) -> usize {
    t.steps.iter().filter(|s| s.u.is_some()).count()
}

/// The report of `traj` returned as it is (status [`RefineStatus::Unchanged`], no segment
/// reports), timed from `clock`.
pub(super) fn unchanged(traj: &Trajectory, p: &RefineProblem<'_>, clock: Instant) -> RefineReport {
    let d = p.goal.distance(&last_state(traj));
    let count = command_count(traj);
    let sm: f64 = traj.segment_commands().iter().map(|c| smoothness(c)).sum();
    RefineReport {
        status: RefineStatus::Unchanged,
        segments: Vec::new(),
        steps_before: count,
        steps_after: count,
        final_distance_before: d,
        final_distance_after: d,
        smoothness_before: sm,
        smoothness_after: sm,
        attempts: 1,
        passes: 1,
        time_s: clock.elapsed().as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(segment: usize, original: Option<[usize; 2]>, steps: usize, smooth: f64) -> SegmentReport {
        SegmentReport {
            segment,
            original_segments: original,
            steps_before: steps,
            steps_after: steps,
            distance_before: 0.0,
            distance_after: 0.0,
            smoothness_before: smooth,
            smoothness_after: smooth,
            refined: false,
            stall_regrasp: false,
            transition_steps: 0,
            transition_smoothness: 0.0,
            iterations: 1,
            time_s: 0.5,
        }
    }

    #[test]
    fn a_further_pass_reports_in_terms_of_the_original_segments() {
        // Pass 1: segments 0 (original 0), 1 (originals 1-3), 2 (originals 4-5).
        let prev =
            vec![row(0, Some([0, 0]), 3, 1.0), row(1, Some([1, 3]), 7, 2.0), row(2, Some([4, 5]), 5, 4.0)];
        // Pass 2 merges its segments 1 and 2; a stall segment stays as it is.
        let next = vec![row(0, Some([0, 0]), 3, 1.0), row(1, Some([1, 2]), 9, 1.5), row(2, None, 0, 0.0)];
        let out = compose(&prev, next);
        assert_eq!(out[0].original_segments, Some([0, 0]));
        assert_eq!(out[1].original_segments, Some([1, 5]));
        assert_eq!((out[1].steps_before, out[1].smoothness_before), (12, 6.0));
        assert_eq!((out[1].iterations, out[1].time_s), (3, 1.5));
        assert_eq!(out[2].original_segments, None);
        assert_eq!(out.iter().map(|r| r.steps_before).sum::<usize>(), 15);
    }
}
