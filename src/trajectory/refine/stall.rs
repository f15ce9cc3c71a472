//! Stage 4 of the refinement, when the refined trajectory still ends outside the goal tolerance:
//! contact-sampling trajectory optimization from its end (the report's roadmap item 10).
//! Optimized chunks in the current contact while they make progress; when one stalls, a
//! goal-conditioned sampler regrasp, reached by a transition motion, and a chunk from it.

use super::optimize::smoothness;
use super::optimize::{CONVERGE, Cancel, Objective, optimize, replayed};
use super::report::SegmentReport;
use super::search::continued;
use super::segments::{Output, command_steps};
use super::settings::{RefineProblem, RefineSettings};
use crate::dynamics::Simulator;
use crate::planner::{PlannerSettings, RegraspMode, Regrasper};
use crate::trajectory::transition::TransitionSettings;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Relative decrease of the distance to the goal below which an optimized chunk has stalled.
const MIN_PROGRESS: f64 = 0.05;

/// A transition motion: its states and commands.
type Moves = Vec<(Vec<f64>, Vec<f64>)>;

/// What the stall search reads.
pub(super) struct Stall<'c, 'p> {
    /// The task's part.
    pub p: &'c RefineProblem<'p>,
    /// The settings (`stall_regrasps`, `stall_steps`, `clearance`).
    pub s: &'c RefineSettings,
    /// The barrier weight of the smoothed dynamics.
    pub kappa: f64,
    /// The distance to the goal at which the search ends.
    pub stop: f64,
    /// Set when the refinement is to stop (the search then ends at its next chunk).
    pub interrupt: &'c AtomicBool,
}

impl Stall<'_, '_> {
    /// Contact-sampling trajectory optimization from `out.current` towards the goal. Chunks of
    /// `stall_steps` commands are optimized in the current contact while each ends at least
    /// [`MIN_PROGRESS`] closer to the goal; when one stalls, the goal-conditioned sampler
    /// regrasps at the state, a transition motion takes the robot there, and a chunk is
    /// optimized from it. Each chunk is cut at its first state within `stop` of the goal, where
    /// the search ends; it also ends after `stall_regrasps` regrasps, or when a regrasp's chunk
    /// stalls too. Appends the steps (a new segment at every transition) and their reports to
    /// `out`. `contact`: the commands of the segment `out.current` ends (continued by the first
    /// chunk and merged into its report), or none.
    pub fn run(
        &self,
        sim: &mut Simulator<'_>,
        out: &mut Output,
        mut contact: Vec<Vec<f64>>,
        rng: &mut ChaCha8Rng,
    ) {
        let (p, s, stop) = (self.p, self.s, self.stop);
        let no = sim.model().n_u_obj;
        let mut regrasps = 0;
        let mut regrasp_next = false;
        while p.goal.distance(&out.current) > stop && !self.interrupt.load(Ordering::Relaxed) {
            let seg_clock = Instant::now();
            let before = p.goal.distance(&out.current);
            let (moves, start) = if regrasp_next {
                if regrasps == s.stall_regrasps {
                    break;
                }
                regrasps += 1;
                let Some(r) = self.regrasp(sim, &out.current, rng) else { break };
                r
            } else {
                (Vec::new(), out.current.clone())
            };
            let init = if contact.is_empty() {
                vec![start[no..].to_vec(); s.stall_steps]
            } else {
                continued(&contact, s.stall_steps)
            };
            let objective = Objective::new(p, s, self.kappa, p.goal, 0.5 * stop, CONVERGE);
            let opt = optimize(sim, &objective, &start, &init, Cancel::on_interrupt(self.interrupt));
            let Some(((mut xs, mut us), _, iterations)) = replayed(sim, p, &start, &opt.ok().flatten())
            else {
                break;
            };
            if let Some(k) = xs.iter().position(|x| p.goal.distance(x) <= stop) {
                xs.truncate(k.max(1) + 1);
                us.truncate(k.max(1));
            }
            let after = p.goal.distance(xs.last().unwrap_or(&start));
            if after > (1.0 - MIN_PROGRESS) * before && after > stop {
                if !moves.is_empty() {
                    // A fresh grasp that does not help either: give up.
                    break;
                }
                regrasp_next = true;
                continue;
            }
            let fresh = !moves.is_empty();
            let segment = out.steps.last().map_or(0, |st| st.segment) + usize::from(fresh);
            out.steps.extend(command_steps(moves.iter().map(|(q, u)| (q, u)), segment, true));
            out.steps.extend(command_steps(xs.iter().skip(1).zip(&us), segment, false));
            out.current = xs.last().cloned().unwrap_or(start);
            if fresh {
                contact.clear();
            }
            contact.extend(us.iter().cloned());
            regrasp_next = false;
            let chunk =
                Chunk { segment, moves: &moves, us: &us, before, after, iterations, clock: seg_clock };
            chunk.report(&mut out.reports, &contact);
        }
    }

    /// A goal-conditioned sampler regrasp at `current` and the transition motion to it: the
    /// motion and the state it ends at; `None` when the sampler or the transition fails.
    fn regrasp(
        &self,
        sim: &mut Simulator<'_>,
        current: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Option<(Moves, Vec<f64>)> {
        let (p, s) = (self.p, self.s);
        let model = sim.model();
        let no = model.n_u_obj;
        let planner = PlannerSettings { regrasp: RegraspMode::Goal, ..p.planner.clone() };
        let dynamics = sim.settings().clone();
        let mut regrasper = Regrasper::new(model, &dynamics, p.trajopt, p.sampler, &planner, p.goal.clone());
        let settings = TransitionSettings {
            u_max: p.u_max,
            clearance: s.clearance,
            penetration: p.penetration(),
            attempts: 1,
            closing_steps: s.closing_steps,
            settle_steps: s.settle_steps,
        };
        let grasp =
            |start: &[f64], rng: &mut ChaCha8Rng| regrasper.regrasp_towards(&start[..no], p.goal, rng);
        let moves = settings.regrasp(sim, &p.limits, current, rng, grasp).ok()?;
        let start = moves.last().map_or_else(|| current.to_vec(), |(q, _)| q.clone());
        Some((moves, start))
    }
}

/// One kept stall chunk: its segment, the transition motion into it (none in the same contact),
/// its commands in contact, its distances to the goal before and after, its iterations and when
/// it started.
struct Chunk<'a> {
    segment: usize,
    moves: &'a Moves,
    us: &'a [Vec<f64>],
    before: f64,
    after: f64,
    iterations: usize,
    clock: Instant,
}

impl Chunk<'_> {
    /// Merges the chunk into the last report when it continues that segment's contact, else
    /// reports a new stall segment; `contact`: the segment's commands in contact so far.
    fn report(&self, reports: &mut Vec<SegmentReport>, contact: &[Vec<f64>]) {
        let fresh = !self.moves.is_empty();
        let moves_u: Vec<Vec<f64>> = self.moves.iter().map(|(_, u)| u.clone()).collect();
        match reports.last_mut() {
            Some(r) if !fresh && r.segment == self.segment => {
                r.steps_after += self.us.len();
                r.distance_after = self.after;
                r.smoothness_after = smoothness(contact);
                r.iterations += self.iterations;
                r.time_s += self.clock.elapsed().as_secs_f64();
            }
            _ => reports.push(SegmentReport {
                segment: self.segment,
                original_segments: None,
                steps_before: 0,
                steps_after: self.moves.len() + self.us.len(),
                distance_before: self.before,
                distance_after: self.after,
                smoothness_before: 0.0,
                smoothness_after: smoothness(contact),
                transition_smoothness: smoothness(&moves_u),
                refined: true,
                stall_regrasp: true,
                transition_steps: self.moves.len(),
                iterations: self.iterations,
                time_s: self.clock.elapsed().as_secs_f64(),
            }),
        }
    }
}
