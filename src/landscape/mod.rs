//! Cost landscapes (report Figs. 1-5, 10-12): the sampler's cost over a grid of two robot
//! coordinates (the others fixed), with cells outside the joint limits and penetrating cells
//! masked, each kind counted and marked apart.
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
    /// Cells whose deepest pair is below this signed distance (m) are masked as penetrating:
    /// 0 masks any penetration; the sampler's (possibly negative) margin admits what the
    /// sampler admits.
    pub margin: f64,
}

/// Bad input to [`compute`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LandscapeError {
    /// A coordinate of the fixed robot configuration is outside its joint limits.
    #[error("robot coordinate {coordinate} = {value} is outside its joint limits [{}, {}]", limits[0], limits[1])]
    FixedOutsideLimits {
        /// Name of the coordinate.
        coordinate: String,
        /// Its value (m or rad).
        value: f64,
        /// Its joint limits (m or rad).
        limits: [f64; 2],
    },
    /// Any other inconsistent request (lengths, axes, ranges, resolution, method parameters).
    #[error("{0}")]
    Input(String),
}

impl LandscapeSpec {
    /// Checks the request against `model`: two different axes among the robot coordinates, one
    /// `base` value per robot coordinate, each finite and within its joint limits (the two axis
    /// entries too, although every cell overwrites them), finite increasing ranges, a
    /// resolution in [2, 2000] and method parameters in their ranges.
    pub fn validate(&self, model: &Model) -> Result<(), LandscapeError> {
        let input = |m: String| Err(LandscapeError::Input(m));
        let names = model.coordinate_names();
        let robot = &names[model.n_u_obj..];
        if self.axes.iter().any(|&a| a >= model.n_a) || self.axes[0] == self.axes[1] {
            return input(format!(
                "axes = [{}, {}]: expected two different robot coordinate indices below {}",
                self.axes[0], self.axes[1], model.n_a
            ));
        }
        if self.base.len() != model.n_a {
            return input(format!(
                "base has {} values, expected {} ({})",
                self.base.len(),
                model.n_a,
                robot.join(", ")
            ));
        }
        for ((v, l), name) in self.base.iter().zip(model.robot_limits()).zip(robot) {
            if !(v.is_finite() && *v >= l[0] && *v <= l[1]) {
                return Err(LandscapeError::FixedOutsideLimits {
                    coordinate: name.clone(),
                    value: *v,
                    limits: l,
                });
            }
        }
        for (k, r) in self.ranges.iter().enumerate() {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                return input(format!(
                    "range of {} = [{}, {}]: must be finite and increasing",
                    robot[self.axes[k]], r[0], r[1]
                ));
            }
        }
        if !(2..=2000).contains(&self.resolution) {
            return input(format!("resolution = {}: must be in [2, 2000]", self.resolution));
        }
        match self.method {
            LandscapeMethod::Analytic { kappa } if !(kappa.is_finite() && kappa > 0.0) => {
                input(format!("kappa = {kappa}: must be finite and > 0"))
            }
            LandscapeMethod::Randomized { sigma_u, .. } if !(sigma_u.is_finite() && sigma_u > 0.0) => {
                input(format!("sigma_u = {sigma_u}: must be finite and > 0"))
            }
            LandscapeMethod::Randomized { samples, increments, .. } if samples == 0 || increments == 0 => {
                input(format!("samples = {samples}, increments = {increments}: both must be >= 1"))
            }
            _ => Ok(()),
        }
    }
}

/// What a landscape cell holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CellState {
    /// A finite cost.
    Value,
    /// Masked: the robot penetrates the object or itself.
    Penetrating,
    /// Masked: an axis coordinate is outside its joint limits.
    OutsideLimits,
    /// The dynamics evaluations of the cell failed (no value).
    Failed,
}

/// A computed landscape.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Landscape {
    /// Cell-centre coordinates of the horizontal axis.
    pub xs: Vec<f64>,
    /// Cell-centre coordinates of the vertical axis.
    pub ys: Vec<f64>,
    /// Costs, row-major over the vertical then the horizontal axis (index `iy * nx + ix`, the
    /// cell at `(xs[ix], ys[iy])`); `NaN` where masked or failed.
    pub values: Vec<f64>,
    /// What each cell holds, same indexing as `values`.
    pub cells: Vec<CellState>,
    /// Masked cells: `penetrating + outside_limits`.
    pub masked: usize,
    /// Cells where the robot penetrates the object or itself.
    pub penetrating: usize,
    /// Cells outside the joint limits of an axis coordinate (not evaluated).
    pub outside_limits: usize,
    /// Cells whose dynamics evaluations failed.
    pub failed: usize,
    /// Wall time (s).
    pub time_s: f64,
}

impl Landscape {
    /// Cells with a finite cost.
    pub fn finite_cells(&self) -> usize {
        self.cells.iter().filter(|c| **c == CellState::Value).count()
    }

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

/// Min-max rescaling of costs to [0, 1] (report roadmap item 3: landscapes whose differences
/// other than scale show up): `(v - lo) / (hi - lo)` over the finite values, `lo` and `hi` their
/// smallest and largest. Non-finite entries (masked or failed cells) stay NaN. The order of the
/// finite values is kept (ties stay ties); the smallest maps to 0 and the largest to 1. A
/// constant set (`hi == lo`) maps to all zeros, never NaN.
pub fn normalize(values: &[f64]) -> Vec<f64> {
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    let span = hi - lo;
    values
        .iter()
        .map(|&v| {
            if !v.is_finite() {
                f64::NAN
            } else if span > 0.0 && span.is_finite() {
                ((v - lo) / span).clamp(0.0, 1.0)
            } else {
                0.0
            }
        })
        .collect()
}

impl Landscape {
    /// This landscape with its costs rescaled to [0, 1] by [`normalize`] (cells and counts
    /// unchanged).
    pub fn normalized(&self) -> Landscape {
        Landscape { values: normalize(&self.values), ..self.clone() }
    }

    /// Whether every finite cost is the same (a normalized constant landscape is all zeros).
    pub fn is_constant(&self) -> bool {
        let mut finite = self.values.iter().filter(|v| v.is_finite());
        match finite.next() {
            Some(first) => finite.all(|v| v == first),
            None => true,
        }
    }
}

/// Computes a landscape with the object at `x`, in parallel over rows of cells. `progress` is
/// called once per finished row. Cells outside the joint limits are masked without evaluation,
/// then penetrating ones; the request is checked first ([`LandscapeSpec::validate`], and `x`
/// must hold one finite value per object coordinate).
pub fn compute(
    model: &Model,
    dynamics: &DynamicsSettings,
    x: &[f64],
    goal: &GoalCost,
    spec: &LandscapeSpec,
    progress: Option<&(dyn Fn() + Sync)>,
) -> Result<Landscape, LandscapeError> {
    spec.validate(model)?;
    if x.len() != model.n_u_obj || x.iter().any(|v| !v.is_finite()) {
        return Err(LandscapeError::Input(format!(
            "object pose: expected {} finite values, got {}",
            model.n_u_obj,
            x.len()
        )));
    }
    let t0 = Instant::now();
    let limits = model.robot_limits();
    let outside = |k: usize, v: f64| v < limits[spec.axes[k]][0] || v > limits[spec.axes[k]][1];
    let n = spec.resolution;
    let centre = |r: [f64; 2], i: usize| r[0] + (i as f64 + 0.5) * (r[1] - r[0]) / n as f64;
    let xs: Vec<f64> = (0..n).map(|i| centre(spec.ranges[0], i)).collect();
    let ys: Vec<f64> = (0..n).map(|i| centre(spec.ranges[1], i)).collect();
    let bounds = vec![[f64::NEG_INFINITY, f64::INFINITY]; model.n_a];
    let rows: Vec<Vec<(f64, CellState)>> = (0..n)
        .into_par_iter()
        .map_init(
            || {
                (
                    Simulator::new(model, dynamics.clone()),
                    Admissible::new(model, bounds.clone(), spec.margin),
                    StepOutput::default(),
                )
            },
            |(sim, adm, out), iy| {
                let row = (0..n)
                    .map(|ix| {
                        let mut qa = spec.base.clone();
                        qa[spec.axes[0]] = xs[ix];
                        qa[spec.axes[1]] = ys[iy];
                        if outside(0, xs[ix]) || outside(1, ys[iy]) {
                            return (f64::NAN, CellState::OutsideLimits);
                        }
                        if adm.min_phi(x, &qa) < spec.margin {
                            return (f64::NAN, CellState::Penetrating);
                        }
                        match cell(sim, out, x, &qa, goal, spec, iy * n + ix) {
                            Some(v) if v.is_finite() => (v, CellState::Value),
                            _ => (f64::NAN, CellState::Failed),
                        }
                    })
                    .collect();
                if let Some(f) = progress {
                    f();
                }
                row
            },
        )
        .collect();
    let (values, cells): (Vec<f64>, Vec<CellState>) = rows.into_iter().flatten().unzip();
    let count = |state: CellState| cells.iter().filter(|c| **c == state).count();
    let (penetrating, outside_limits, failed) =
        (count(CellState::Penetrating), count(CellState::OutsideLimits), count(CellState::Failed));
    Ok(Landscape {
        xs,
        ys,
        values,
        cells,
        masked: penetrating + outside_limits,
        penetrating,
        outside_limits,
        failed,
        time_s: t0.elapsed().as_secs_f64(),
    })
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
