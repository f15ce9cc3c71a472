//! Cost landscapes (report Figs. 1-5, 10-12): the sampler's cost over a grid of two robot
//! coordinates (the others fixed), with penetrating cells masked.
//!
//! - randomized: roll out the exact dynamics for `samples` commands `u = q + w`,
//!   `w ~ N(0, sigma_u^2 I)`, and aggregate the costs by mean, min or max;
//! - analytic: the cost of the smoothed step under `u = q`.

use crate::dynamics::{DynamicsSettings, Gradients, Simulator, StepOutput, StepRequest, rollout};
use crate::goal::GoalCost;
use crate::model::Model;
use crate::model::named_enum;
use crate::sampler::{Admissible, sample_rng};
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

named_enum! {
    /// How a randomized landscape aggregates the rolled-out costs of a cell.
    pub enum CellAggregation ("landscape aggregation") {
        /// Mean (the zeroth-order surrogate).
        Mean = "mean",
        /// Minimum.
        Min = "min",
        /// Maximum.
        Max = "max",
    }
}

/// The cost evaluated in each cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LandscapeMethod {
    /// Cost of the smoothed step under `u = q`.
    Analytic {
        /// Barrier weight (velocity units), > 0.
        kappa: f64,
    },
    /// Aggregated costs of exact rollouts under `u = q + w`.
    Randomized {
        /// Standard deviation of `w` (m or rad), > 0.
        sigma_u: f64,
        /// Commands per cell, >= 1.
        samples: usize,
        /// Sub-steps per rollout, >= 1.
        increments: usize,
        /// Aggregation.
        aggregation: CellAggregation,
    },
}

/// A landscape request.
#[derive(Clone, Debug)]
pub struct LandscapeSpec {
    /// Indices (within the robot coordinates) of the horizontal and vertical axes.
    pub axes: [usize; 2],
    /// Ranges of the two axes (m or rad).
    pub ranges: [[f64; 2]; 2],
    /// Cells per axis, >= 2.
    pub resolution: usize,
    /// The robot configuration; the two axis coordinates are overwritten per cell.
    pub base: Vec<f64>,
    /// The cost.
    pub method: LandscapeMethod,
    /// Seed of the randomized commands (one stream per cell).
    pub seed: u64,
}

/// A computed landscape.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Landscape {
    /// Cell-centre coordinates of the horizontal axis.
    pub xs: Vec<f64>,
    /// Cell-centre coordinates of the vertical axis.
    pub ys: Vec<f64>,
    /// Costs, row-major (`iy * nx + ix`); `NaN` where masked (penetration) or failed.
    pub values: Vec<f64>,
    /// Masked cells (the robot penetrates the object or itself).
    pub masked: usize,
    /// Cells whose dynamics evaluations failed.
    pub failed: usize,
    /// Wall time (s).
    pub time_s: f64,
}

impl Landscape {
    /// The lowest finite cell: its coordinates `[x, y]` and cost.
    pub fn minimum(&self) -> Option<([f64; 2], f64)> {
        let n = self.xs.len();
        self.values
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, v)| ([self.xs[i % n], self.ys[i / n]], *v))
    }
}

/// Computes a landscape with the object at `x`, in parallel over rows of cells. `progress` is
/// called once per finished row.
pub fn compute(
    model: &Model,
    dynamics: &DynamicsSettings,
    x: &[f64],
    goal: &GoalCost,
    spec: &LandscapeSpec,
    progress: Option<&(dyn Fn() + Sync)>,
) -> Landscape {
    let t0 = Instant::now();
    let n = spec.resolution;
    let centre = |r: [f64; 2], i: usize| r[0] + (i as f64 + 0.5) * (r[1] - r[0]) / n as f64;
    let xs: Vec<f64> = (0..n).map(|i| centre(spec.ranges[0], i)).collect();
    let ys: Vec<f64> = (0..n).map(|i| centre(spec.ranges[1], i)).collect();
    let bounds = vec![[f64::NEG_INFINITY, f64::INFINITY]; model.n_a];
    let rows: Vec<Vec<(f64, bool, bool)>> = (0..n)
        .into_par_iter()
        .map_init(
            || {
                (
                    Simulator::new(model, dynamics.clone()),
                    Admissible::new(model, bounds.clone(), 0.0),
                    StepOutput::default(),
                )
            },
            |(sim, adm, out), iy| {
                let row = (0..n)
                    .map(|ix| {
                        let mut qa = spec.base.clone();
                        qa[spec.axes[0]] = xs[ix];
                        qa[spec.axes[1]] = ys[iy];
                        if adm.min_phi(x, &qa) < 0.0 {
                            return (f64::NAN, true, false);
                        }
                        let v = cell(sim, out, x, &qa, goal, spec, iy * n + ix);
                        (v.unwrap_or(f64::NAN), false, v.is_none())
                    })
                    .collect();
                if let Some(f) = progress {
                    f();
                }
                row
            },
        )
        .collect();
    let mut values = Vec::with_capacity(n * n);
    let (mut masked, mut failed) = (0, 0);
    for row in rows {
        for (v, m, f) in row {
            values.push(v);
            masked += m as usize;
            failed += f as usize;
        }
    }
    Landscape { xs, ys, values, masked, failed, time_s: t0.elapsed().as_secs_f64() }
}

fn cell(
    sim: &mut Simulator<'_>,
    out: &mut StepOutput,
    x: &[f64],
    qa: &[f64],
    goal: &GoalCost,
    spec: &LandscapeSpec,
    index: usize,
) -> Option<f64> {
    let mut q = x.to_vec();
    q.extend_from_slice(qa);
    match spec.method {
        LandscapeMethod::Analytic { kappa } => {
            sim.step_into(&q, qa, &StepRequest::smoothed(kappa, Gradients::None), out).ok()?;
            out.status().is_ok().then(|| goal.cost(&out.q_next))
        }
        LandscapeMethod::Randomized { sigma_u, samples, increments, aggregation } => {
            let mut rng = sample_rng(spec.seed, index);
            let mut u = vec![0.0; qa.len()];
            let (mut sum, mut lo, mut hi, mut ok) = (0.0, f64::INFINITY, f64::NEG_INFINITY, 0usize);
            for _ in 0..samples {
                for (ui, q0) in u.iter_mut().zip(qa) {
                    *ui = q0 + sigma_u * Distribution::<f64>::sample(&StandardNormal, &mut rng);
                }
                if let Ok(r) = rollout(sim, &q, &u, increments, &StepRequest::exact(), out)
                    && r.status.is_ok()
                {
                    let c = goal.cost(&r.q);
                    sum += c;
                    lo = lo.min(c);
                    hi = hi.max(c);
                    ok += 1;
                }
            }
            if ok == 0 {
                return None;
            }
            Some(match aggregation {
                CellAggregation::Mean => sum / ok as f64,
                CellAggregation::Min => lo,
                CellAggregation::Max => hi,
            })
        }
    }
}
