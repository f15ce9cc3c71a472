//! The contact sampler (report Alg. 1): rejection-sample admissible robot configurations, descend
//! on each in parallel, keep the lowest-cost results.

use super::admissible::Admissible;
use super::estimator::{Analytic, Estimate, GradientEstimator, Randomized};
use super::optimizer::Descent;
use super::settings::{Method, SamplerSettings};
use crate::dynamics::DynamicsSettings;
use crate::goal::GoalCost;
use crate::model::Model;
use crate::text::vector;
use crate::trajopt::TrajoptSettings;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::time::Instant;

/// What to sample for.
#[derive(Clone, Copy, Debug)]
pub struct SamplerProblem<'a> {
    /// The system.
    pub model: &'a Model,
    /// Its dynamics settings.
    pub dynamics: &'a DynamicsSettings,
    /// Object pose `x` (`n_u_obj` values, `q` coordinates; quaternions of unit norm within
    /// [`crate::model::QUATERNION_NORM_TOLERANCE`], normalized before use).
    pub x: &'a [f64],
    /// Goal cost on the object pose.
    pub goal: &'a GoalCost,
    /// Sampler parameters.
    pub settings: &'a SamplerSettings,
    /// The one-step trajectory optimization (cap of the `capped` command).
    pub trajopt: &'a TrajoptSettings,
}

/// One sample's descent.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleTrace {
    /// Initial robot configuration.
    pub initial: Vec<f64>,
    /// Final robot configuration.
    pub final_q: Vec<f64>,
    /// The estimator's cost at the initial configuration.
    pub initial_cost: f64,
    /// The estimator's cost at the final configuration.
    pub cost: f64,
    /// Robot configurations per iteration (initial first; empty unless recorded).
    pub trajectory: Vec<Vec<f64>>,
    /// Estimator costs per iteration (initial first; empty unless recorded).
    pub costs: Vec<f64>,
    /// Failed dynamics evaluations.
    pub failures: usize,
    /// Iterations whose step would have left the admissible set even after backtracking.
    pub blocked_steps: usize,
    /// Smallest signed distance between the robot and the object at the final configuration (m;
    /// `inf` when no robot-object pair is within the contact detection distance).
    pub signed_distance: f64,
    /// Whether the final configuration is in contact: `signed_distance` at most the settings'
    /// `contact_distance`.
    pub in_contact: bool,
}

/// The result of a sampler run.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerRun {
    /// Every sample that found an admissible start, in sampling order.
    pub samples: Vec<SampleTrace>,
    /// Samples whose rejection sampling found no admissible start in `max_attempts` tries (an
    /// outcome, not an error: the other samples still descend).
    pub no_admissible_start: usize,
    /// Sample indices from lowest to highest final cost.
    pub ranking: Vec<usize>,
    /// Wall time of the run (s).
    pub time_s: f64,
}

impl SamplerRun {
    /// Indices of the `n` lowest-cost samples.
    pub fn best(&self, n: usize) -> &[usize] {
        &self.ranking[..n.min(self.ranking.len())]
    }
    /// Total failed dynamics evaluations.
    pub fn failures(&self) -> usize {
        self.samples.iter().map(|s| s.failures).sum()
    }
    /// Fraction of the samples whose final configuration is in contact (`NaN` without samples).
    pub fn contact_fraction(&self) -> f64 {
        self.samples.iter().filter(|s| s.in_contact).count() as f64 / self.samples.len() as f64
    }
}

/// Bad input to the sampler (numerical outcomes, including samples without an admissible start,
/// are counted in the [`SamplerRun`]).
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum SamplerError {
    /// Inputs of the wrong length or non-finite, or invalid settings.
    #[error("{0}")]
    Input(String),
}

/// The RNG of sample `m` for `seed`: one ChaCha stream per sample, so results do not depend on
/// the thread count or on the order the samples run in.
pub fn sample_rng(seed: u64, m: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(m as u64 + 1);
    rng
}

/// Runs the sampler. `record` keeps every iterate (for logs and plots); `progress` is called once
/// per finished sample.
pub fn run(
    p: &SamplerProblem<'_>,
    seed: u64,
    record: bool,
    progress: Option<&(dyn Fn() + Sync)>,
) -> Result<SamplerRun, SamplerError> {
    let m = p.model;
    let layout = m.object_layout();
    if p.x.len() != m.n_u_obj || !p.x.iter().all(|v| v.is_finite()) || layout.check_quaternions(p.x).is_err()
    {
        return Err(SamplerError::Input(format!(
            "x = {}: expected {} finite object coordinates (unit quaternions)",
            vector(p.x),
            m.n_u_obj
        )));
    }
    if p.goal.goal.len() != m.n_u_obj
        || !p.goal.goal.iter().all(|v| v.is_finite())
        || p.goal.layout != layout
        || p.goal.weights.len() != m.n_v_obj
    {
        return Err(SamplerError::Input(format!(
            "goal = {}: expected {} finite object coordinates and {} weights, the model's object layout",
            vector(&p.goal.goal),
            m.n_u_obj,
            m.n_v_obj
        )));
    }
    // The object pose with its quaternions normalized (unchanged for planar objects).
    let mut x = p.x.to_vec();
    layout.normalize(&mut x);
    let p = &SamplerProblem { x: &x, ..*p };
    p.settings.validate_for(m).map_err(|e| SamplerError::Input(e.to_string()))?;
    let t0 = Instant::now();
    let samples: Vec<Option<SampleTrace>> = match p.settings.method {
        Method::Analytic => {
            run_all(p, seed, record, progress, || Analytic::new(m, p.dynamics, p.goal, p.settings, p.trajopt))
        }
        Method::Randomized => {
            run_all(p, seed, record, progress, || Randomized::new(m, p.dynamics, p.goal, p.settings))
        }
    };
    let no_admissible_start = samples.iter().filter(|s| s.is_none()).count();
    let samples: Vec<SampleTrace> = samples.into_iter().flatten().collect();
    let mut ranking: Vec<usize> = (0..samples.len()).collect();
    ranking.sort_by(|&a, &b| samples[a].cost.total_cmp(&samples[b].cost).then(a.cmp(&b)));
    Ok(SamplerRun { samples, no_admissible_start, ranking, time_s: t0.elapsed().as_secs_f64() })
}

fn run_all<E: GradientEstimator, F: Fn() -> E + Sync + Send>(
    p: &SamplerProblem<'_>,
    seed: u64,
    record: bool,
    progress: Option<&(dyn Fn() + Sync)>,
    make: F,
) -> Vec<Option<SampleTrace>> {
    let bounds = p.settings.bounds(p.model, p.x);
    (0..p.settings.samples)
        .into_par_iter()
        .map_init(
            || (make(), Admissible::new(p.model, bounds.clone(), p.settings.margin)),
            |(est, adm), k| {
                let r = descend(p, est, adm, seed, k, record);
                if let Some(f) = progress {
                    f();
                }
                r
            },
        )
        .collect()
}

/// Descends from sample `k`'s rejection-sampled start; `None` when it found none.
fn descend<E: GradientEstimator>(
    p: &SamplerProblem<'_>,
    est: &mut E,
    adm: &mut Admissible<'_>,
    seed: u64,
    k: usize,
    record: bool,
) -> Option<SampleTrace> {
    let s = p.settings;
    let mut rng = sample_rng(seed, k);
    let initial = adm.sample_with(p.x, &mut rng, s.max_attempts, s.initial_contact_distance, s.repair)?;
    let n = s.iterations;
    let mut q = initial.clone();
    let mut e = Estimate::default();
    let mut step = vec![0.0; q.len()];
    let mut opt = Descent::new(s, q.len());
    let mut trace = SampleTrace {
        initial: initial.clone(),
        final_q: Vec::new(),
        initial_cost: f64::INFINITY,
        cost: f64::INFINITY,
        trajectory: Vec::new(),
        costs: Vec::new(),
        failures: 0,
        blocked_steps: 0,
        signed_distance: f64::INFINITY,
        in_contact: false,
    };
    for it in 0..=n {
        est.estimate(p.x, &q, it.min(n.saturating_sub(1)), n, &mut rng, &mut e);
        trace.failures += e.failures;
        if it == 0 {
            trace.initial_cost = e.cost;
        }
        if record {
            trace.trajectory.push(q.clone());
            trace.costs.push(e.cost);
        }
        if it == n {
            trace.cost = e.cost;
            break;
        }
        if e.cost.is_finite() && e.grad.iter().all(|g| g.is_finite()) {
            opt.step(&e.grad, &mut step);
            if !adm.descend(p.x, &mut q, &step, s.max_backtracks) {
                trace.blocked_steps += 1;
            }
        }
    }
    trace.signed_distance = adm.object_phi(p.x, &q);
    trace.in_contact = trace.signed_distance <= s.contact_distance;
    trace.final_q = q;
    Some(trace)
}
