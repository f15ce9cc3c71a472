//! The report's figures (Figs. 1-16 of "Contact Sampling for Contact-Rich Manipulation") as
//! data: one [`FigureSpec`] per figure with its caption, its kind (cost landscape or descent
//! picture) and one [`Panel`] per parameter value the caption shows, each with the report's
//! goal and parameters. `contactplan figures` computes and draws them; this module only says
//! what to compute, so that the table can be listed, filtered (`--only`) and tested.
//!
//! Every figure is on the built-in `planar_pushing` task with the box at the origin. Where the
//! report does not state a value, the table chooses one and the panel title says it (see the
//! README, "The report's figures").

use crate::landscape::{CellAggregation, LandscapeMethod};
use crate::sampler::{Method, Optimizer, SamplerSettings, Schedule};

/// Size of one landscape panel (pixels): a landscape figure of `n` panels is `n * 600` wide and
/// `plot::FIGURE_CAPTION_HEIGHT + 560` high.
pub const LANDSCAPE_PANEL: (u32, u32) = (600, 560);

/// Size of one descent row (pixels): a descent figure of `n` panels is 1500 wide and
/// `plot::FIGURE_CAPTION_HEIGHT + n * 520` high.
pub const DESCENT_ROW: (u32, u32) = (1500, 520);

/// What a figure draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigureKind {
    /// Cost landscapes over the pusher position, one heat map per panel, side by side.
    Landscape,
    /// Gradient descent of the contact sampler (trajectories, cost histogram, cost per
    /// iteration), one row per panel.
    Descent,
}

impl FigureKind {
    /// `landscape` or `descent`.
    pub fn as_str(self) -> &'static str {
        match self {
            FigureKind::Landscape => "landscape",
            FigureKind::Descent => "descent",
        }
    }
}

/// The descent parameters of one panel of a descent figure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DescentParams {
    /// Gradient estimator.
    pub method: Method,
    /// Position perturbation standard deviation (m), > 0 (randomized).
    pub sigma_q: f64,
    /// Command perturbation standard deviation (m), > 0 (randomized).
    pub sigma_u: f64,
    /// Barrier weight (velocity units), > 0 (analytic).
    pub kappa: f64,
    /// The report's step size `h`, used as Adam's step (m per iteration), > 0.
    pub h: f64,
    /// Descent iterations at full scale (the report: 100 randomized, 700 analytic), >= 1.
    pub iterations: usize,
}

/// What one panel computes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PanelKind {
    /// A landscape cell method (its `samples` is the full-scale count, see [`Scale`]).
    Landscape(LandscapeMethod),
    /// A descent run.
    Descent(DescentParams),
}

/// One panel: a goal, the parameters, and the title naming the value the figure varies.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Panel title, e.g. "σ_u = 0.1".
    pub label: String,
    /// Goal object pose `[x, y, theta]` (m, m, rad).
    pub goal: [f64; 3],
    /// What to compute.
    pub kind: PanelKind,
}

/// One of the report's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureSpec {
    /// File stem, `fig01` ... `fig16`.
    pub name: String,
    /// The figure's number in the report, 1-16.
    pub number: u32,
    /// The report's caption, shortened to one line, with the parameters it states.
    pub caption: String,
    /// Landscape or descent.
    pub kind: FigureKind,
    /// The panels, left to right (landscapes) or top to bottom (descents).
    pub panels: Vec<Panel>,
}

/// How much computing a run of the figures does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scale {
    /// Landscape cells per axis, >= 2 (full: 100).
    pub resolution: usize,
    /// Rolled-out commands per randomized landscape cell, >= 1 (full: 100, the report's).
    pub cell_samples: usize,
    /// Initial samples of a descent, >= 1 (full: 50, the report's).
    pub samples: usize,
    /// Perturbation pairs per randomized gradient estimate, >= 2 (full: 100, the report's).
    pub pairs: usize,
    /// Divisor of each panel's iteration count, >= 1 (full: 1).
    pub iteration_divisor: usize,
}

impl Scale {
    /// The report's sizes: 100 x 100 cells, 100 commands per cell, 50 samples, 100 pairs, the
    /// full iteration counts.
    pub const FULL: Scale =
        Scale { resolution: 100, cell_samples: 100, samples: 50, pairs: 100, iteration_divisor: 1 };
    /// A quick preview (and the tests): 24 x 24 cells, 10 commands per cell, 8 samples, 10
    /// pairs, a tenth of the iterations.
    pub const SMALL: Scale =
        Scale { resolution: 24, cell_samples: 10, samples: 8, pairs: 10, iteration_divisor: 10 };

    /// Checks every field against its range; the error names the field and value.
    pub fn validate(&self) -> Result<(), String> {
        if !(2..=2000).contains(&self.resolution) {
            return Err(format!("resolution = {}: must be in [2, 2000]", self.resolution));
        }
        if self.cell_samples == 0 {
            return Err("cell_samples = 0: must be >= 1".into());
        }
        if self.samples == 0 {
            return Err("samples = 0: must be >= 1".into());
        }
        if self.pairs < 2 {
            return Err(format!("pairs = {}: must be >= 2", self.pairs));
        }
        if self.iteration_divisor == 0 {
            return Err("iteration_divisor = 0: must be >= 1".into());
        }
        Ok(())
    }

    /// The landscape method of a panel at this scale (the randomized commands per cell
    /// replaced by [`Scale::cell_samples`]).
    pub fn landscape_method(&self, method: LandscapeMethod) -> LandscapeMethod {
        match method {
            LandscapeMethod::Randomized { sigma_u, increments, aggregation, .. } => {
                LandscapeMethod::Randomized { sigma_u, samples: self.cell_samples, increments, aggregation }
            }
            m => m,
        }
    }

    /// The sampler settings of a descent panel at this scale: `base` (the task's) with the
    /// panel's method, sigmas, kappa and step, Adam, no schedule, uniform initial samples
    /// (report Alg. 1), [`Scale::samples`] samples, [`Scale::pairs`] pairs and the panel's
    /// iterations divided by [`Scale::iteration_divisor`] (at least 1).
    pub fn descent_settings(&self, base: &SamplerSettings, p: &DescentParams) -> SamplerSettings {
        SamplerSettings {
            method: p.method,
            samples: self.samples,
            iterations: (p.iterations / self.iteration_divisor).max(1),
            best: 3.min(self.samples),
            sigma_q: p.sigma_q,
            sigma_u: p.sigma_u,
            pairs: self.pairs,
            increments: 1,
            kappa: p.kappa,
            step_size: p.h,
            optimizer: Optimizer::Adam,
            schedule: Schedule::None,
            initial_contact_distance: None,
            ..base.clone()
        }
    }
}

/// Goals of the report.
const NEAR: [f64; 3] = [0.3, 0.0, 0.0];
const FAR: [f64; 3] = [2.0, 0.0, 0.0];
const TURN: [f64; 3] = [-1.5, -1.5, 1.0];

/// The report's figure numbers in order with the table's specification of each.
pub fn figures() -> Vec<FigureSpec> {
    let mut all = randomized_landscapes();
    all.extend(zeroth_order_descents());
    all.extend(analytic_landscapes());
    all.extend(first_order_descents());
    all
}

/// The sigma_u values the report varies.
const SIGMAS_U: [f64; 3] = [0.01, 0.1, 0.3];
/// The kappa values the report varies.
const KAPPAS: [f64; 3] = [1000.0, 100.0, 10.0];

/// A randomized-smoothing landscape panel at the full-scale commands per cell.
fn randomized(sigma_u: f64, increments: usize, aggregation: CellAggregation) -> PanelKind {
    PanelKind::Landscape(LandscapeMethod::Randomized {
        sigma_u,
        samples: Scale::FULL.cell_samples,
        increments,
        aggregation,
    })
}

/// An analytic-smoothing landscape panel.
fn analytic(kappa: f64) -> PanelKind {
    PanelKind::Landscape(LandscapeMethod::Analytic { kappa })
}

/// A zeroth-order (randomized) descent panel: the report's kappa 100 and 100 iterations.
fn zeroth(sigma_q: f64, sigma_u: f64, h: f64) -> PanelKind {
    PanelKind::Descent(DescentParams {
        method: Method::Randomized,
        sigma_q,
        sigma_u,
        kappa: 100.0,
        h,
        iterations: 100,
    })
}

/// A first-order (analytic) descent panel: the report's step 0.01 and 700 iterations.
fn first(kappa: f64) -> PanelKind {
    PanelKind::Descent(DescentParams {
        method: Method::Analytic,
        sigma_q: 0.1,
        sigma_u: 0.1,
        kappa,
        h: 0.01,
        iterations: 700,
    })
}

/// A panel of the table.
fn panel(label: String, goal: [f64; 3], kind: PanelKind) -> Panel {
    Panel { label, goal, kind }
}

/// A goal as the captions and labels print it: `x_g = [2, 0, 0]`.
fn goal_text(g: [f64; 3]) -> String {
    format!("x_g = [{}, {}, {}]", g[0], g[1], g[2])
}

/// A figure of the table: its name `figNN` and its caption `Fig. N: ...`.
fn fig(number: u32, caption: &str, kind: FigureKind, panels: Vec<Panel>) -> FigureSpec {
    FigureSpec {
        name: format!("fig{number:02}"),
        number,
        caption: format!("Fig. {number}: {caption}"),
        kind,
        panels,
    }
}

/// Figs. 1-5: randomized-smoothing landscapes (goal distance, sigma_u, aggregation, steps).
fn randomized_landscapes() -> Vec<FigureSpec> {
    let mean = CellAggregation::Mean;
    let sigma_u_row = |goal: [f64; 3]| -> Vec<Panel> {
        SIGMAS_U.iter().map(|&s| panel(format!("σ_u = {s}"), goal, randomized(s, 1, mean))).collect()
    };
    use FigureKind::Landscape;
    vec![
        fig(
            1,
            "distance between initial and goal poses, randomized smoothing, σ_u = 0.1",
            Landscape,
            [TURN, FAR, NEAR].iter().map(|&g| panel(goal_text(g), g, randomized(0.1, 1, mean))).collect(),
        ),
        fig(
            2,
            "action standard deviation σ_u, randomized smoothing, x_g = [0.3, 0, 0]",
            Landscape,
            sigma_u_row(NEAR),
        ),
        fig(
            3,
            "action standard deviation σ_u, randomized smoothing, x_g = [2, 0, 0]",
            Landscape,
            sigma_u_row(FAR),
        ),
        fig(
            4,
            "aggregation of the rolled-out costs, randomized smoothing, x_g = [2, 0, 0], σ_u = 0.1",
            Landscape,
            CellAggregation::ALL
                .iter()
                .map(|&a| panel(format!("{a}, σ_u = 0.1"), FAR, randomized(0.1, 1, a)))
                .collect(),
        ),
        fig(
            5,
            "incremental rollout steps, randomized smoothing, x_g = [2, 0, 0], σ_u = 0.5",
            Landscape,
            [1, 10]
                .iter()
                .map(|&n| panel(format!("steps = {n}, σ_u = 0.5"), FAR, randomized(0.5, n, mean)))
                .collect(),
        ),
    ]
}

/// Figs. 6-9: zeroth-order descents (the reference run, sigma_u, sigma_q at two steps).
fn zeroth_order_descents() -> Vec<FigureSpec> {
    let sigma_q_descent = |h: f64| -> Vec<Panel> {
        [0.03, 0.1, 0.3]
            .iter()
            .map(|&s| panel(format!("σ_q = {s}, σ_u = 0.3, h = {h}"), FAR, zeroth(s, 0.3, h)))
            .collect()
    };
    use FigureKind::Descent;
    vec![
        fig(
            6,
            "zeroth-order descent, x_g = [-1.5, -1.5, 1], σ_q = 0.1, σ_u = 0.1, h = 0.01",
            Descent,
            vec![panel("σ_q = 0.1, σ_u = 0.1, h = 0.01".into(), TURN, zeroth(0.1, 0.1, 0.01))],
        ),
        fig(
            7,
            "action standard deviation σ_u, zeroth-order descent, x_g = [2, 0, 0], σ_q = 0.1, h = 0.01",
            Descent,
            [0.3, 0.1, 0.03]
                .iter()
                .map(|&s| panel(format!("σ_u = {s}, σ_q = 0.1, h = 0.01"), FAR, zeroth(0.1, s, 0.01)))
                .collect(),
        ),
        fig(
            8,
            "position standard deviation σ_q, zeroth-order descent, x_g = [2, 0, 0], σ_u = 0.3, h = 0.01",
            Descent,
            sigma_q_descent(0.01),
        ),
        fig(
            9,
            "position standard deviation σ_q, zeroth-order descent, x_g = [2, 0, 0], σ_u = 0.3, h = 0.05",
            Descent,
            sigma_q_descent(0.05),
        ),
    ]
}

/// Figs. 10-12: analytic-smoothing landscapes over kappa, one figure per goal.
fn analytic_landscapes() -> Vec<FigureSpec> {
    let kappa_row = |goal: [f64; 3]| -> Vec<Panel> {
        KAPPAS.iter().map(|&k| panel(format!("κ = {k}"), goal, analytic(k))).collect()
    };
    let caption = |goal: &str| format!("log barrier weight κ, analytic smoothing, x_g = {goal}");
    vec![
        fig(10, &caption("[0.3, 0, 0]"), FigureKind::Landscape, kappa_row(NEAR)),
        fig(11, &caption("[2, 0, 0]"), FigureKind::Landscape, kappa_row(FAR)),
        fig(12, &caption("[-1.5, -1.5, 1]"), FigureKind::Landscape, kappa_row(TURN)),
    ]
}

/// Figs. 13-16: first-order descents (the reference run, then kappa, one figure per goal).
fn first_order_descents() -> Vec<FigureSpec> {
    let kappa_descent = |goal: [f64; 3]| -> Vec<Panel> {
        KAPPAS.iter().map(|&k| panel(format!("κ = {k}, h = 0.01"), goal, first(k))).collect()
    };
    let caption = |goal: &str| format!("log barrier weight κ, first-order descent, x_g = {goal}");
    vec![
        fig(
            13,
            "first-order descent, x_g = [2, 0, 0], κ = 100, h = 0.01",
            FigureKind::Descent,
            vec![panel("κ = 100, h = 0.01".into(), FAR, first(100.0))],
        ),
        fig(14, &caption("[0.3, 0, 0]"), FigureKind::Descent, kappa_descent(NEAR)),
        fig(15, &caption("[2, 0, 0]"), FigureKind::Descent, kappa_descent(FAR)),
        fig(16, &caption("[-1.5, -1.5, 1]"), FigureKind::Descent, kappa_descent(TURN)),
    ]
}

/// The figures named in `only` (comma-separated `figNN` names or numbers, e.g. `fig06,13`), in
/// table order; `None` selects all. The error names the unknown entry and lists the valid names.
pub fn select(only: Option<&str>) -> Result<Vec<FigureSpec>, String> {
    let all = figures();
    let Some(text) = only else { return Ok(all) };
    let mut wanted = Vec::new();
    for part in text.split(',').map(str::trim) {
        let number = part.strip_prefix("fig").unwrap_or(part).parse::<u32>().ok();
        match number.and_then(|n| all.iter().find(|f| f.number == n)) {
            Some(f) => wanted.push(f.number),
            None => {
                return Err(format!(
                    "--only = {text:?}: `{part}` is not one of the report's figures (fig01 ... fig{:02})",
                    all.len()
                ));
            }
        }
    }
    Ok(all.into_iter().filter(|f| wanted.contains(&f.number)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_figures_numbered_in_order_with_their_kinds() {
        let all = figures();
        assert_eq!(all.len(), 16);
        for (k, f) in all.iter().enumerate() {
            assert_eq!(f.number as usize, k + 1);
            assert_eq!(f.name, format!("fig{:02}", k + 1));
            let landscape = matches!(f.number, 1..=5 | 10..=12);
            assert_eq!(f.kind == FigureKind::Landscape, landscape, "{}", f.name);
            assert!(!f.panels.is_empty());
            for p in &f.panels {
                assert_eq!(matches!(p.kind, PanelKind::Landscape(_)), landscape, "{}", f.name);
            }
        }
    }

    #[test]
    fn selection_by_name_or_number_and_unknown_names() {
        let s = select(Some("fig13, 6")).unwrap();
        assert_eq!(s.iter().map(|f| f.number).collect::<Vec<_>>(), [6, 13]);
        let e = select(Some("fig06,fig99")).unwrap_err();
        assert!(e.contains("fig99") && e.contains("--only"), "{e}");
        assert!(select(Some("")).is_err());
        assert_eq!(select(None).unwrap().len(), 16);
    }

    #[test]
    fn scales_validate_and_shape_the_settings() {
        assert!(Scale::FULL.validate().is_ok() && Scale::SMALL.validate().is_ok());
        assert!(Scale { pairs: 1, ..Scale::SMALL }.validate().unwrap_err().contains("pairs"));
        let task = crate::task::Task::builtin("planar_pushing").unwrap();
        let p = DescentParams {
            method: Method::Randomized,
            sigma_q: 0.3,
            sigma_u: 0.03,
            kappa: 10.0,
            h: 0.05,
            iterations: 100,
        };
        let s = Scale::SMALL.descent_settings(&task.sampler, &p);
        assert_eq!((s.samples, s.pairs, s.iterations), (8, 10, 10));
        assert_eq!((s.sigma_q, s.sigma_u, s.kappa, s.step_size), (0.3, 0.03, 10.0, 0.05));
        assert!(s.validate(task.model.n_a).is_ok());
    }
}
