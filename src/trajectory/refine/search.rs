//! Stage 3 of the refinement: the search for one refined segment. Its candidates (spans of
//! original segments, the longest first, each at shorter horizons first) start from the
//! original commands resampled to the horizon; the workers optimize them in order, the first
//! kept one wins, and its span and horizon are optimized again from low-pass filtered commands
//! (the smoothest kept result wins). A segment whose start moved and that found nothing is
//! repaired: tracked back to its original end.

use super::optimize::smoothness;
use super::optimize::{
    CONVERGE, Cancel, Cancelled, Memo, Objective, Optimized, Rollout, memo_key, optimize, replayed, span_stop,
};
use super::segments::Originals;
use super::settings::{RefineProblem, RefineSettings};
use crate::dynamics::Simulator;
use crate::sampler::Admissible;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The optimization's target radius, as a fraction of the distance within which a segment is
/// kept (the margin absorbs the model's error near the end).
const RADIUS: f64 = 0.8;

/// A candidate: the span's last original segment `j`, the horizon `h` (command steps) and the
/// times the initial commands are low-pass filtered.
type Job = (usize, usize, usize);

/// A worker's own simulator and admissibility check.
type Worker<'m> = (Simulator<'m>, Admissible<'m>);

/// `run` on the jobs in order until the first whose result `take` accepts (it may also change
/// the result): the results up to it (all of them when none is taken), each with the verdict,
/// in job order. The rayon workers (each with its own state from `init`) pull the jobs in order
/// from a shared counter, so a worker never waits for a batch to finish, and a job after a
/// taken one is cancelled (every job once `interrupt` is set: the results then stop at the
/// first job cancelled). Every job up to the first taken one runs to its end, so the results do
/// not depend on the thread count.
pub(super) fn first_taken<J: Sync, W, T: Send>(
    init: impl Fn() -> W + Sync,
    jobs: &[J],
    interrupt: &AtomicBool,
    run: impl Fn(&mut W, &J, Cancel<'_>) -> Result<T, Cancelled> + Sync,
    take: impl Fn(&mut W, &J, &mut T) -> bool + Sync,
) -> Vec<(T, bool)> {
    let first = AtomicUsize::new(usize::MAX);
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<(T, bool)>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let work = || {
        let mut w = init();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= jobs.len() || k > first.load(Ordering::Relaxed) || interrupt.load(Ordering::Relaxed) {
                break;
            }
            let cancel = Cancel { first_taken: &first, job: k, interrupt };
            let Ok(mut out) = run(&mut w, &jobs[k], cancel) else { continue };
            let taken = take(&mut w, &jobs[k], &mut out);
            if taken {
                first.fetch_min(k, Ordering::Relaxed);
            }
            if let Ok(mut slot) = slots[k].lock() {
                *slot = Some((out, taken));
            }
        }
    };
    let workers = rayon::current_num_threads().clamp(1, jobs.len().max(1));
    if workers == 1 {
        work();
    } else {
        rayon::scope(|sc| {
            for _ in 0..workers {
                sc.spawn(|_| work());
            }
        });
    }
    let mut out = Vec::new();
    for slot in slots {
        let Some((r, taken)) = slot.into_inner().ok().flatten() else { break };
        out.push((r, taken));
        if taken {
            break;
        }
    }
    out
}

/// Commands resampled to `steps` steps (nearest in normalized time).
fn resample(commands: &[Vec<f64>], steps: usize) -> Vec<Vec<f64>> {
    let t = commands.len();
    (0..steps).map(|j| commands[((j + 1) * t).div_ceil(steps).saturating_sub(1).min(t - 1)].clone()).collect()
}

/// An initial guess of `steps` commands for a span whose original took `span` steps, of which
/// `commands` (its first segment's, from the same regrasp) are the first: those commands
/// resampled to their share of the steps, then continued at their final velocity.
fn extend(commands: &[Vec<f64>], steps: usize, span: usize) -> Vec<Vec<f64>> {
    let own = (commands.len() * steps).div_ceil(span.max(1)).clamp(1, steps);
    let mut out = resample(commands, own);
    let more = continued(&out, steps - own);
    out.extend(more);
    out
}

/// `steps` commands continuing `prev` at its final velocity.
pub(super) fn continued(prev: &[Vec<f64>], steps: usize) -> Vec<Vec<f64>> {
    let n = prev.len();
    let last = &prev[n - 1];
    let v: Vec<f64> = if n >= 2 {
        last.iter().zip(&prev[n - 2]).map(|(a, b)| a - b).collect()
    } else {
        vec![0.0; last.len()]
    };
    (1..=steps).map(|k| last.iter().zip(&v).map(|(a, b)| a + k as f64 * b).collect()).collect()
}

/// `commands` filtered `times` times by the kernel `[1/4, 1/2, 1/4]` (the ends repeated).
fn low_pass(commands: &[Vec<f64>], times: usize) -> Vec<Vec<f64>> {
    let mut u = commands.to_vec();
    let t = u.len();
    for _ in 0..times {
        u = (0..t)
            .map(|k| {
                let (a, b, c) = (&u[k.saturating_sub(1)], &u[k], &u[(k + 1).min(t - 1)]);
                (0..b.len()).map(|d| 0.25 * a[d] + 0.5 * b[d] + 0.25 * c[d]).collect()
            })
            .collect();
    }
    u
}

/// What the search for the refined segment starting with original segment `i` reads.
pub(super) struct Search<'c, 'p, 't> {
    /// The task's part.
    pub p: &'c RefineProblem<'p>,
    /// The settings of this refinement.
    pub s: &'c RefineSettings,
    /// The barrier weight of the smoothed dynamics.
    pub kappa: f64,
    /// Optimizations by their inputs.
    pub memo: &'c Memo,
    /// Set when the refinement is to stop.
    pub interrupt: &'c AtomicBool,
    /// The original segments.
    pub o: &'c Originals<'t>,
    /// The first original segment of the refined one.
    pub i: usize,
    /// Its start state (the object where the refined segments before it left it).
    pub start: &'c [f64],
}

/// The best rollout found for a refined segment: the last original segment it replaces and
/// its (exact) rollout.
pub(super) type Best = Option<(usize, Rollout)>;

impl Search<'_, '_, '_> {
    /// The commands of original segment `i` (cut).
    fn commands(&self) -> &[Vec<f64>] {
        self.o.trimmed(self.i)
    }

    /// The best refined segment from original segment `i` (see the module documentation) and
    /// the iterations spent on it (up to the first kept candidate, and the low-pass ones).
    pub fn best_span(&self, sim: &mut Simulator<'_>, adm: &mut Admissible<'_>) -> (Best, usize) {
        let (mut best, chosen, mut iterations) = self.first_kept(sim);
        // The chosen span and horizon again from low-pass filtered commands: the smoothest kept.
        if let Some((j, h)) = chosen
            && !self.commands().is_empty()
        {
            iterations += self.smoothest(sim, adm, j, h, &mut best);
        }
        (best, iterations)
    }

    /// Candidates `(j, h)`: spans `i..=j`, the longest first (one optimized segment from this
    /// start to segment `j`'s end, the goal for the last, dropping the regrasps in between), each
    /// at the horizons `shorten` of its steps, the shortest first, then its own.
    fn candidates(&self) -> Vec<(usize, usize)> {
        let (i, o, s) = (self.i, self.o, self.s);
        let mut candidates: Vec<(usize, usize)> = Vec::new();
        for j in (i..o.segs.len().min(i + s.merge)).rev() {
            let span = o.span_steps(i, j);
            if span == 0 || (j > i && o.segs[i + 1..=j].iter().all(|s| s.commands.is_empty())) {
                continue;
            }
            let mut horizons: Vec<usize> =
                s.shorten.iter().map(|f| ((f * span as f64).ceil() as usize).clamp(1, span)).collect();
            horizons.push(span);
            horizons.dedup();
            candidates.extend(horizons.into_iter().map(|h| (j, h)));
        }
        candidates
    }

    /// One candidate optimized from the original commands filtered `filter` times (memoized).
    fn run(
        &self,
        sim: &mut Simulator<'_>,
        &(j, h, filter): &Job,
        cancel: Cancel<'_>,
    ) -> Result<Optimized, Cancelled> {
        let (p, o, start, kappa) = (self.p, self.o, self.start, self.kappa);
        let (target, accept) = o.aim(p, j);
        let commands = self.commands();
        let u0 = if commands.is_empty() {
            vec![start[o.no..].to_vec(); h]
        } else {
            low_pass(&extend(commands, h, o.span_steps(self.i, j)), filter)
        };
        let (radius, stop) = (RADIUS * accept, span_stop(accept));
        let key = memo_key(&[kappa, radius, accept], &target, start, &u0);
        let objective = Objective::new(p, self.s, kappa, &target, radius, stop);
        self.memo.get_or(key, || optimize(sim, &objective, start, &u0, cancel))
    }

    /// Whether `xs` ends within reach of the target of a span ending with segment `j`, the next
    /// regrasp admissible.
    fn reaches(&self, adm: &mut Admissible<'_>, j: usize, xs: &[Vec<f64>]) -> bool {
        let (target, accept) = self.o.aim(self.p, j);
        let end = xs.last().map_or(self.start, |x| &x[..]);
        target.distance(end) <= accept + 1e-12
            && self.o.next_regrasp(j, end).is_none_or(|q| self.p.admissible(adm, &q, self.o.no))
    }

    /// Whether a candidate's result is kept: it reaches, and is shorter or smoother than the
    /// original span.
    fn kept(&self, adm: &mut Admissible<'_>, &(j, h, _): &Job, out: &Optimized) -> bool {
        let Some(((xs, us), _, _)) = out else { return false };
        (h < self.o.span_steps(self.i, j) || smoothness(us) <= self.o.span_smoothness(self.i, j))
            && self.reaches(adm, j, xs)
    }

    /// Kept after the replay under the exact step, which replaces `out` (checked first on the
    /// fast rollout, which agrees with it to about the solver tolerance: most candidates fail).
    fn kept_exactly(
        &self,
        sim: &mut Simulator<'_>,
        adm: &mut Admissible<'_>,
        job: &Job,
        out: &mut Optimized,
    ) -> bool {
        if !self.kept(adm, job, out) {
            return false;
        }
        *out = replayed(sim, self.p, self.start, out);
        self.kept(adm, job, out)
    }

    /// A worker's state: a copy of `sim` and its own admissibility check.
    fn worker<'m>(&self, sim: &Simulator<'m>) -> Worker<'m> {
        (sim.clone(), Admissible::new(sim.model(), self.p.limits.clone(), 0.0))
    }

    /// The first kept candidate in candidate order (so the result does not depend on the thread
    /// count), its span and horizon, and the iterations counted up to it.
    fn first_kept(&self, sim: &Simulator<'_>) -> (Best, Option<(usize, usize)>, usize) {
        let jobs: Vec<Job> = self.candidates().into_iter().map(|(j, h)| (j, h, 0)).collect();
        let run = |w: &mut Worker<'_>, job: &Job, cancel: Cancel<'_>| self.run(&mut w.0, job, cancel);
        let kept = |w: &mut Worker<'_>, job: &Job, out: &mut Optimized| {
            self.kept_exactly(&mut w.0, &mut w.1, job, out)
        };
        let (mut best, mut chosen, mut iterations) = (None, None, 0);
        let results = first_taken(|| self.worker(sim), &jobs, self.interrupt, run, kept);
        for (&(j, h, _), (out, taken)) in jobs.iter().zip(results) {
            let Some((r, _, it)) = out else { continue };
            iterations += it;
            if taken {
                best = Some((j, r));
                chosen = Some((j, h));
            }
        }
        (best, chosen, iterations)
    }

    /// The span `i..=j` at horizon `h` optimized again from each low-pass filtered guess: `best`
    /// becomes the smoothest kept result. The iterations spent.
    fn smoothest(
        &self,
        sim: &mut Simulator<'_>,
        adm: &mut Admissible<'_>,
        j: usize,
        h: usize,
        best: &mut Best,
    ) -> usize {
        let jobs: Vec<Job> = self.s.low_pass.iter().map(|&f| (j, h, f)).collect();
        let run = |w: &mut Worker<'_>, job: &Job, cancel: Cancel<'_>| self.run(&mut w.0, job, cancel);
        let never = |_: &mut _, _: &_, _: &mut _| false;
        let results = first_taken(|| self.worker(sim), &jobs, self.interrupt, run, never);
        let mut iterations = 0;
        for (job, (mut out, _)) in jobs.iter().zip(results) {
            let Some((r, _, it)) = &out else { continue };
            iterations += it;
            let smoother =
                |r: &Rollout| best.as_ref().is_some_and(|(_, b)| smoothness(&r.1) < smoothness(&b.1));
            if smoother(r)
                && self.kept_exactly(sim, adm, job, &mut out)
                && out.as_ref().is_some_and(|(r, _, _)| smoother(r))
            {
                *best = out.map(|(r, _, _)| (j, r));
            }
        }
        iterations
    }

    /// Not refined, but started where the original did not (a refined segment before it moved
    /// the object): the original end tracked with the original horizon, no smoothing term, so
    /// that the next regrasp stays admissible; the rollout when it reaches, and the iterations.
    pub fn repair(&self, sim: &mut Simulator<'_>, adm: &mut Admissible<'_>) -> (Best, usize) {
        let (target, accept) = self.o.aim(self.p, self.i);
        let objective = Objective {
            lambda: 0.0,
            ..Objective::new(self.p, self.s, self.kappa, &target, RADIUS * accept, CONVERGE)
        };
        let cancel = Cancel::on_interrupt(self.interrupt);
        let out = optimize(sim, &objective, self.start, self.commands(), cancel).ok().flatten();
        let iterations = out.as_ref().map_or(0, |(_, _, it)| *it);
        match replayed(sim, self.p, self.start, &out) {
            Some(((xs, us), _, _)) if self.reaches(adm, self.i, &xs) => {
                (Some((self.i, (xs, us))), iterations)
            }
            _ => (None, iterations),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The results up to the first taken job, whatever the thread count; later jobs that see the
    /// cancellation stop, and none before the taken one is cancelled.
    #[test]
    fn first_taken_returns_the_jobs_up_to_the_first_taken_one() {
        let jobs: Vec<usize> = (0..40).collect();
        let never = AtomicBool::new(false);
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let cancelled = AtomicUsize::new(0);
            let out = pool.install(|| {
                first_taken(
                    || 0usize,
                    &jobs,
                    &never,
                    |calls, &k, cancel| {
                        *calls += 1;
                        // Work in slices, checking for cancellation like `optimize` does.
                        for _ in 0..200 {
                            if cancel.check().is_err() {
                                cancelled.fetch_add(1, Ordering::Relaxed);
                                return Err(Cancelled);
                            }
                            std::hint::black_box((0..100).sum::<usize>());
                        }
                        Ok(k * k)
                    },
                    |_, &k, r| {
                        *r += 1;
                        k % 7 == 5
                    },
                )
            });
            let expect: Vec<(usize, bool)> = (0..=5).map(|k| (k * k + 1, k == 5)).collect();
            assert_eq!(out, expect, "{threads} threads");
            if threads == 1 {
                assert_eq!(cancelled.load(Ordering::Relaxed), 0, "one worker stops at the taken job");
            }
        }
        // None taken: every job's result, in order.
        let out = first_taken(|| (), &jobs[..4], &never, |_, &k, _| Ok(k), |_, _, _| false);
        assert_eq!(out, vec![(0, false), (1, false), (2, false), (3, false)]);
    }

    /// Once the interrupt is set, the jobs see it (a job checking for cancellation stops) and
    /// the results end at the first job that did not finish (one worker: in job order).
    #[test]
    fn first_taken_stops_its_jobs_once_interrupted() {
        let jobs: Vec<usize> = (0..10).collect();
        let interrupt = AtomicBool::new(false);
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let calls = AtomicUsize::new(0);
        let out = pool.install(|| {
            first_taken(
                || (),
                &jobs,
                &interrupt,
                |_, &k, cancel| {
                    calls.fetch_add(1, Ordering::Relaxed);
                    if k == 3 {
                        interrupt.store(true, Ordering::Relaxed);
                    }
                    cancel.check().map(|()| k)
                },
                |_, _, _| false,
            )
        });
        assert_eq!(out, vec![(0, false), (1, false), (2, false)]);
        assert_eq!(calls.load(Ordering::Relaxed), 4, "no job starts after the interrupt");
    }

    #[test]
    fn low_pass_removes_a_zig_zag_and_keeps_a_ramp() {
        let zig: Vec<Vec<f64>> =
            (0..10).map(|k| vec![if k % 2 == 0 { 0.3 } else { -0.3 }, -0.1 * k as f64]).collect();
        let once = low_pass(&zig, 1);
        assert!(smoothness(&once) < 0.1 * smoothness(&zig), "{} vs {}", smoothness(&once), smoothness(&zig));
        // The ramp (second coordinate) is kept inside, where the kernel is symmetric.
        for k in 1..9 {
            assert!((once[k][1] + 0.1 * k as f64).abs() < 1e-12);
        }
        assert_eq!(low_pass(&zig, 0), zig);
    }
}
