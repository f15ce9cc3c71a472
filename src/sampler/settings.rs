//! Settings of the goal-conditioned contact sampler (the task file's `[sampler]` section).

use crate::model::named_enum;
use crate::model::{FieldError, check_bounds, check_positive};
use serde::{Deserialize, Serialize};

named_enum! {
    /// Gradient estimator.
    pub enum Method ("sampler method") {
        /// First order: the gradient of the cost under the smoothed dynamics at `u = q`
        /// (report eq. 16).
        Analytic = "analytic",
        /// Zeroth order: randomized smoothing of the cost over exact rollouts (report eq. 5-8).
        Randomized = "randomized",
    }
}

named_enum! {
    /// How the randomized estimator aggregates the rolled-out costs.
    pub enum Aggregation ("sampler aggregation") {
        /// The mean (report eq. 7-8, Stein's lemma with the sample-mean baseline).
        Mean = "mean",
        /// A soft minimum `-T log mean exp(-d / T)` with `T = min_temperature * std(d)`: tends to the
        /// minimum as the temperature goes to 0 (report roadmap item 6); its Stein gradient
        /// `-(T / sigma_q^2) sum_i w_i (v_i - mean v)` with softmax weights `w_i` moves towards the
        /// best perturbations.
        Min = "min",
    }
}

named_enum! {
    /// The command under which the analytic estimator evaluates the cost.
    pub enum Command ("sampler command") {
        /// The nominal command `u = q` (relative command `u_r = 0`; report Sec. V).
        Nominal = "nominal",
        /// The capped least-squares command `u = q + u_r*(q)` of the one-step trajectory
        /// optimization towards the goal (the n-best metric's command, report Sec. VII item 1); the
        /// gradient is eq. 16 evaluated at that command with `u_r*` held fixed: exact only where
        /// the cap is active in every coordinate (see [`super::Analytic`]).
        Capped = "capped",
    }
}

named_enum! {
    /// Descent update.
    pub enum Optimizer ("sampler optimizer") {
        /// Plain gradient descent `q <- q - step_size * g`.
        Gd = "gd",
        /// Adam (Kingma and Ba) with learning rate `step_size`.
        Adam = "adam",
    }
}

named_enum! {
    /// Annealing of the smoothing during descent (report roadmap item 4).
    pub enum Schedule ("sampler schedule") {
        /// Constant `kappa`, `sigma_q`, `sigma_u`.
        None = "none",
        /// Geometric interpolation from the start values at the first iteration to `kappa_final`
        /// (analytic) and `sigma_final_scale * sigma` (randomized) at the last.
        Geometric = "geometric",
    }
}

/// `[sampler]`: every parameter of the contact sampler.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplerSettings {
    /// Gradient estimator: `analytic` or `randomized`.
    pub method: Method,
    /// Number of initial samples `M` (rejection-sampled, admissible), >= 1.
    pub samples: usize,
    /// Descent iterations per sample, >= 0.
    pub iterations: usize,
    /// Number `N` of lowest-cost results returned (and of the n-best metric), >= 1.
    pub best: usize,
    /// Standard deviation of the position perturbations `v` (m or rad), > 0 (randomized).
    pub sigma_q: f64,
    /// Standard deviation of the command perturbations `w` (m or rad), > 0 (randomized).
    pub sigma_u: f64,
    /// Number of perturbation pairs `(v, w)` per gradient estimate, >= 2 (randomized).
    pub pairs: usize,
    /// Sub-steps per rollout of a perturbed command (report Fig. 5), >= 1 (randomized).
    pub increments: usize,
    /// Aggregation of the rolled-out costs: `mean` or `min` (randomized).
    pub aggregation: Aggregation,
    /// Soft-min temperature relative to the standard deviation of the costs, > 0 (`min` only).
    pub min_temperature: f64,
    /// Barrier weight of the smoothed dynamics (velocity units), > 0 (analytic).
    pub kappa: f64,
    /// Command of the analytic cost: `nominal` (`u = q`) or `capped` (`u = q + u_r*`, with the
    /// task's `[trajopt]` cap).
    pub command: Command,
    /// Step size `h_gd` of gradient descent, or Adam's learning rate (m or rad per unit of
    /// gradient for `gd`; m or rad per step for `adam`), > 0.
    pub step_size: f64,
    /// Update rule: `gd` or `adam`.
    pub optimizer: Optimizer,
    /// Adam's first-moment decay, in [0, 1).
    pub adam_beta1: f64,
    /// Adam's second-moment decay, in [0, 1).
    pub adam_beta2: f64,
    /// Adam's denominator offset, > 0.
    pub adam_epsilon: f64,
    /// Smoothing schedule: `none` or `geometric`.
    pub schedule: Schedule,
    /// Final barrier weight of the geometric schedule (analytic), > 0.
    pub kappa_final: f64,
    /// Final factor on `sigma_q` and `sigma_u` of the geometric schedule (randomized), > 0.
    pub sigma_final_scale: f64,
    /// Admissible configurations keep every signed distance at least this (m), >= -0.01: a
    /// positive margin keeps a gap, a negative one admits penetration up to its size (a grasp
    /// that already overlaps by a fraction of a millimetre, as the Allegro task's start).
    pub margin: f64,
    /// Workspace of the robot coordinates, `[lower, upper]` each (m or rad), intersected with the
    /// joint limits; omitted: the joint limits.
    pub workspace: Option<Vec<[f64; 2]>>,
    /// Per robot coordinate, the object coordinate (by name) the workspace is centred on, or
    /// `""` for a fixed workspace: `["box_x", "box_y"]` makes the pusher's workspace a square
    /// around the box wherever it is.
    pub workspace_relative_to: Option<Vec<String>>,
    /// When set, initial samples must also be within this distance of contact: their smallest
    /// signed distance is at most this (m), > 0. Omitted: uniform over the admissible set
    /// (report Alg. 1). The planner's goal-conditioned regrasps start in contact.
    pub initial_contact_distance: Option<f64>,
    /// A returned sample counts as in contact when its smallest signed distance between a robot
    /// and an object geometry is at most this (m), > 0. The default 0.01 m is where the smoothed
    /// force becomes significant: at `kappa = 100` the force along a ray, `1 / (kappa phi)`, is
    /// then at least 1 N, enough to move the 5 kg box of planar pushing by 2 mm in a 0.1 s step.
    pub contact_distance: f64,
    /// Rejection-sampling attempts per requested sample before giving up, >= 1.
    pub max_attempts: usize,
    /// Rejection with repair: after a penetrating draw, redraw only the robot coordinates that
    /// move the deepest penetrating pair (a full redraw every 64 attempts), instead of every
    /// coordinate. For many-jointed robots around an object (a hand holding a ball), where a
    /// uniform draw of every joint almost never misses the object; the samples are then no longer
    /// uniform over the admissible set. Default off.
    pub repair: bool,
    /// Halvings of a descent step that would leave the admissible set before the sample stays
    /// where it is, >= 0.
    pub max_backtracks: usize,
}

impl Default for SamplerSettings {
    fn default() -> Self {
        SamplerSettings {
            method: Method::Analytic,
            samples: 50,
            iterations: 700,
            best: 5,
            sigma_q: 0.1,
            sigma_u: 0.1,
            pairs: 100,
            increments: 1,
            aggregation: Aggregation::Mean,
            min_temperature: 0.1,
            kappa: 100.0,
            command: Command::Nominal,
            step_size: 0.01,
            optimizer: Optimizer::Adam,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_epsilon: 1e-8,
            schedule: Schedule::None,
            kappa_final: 1000.0,
            sigma_final_scale: 0.3,
            margin: 0.0,
            workspace: None,
            workspace_relative_to: None,
            initial_contact_distance: None,
            contact_distance: 0.01,
            max_attempts: 10000,
            repair: false,
            max_backtracks: 4,
        }
    }
}

impl SamplerSettings {
    /// The workspace box of the robot coordinates with the object at `x`: the joint limits
    /// intersected with `workspace` (offset by the object coordinates of `workspace_relative_to`).
    pub fn bounds(&self, model: &crate::model::Model, x: &[f64]) -> Vec<[f64; 2]> {
        let lim = model.robot_limits();
        let Some(w) = &self.workspace else { return lim };
        let names = model.coordinate_names();
        lim.iter()
            .zip(w)
            .enumerate()
            .map(|(k, (l, w))| {
                let off = self
                    .workspace_relative_to
                    .as_ref()
                    .and_then(|r| names[..model.n_u_obj].iter().position(|n| *n == r[k]))
                    .map_or(0.0, |i| x[i]);
                [l[0].max(w[0] + off), l[1].min(w[1] + off)]
            })
            .collect()
    }

    /// Checks every field's range against the model (robot coordinates, object names).
    pub fn validate_for(&self, model: &crate::model::Model) -> Result<(), FieldError> {
        self.validate(model.n_a)?;
        if let Some(r) = &self.workspace_relative_to {
            if self.workspace.is_none() {
                return Err(FieldError::missing(
                    "sampler.workspace",
                    "workspace_relative_to needs a workspace",
                ));
            }
            if r.len() != model.n_a {
                return Err(FieldError::new(
                    "sampler.workspace_relative_to",
                    r,
                    format!("expected {} names (one per robot coordinate, \"\" for none)", model.n_a),
                ));
            }
            let names = model.coordinate_names();
            for (k, n) in r.iter().enumerate() {
                if !n.is_empty() && !names[..model.n_u_obj].contains(n) {
                    return Err(FieldError::new(
                        format!("sampler.workspace_relative_to[{k}]"),
                        n,
                        format!("not an object coordinate (one of {})", names[..model.n_u_obj].join(", ")),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks every field's range; `n_a` is the number of robot coordinates.
    pub fn validate(&self, n_a: usize) -> Result<(), FieldError> {
        let at_least = |f: &str, v: usize, min: usize| {
            if v < min {
                Err(FieldError::new(format!("sampler.{f}"), v, format!("must be >= {min}")))
            } else {
                Ok(())
            }
        };
        at_least("samples", self.samples, 1)?;
        at_least("best", self.best, 1)?;
        at_least("pairs", self.pairs, 2)?;
        at_least("increments", self.increments, 1)?;
        at_least("max_attempts", self.max_attempts, 1)?;
        check_positive("sampler.sigma_q", self.sigma_q)?;
        check_positive("sampler.sigma_u", self.sigma_u)?;
        check_positive("sampler.min_temperature", self.min_temperature)?;
        check_positive("sampler.kappa", self.kappa)?;
        check_positive("sampler.step_size", self.step_size)?;
        check_positive("sampler.adam_epsilon", self.adam_epsilon)?;
        check_positive("sampler.kappa_final", self.kappa_final)?;
        check_positive("sampler.sigma_final_scale", self.sigma_final_scale)?;
        if !(self.margin.is_finite() && self.margin >= -0.01) {
            return Err(FieldError::new(
                "sampler.margin",
                self.margin,
                "must be finite and >= -0.01 (m; a negative margin admits penetration up to its size)",
            ));
        }
        check_positive("sampler.contact_distance", self.contact_distance)?;
        for (f, b) in [("adam_beta1", self.adam_beta1), ("adam_beta2", self.adam_beta2)] {
            if !(b.is_finite() && (0.0..1.0).contains(&b)) {
                return Err(FieldError::new(format!("sampler.{f}"), b, "must be in [0, 1)"));
            }
        }
        if let Some(d) = self.initial_contact_distance {
            check_positive("sampler.initial_contact_distance", d)?;
        }
        if let Some(w) = &self.workspace {
            check_bounds("sampler.workspace", w, n_a, "one per robot coordinate")?;
        }
        Ok(())
    }

    /// Barrier weight at iteration `k` of `n`.
    pub fn kappa_at(&self, k: usize, n: usize) -> f64 {
        match self.schedule {
            Schedule::None => self.kappa,
            Schedule::Geometric => self.kappa * (self.kappa_final / self.kappa).powf(fraction(k, n)),
        }
    }

    /// Scale of `sigma_q`, `sigma_u` at iteration `k` of `n`.
    pub fn sigma_scale_at(&self, k: usize, n: usize) -> f64 {
        match self.schedule {
            Schedule::None => 1.0,
            Schedule::Geometric => self.sigma_final_scale.powf(fraction(k, n)),
        }
    }
}

fn fraction(k: usize, n: usize) -> f64 {
    if n <= 1 { 1.0 } else { (k as f64 / (n - 1) as f64).min(1.0) }
}
