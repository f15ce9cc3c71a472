//! Stage 1 of the refinement: the trajectory split into contact segments at its regrasps, each
//! original segment cut where its object has settled, what a refined segment ending with an
//! original one aims at, and the refined trajectory's steps and reports as they are built.

use super::optimize::{Rollout, rollout, smoothness};
use super::report::{SegmentReport, last_state};
use super::settings::RefineProblem;
use crate::dynamics::Simulator;
use crate::goal::GoalCost;
use crate::trajectory::{Trajectory, TrajectoryStep};

/// Fraction of the segment tolerance within which an original segment's object has settled at
/// its end pose (the steps after are cut).
const SETTLED: f64 = 0.1;

/// A contact segment: the state it starts from and its commands.
pub(super) struct Segment {
    /// The first state or a regrasp state.
    pub start: Vec<f64>,
    /// The commands applied from it.
    pub commands: Vec<Vec<f64>>,
}

/// The segments of a trajectory, split at regrasp steps (each starts at the first state or at
/// a regrasp state).
fn segments(t: &Trajectory) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for (k, s) in t.steps.iter().enumerate() {
        if k == 0 || s.regrasp {
            out.push(Segment { start: s.q.clone(), commands: Vec::new() });
        } else if let (Some(u), Some(last)) = (&s.u, out.last_mut()) {
            last.commands.push(u.clone());
        }
    }
    out
}

/// The trajectory being refined, cut into its segments, with the targets of the refined ones.
pub(super) struct Originals<'t> {
    /// The trajectory.
    pub traj: &'t Trajectory,
    /// Its segments.
    pub segs: Vec<Segment>,
    /// Each segment rolled out from its own start under the exact step and cut at its first
    /// state where the object has settled (`None` when a step fails).
    cut: Vec<Option<Rollout>>,
    /// Segments (not the first or the last) that do nothing once cut: their regrasps are dropped.
    pub dropped: Vec<bool>,
    /// The original's final distance to the goal.
    pub final_before: f64,
    /// The final distance the result must not exceed.
    pub limit: f64,
    /// The distance within which an intermediate segment must end of its original end pose.
    seg_tol: f64,
    /// Object coordinates in a state.
    pub no: usize,
}

impl<'t> Originals<'t> {
    /// `traj` cut into segments; `limit`: a final distance the result may reach beside the
    /// original's (a further pass: the first pass's original).
    pub fn new(
        sim: &mut Simulator<'_>,
        p: &RefineProblem<'_>,
        traj: &'t Trajectory,
        seg_tol: f64,
        limit: Option<f64>,
    ) -> Self {
        let no = sim.model().n_u_obj;
        let segs = segments(traj);
        let final_before = p.goal.distance(&last_state(traj));
        let limit = limit.unwrap_or(final_before).max(final_before);
        // Each original segment from its own start, cut at its first state where the object has
        // settled (the robot moving on after the object stopped, before the next regrasp
        // teleports it, and the object creeping the last micrometres): within `SETTLED seg_tol`
        // of the segment's end pose, for the last segment as close to the goal as its end. Its
        // end is the target of the spans that end with it.
        let last_segment = segs.len().saturating_sub(1);
        let cut: Vec<Option<Rollout>> = segs
            .iter()
            .enumerate()
            .map(|(k, seg)| {
                rollout(sim, p, &seg.start, &seg.commands, false).map(|(mut xs, mut us)| {
                    let end = xs.last().cloned().unwrap_or_default();
                    let here = p.goal.towards(&end[..no]);
                    let settled = |x: &[f64]| {
                        if k == last_segment {
                            p.goal.distance(x) <= p.goal.distance(&end)
                        } else {
                            here.distance(x) <= SETTLED * seg_tol
                        }
                    };
                    let keep = (0..=us.len()).find(|&k| settled(&xs[k])).unwrap_or(us.len());
                    xs.truncate(keep + 1);
                    us.truncate(keep);
                    (xs, us)
                })
            })
            .collect();
        let n = segs.len();
        let mut o = Originals { traj, segs, cut, dropped: Vec::new(), final_before, limit, seg_tol, no };
        o.dropped = (0..n).map(|k| k > 0 && k + 1 < n && o.trimmed(k).is_empty()).collect();
        o
    }

    /// Segment `j`'s cut end state (its start when it cannot be rolled out).
    fn end(&self, j: usize) -> Vec<f64> {
        self.cut[j]
            .as_ref()
            .map_or(self.segs[j].start.clone(), |(x, _)| x.last().cloned().unwrap_or_default())
    }

    /// Segment `k`'s commands without their idle tail.
    pub fn trimmed(&self, k: usize) -> &Vec<Vec<f64>> {
        self.cut[k].as_ref().map_or(&self.segs[k].commands, |(_, u)| u)
    }

    /// Segment `k` cut, as rolled out from its own start.
    pub fn cut(&self, k: usize) -> Option<&Rollout> {
        self.cut[k].as_ref()
    }

    /// The cut commands of segments `i..=j`.
    pub fn span_steps(&self, i: usize, j: usize) -> usize {
        (i..=j).map(|k| self.trimmed(k).len()).sum()
    }

    /// The smoothness of the original (uncut) segments `i..=j`.
    pub fn span_smoothness(&self, i: usize, j: usize) -> f64 {
        (i..=j).map(|k| smoothness(&self.segs[k].commands)).sum()
    }

    /// What a refined segment ending with original segment `j` aims at, and the distance to it
    /// within which it is kept: the original end (within `seg_tol`), or for the last the goal
    /// (no farther than the original's end).
    pub fn aim(&self, p: &RefineProblem<'_>, j: usize) -> (GoalCost, f64) {
        if j + 1 == self.segs.len() {
            (p.goal.clone(), self.limit.max(0.0))
        } else {
            (p.goal.towards(&self.end(j)[..self.no]), self.seg_tol)
        }
    }

    /// The next regrasp's state with the object at `end`, when a segment follows segment `i`.
    pub fn next_regrasp(&self, i: usize, end: &[f64]) -> Option<Vec<f64>> {
        (i + 1..self.segs.len()).find(|&k| !self.dropped[k]).map(|k| {
            let mut q = self.segs[k].start.clone();
            q[..self.no].copy_from_slice(&end[..self.no]);
            q
        })
    }

    /// The report of a refined segment `segment` that replaces the original segments
    /// `from..=to` with the commands `us`, ending at `end`.
    #[allow(clippy::too_many_arguments)]
    pub fn span_report(
        &self,
        p: &RefineProblem<'_>,
        segment: usize,
        [from, to]: [usize; 2],
        us: &[Vec<f64>],
        end: &[f64],
        refined: bool,
        iterations: usize,
        time_s: f64,
    ) -> SegmentReport {
        let last = to + 1 == self.segs.len();
        SegmentReport {
            segment,
            original_segments: Some([from, to]),
            steps_before: (from..=to).map(|k| self.segs[k].commands.len()).sum(),
            steps_after: us.len(),
            distance_before: if last { self.final_before } else { 0.0 },
            distance_after: self.aim(p, to).0.distance(end),
            smoothness_before: self.span_smoothness(from, to),
            smoothness_after: smoothness(us),
            refined,
            stall_regrasp: false,
            transition_steps: 0,
            transition_smoothness: 0.0,
            iterations,
            time_s,
        }
    }
}

/// Where a refined segment begins in the output: the steps and reports before it, its first
/// original segment, and whether it started where that original did.
#[derive(Clone, Copy)]
pub(super) struct Mark {
    /// Steps before it.
    pub steps: usize,
    /// Segment reports before it.
    pub reports: usize,
    /// Its first original segment.
    pub first: usize,
    /// It started where that original segment did.
    pub unmoved: bool,
}

/// The refined trajectory as it is built: its steps (times set at the end), the segment reports,
/// where each refined segment began (to undo refinements) and the state reached.
pub(super) struct Output {
    /// Steps.
    pub steps: Vec<TrajectoryStep>,
    /// Segment reports.
    pub reports: Vec<SegmentReport>,
    /// Where each refined segment began.
    pub marks: Vec<Mark>,
    /// The last state.
    pub current: Vec<f64>,
}

impl Output {
    /// Nothing yet, at `traj`'s first state.
    pub fn new(traj: &Trajectory) -> Self {
        Output { steps: Vec::new(), reports: Vec::new(), marks: Vec::new(), current: traj.steps[0].q.clone() }
    }

    /// Starts a refined segment at original segment `first`'s regrasp configuration `regrasp`
    /// (the start state for the first) with the object where the current state has it: its mark
    /// and its first step. Returns that state and the segment's index.
    pub fn begin(&mut self, first: usize, regrasp: &[f64], no: usize) -> (Vec<f64>, usize) {
        let mut start = regrasp.to_vec();
        start[..no].copy_from_slice(&self.current[..no]);
        self.marks.push(Mark {
            steps: self.steps.len(),
            reports: self.reports.len(),
            first,
            unmoved: start == regrasp,
        });
        let segment = self.steps.last().map_or(0, |st| st.segment + usize::from(first > 0));
        self.steps.push(TrajectoryStep {
            t: 0.0,
            q: start.clone(),
            u: None,
            segment,
            regrasp: first > 0,
            transition: false,
        });
        (start, segment)
    }

    /// Appends the rollout `(xs, us)` from `start` to `segment` (contact steps); the current
    /// state becomes its end.
    pub fn extend(&mut self, (xs, us): &Rollout, segment: usize, start: Vec<f64>) {
        self.steps.extend(command_steps(xs.iter().skip(1).zip(us), segment, false));
        self.current = xs.last().cloned().unwrap_or(start);
    }
}

/// Trajectory steps of `(state, command)` pairs in `segment` (times set at the end).
pub(super) fn command_steps<'a>(
    pairs: impl Iterator<Item = (&'a Vec<f64>, &'a Vec<f64>)>,
    segment: usize,
    transition: bool,
) -> impl Iterator<Item = TrajectoryStep> {
    pairs.map(move |(q, u)| TrajectoryStep {
        t: 0.0,
        q: q.clone(),
        u: Some(u.clone()),
        segment,
        regrasp: false,
        transition,
    })
}
