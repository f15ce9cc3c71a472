//! The picture (`--plot`) and the MCAP log (`--log`) of a sampler run.

use super::common::{object_and_goal_outlines, plane_translation_axes, robot_unit};
use super::format::vector;
use anyhow::{Result, anyhow};
use contactplan::log::Recorder;
use contactplan::plot::{SamplerFigure, render_sampler_figure};
use contactplan::sampler::{SamplerRun, SamplerSettings};
use contactplan::task::Task;
use contactplan::viz::RunInfo;
use std::collections::BTreeMap;
use std::path::Path;

/// Draws the run like the report's Fig. 6, highlighting the samples `best` (in order: the N best
/// the run reports, ranked by the n-best metric's cost, which the title says; the histogram and
/// the curves show the sampler's own cost). The left panel shows the robot tips (the pusher centre) in the plane with
/// the object outline, or the first two robot coordinates when the tips are not a pair of plane
/// translations.
pub fn plot(
    path: &Path,
    task: &Task,
    x: &[f64],
    goal: &[f64],
    settings: &SamplerSettings,
    run: &SamplerRun,
    best: &[usize],
) -> Result<()> {
    let fig = figure(task, x, goal, settings, run, best);
    // `wrote PATH` is said once for every checked output (cli::output::report_written).
    render_sampler_figure(path, &fig, (1500, 560)).map_err(|e| anyhow!("{e}"))
}

/// The figure [`plot`] draws (also a row of `contactplan figures`).
pub(super) fn figure(
    task: &Task,
    x: &[f64],
    goal: &[f64],
    settings: &SamplerSettings,
    run: &SamplerRun,
    best: &[usize],
) -> SamplerFigure {
    let m = &task.model;
    let names = m.coordinate_names();
    let ws = settings.bounds(m, x);
    let trajectories: Vec<Vec<[f64; 2]>> =
        run.samples.iter().map(|s| s.trajectory.iter().map(|q| [q[0], q[1]]).collect()).collect();
    let outlines = match run.samples.first() {
        Some(s) if plane_translation_axes(m, [0, 1]) => object_and_goal_outlines(m, x, goal, &s.initial),
        _ => Vec::new(),
    };
    let unit = |k: usize| robot_unit(m, k);
    SamplerFigure {
        title: format!(
            "{}, {} sampler: object {} → goal {}, {} samples × {} iterations; highlighted: the {} best by the n-best metric's cost (the smoothed cost after the capped command u_r*), the histogram and curves show the sampler's own cost",
            m.name,
            settings.method,
            vector(x),
            vector(goal),
            settings.samples,
            settings.iterations,
            best.len()
        ),
        x_label: format!("{} ({})", names[m.n_u_obj], unit(0)),
        y_label: format!("{} ({})", names[m.n_u_obj + 1], unit(1)),
        x_range: ws[0],
        y_range: ws[1],
        trajectories,
        costs: run.samples.iter().map(|s| s.costs.clone()).collect(),
        best: best.to_vec(),
        outlines,
        histogram: None,
    }
}

/// Writes the `task` and `parameters` metadata of a sampler run to `rec`.
pub fn metadata(
    rec: &Recorder,
    task: &Task,
    x: &[f64],
    goal: &[f64],
    settings: &SamplerSettings,
    seed: u64,
) -> Result<()> {
    let mut parameters = BTreeMap::new();
    parameters.insert("sampler".to_string(), serde_json::to_string(settings)?);
    parameters.insert("x".to_string(), serde_json::to_string(x)?);
    parameters.insert("goal".to_string(), serde_json::to_string(goal)?);
    parameters.insert("seed".to_string(), seed.to_string());
    let info = RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters };
    info.write(rec)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use contactplan::sampler::{self, Method, SamplerProblem};

    #[test]
    fn the_figure_highlights_the_best_it_is_given_under_a_clean_title() {
        let task = Task::builtin("planar_pushing").unwrap();
        let settings = SamplerSettings {
            method: Method::Analytic,
            samples: 12,
            iterations: 20,
            best: 5,
            ..task.sampler.clone()
        };
        let (x, goal) = ([0.1 + 0.2, 0.0, 0.0], [2.0, 0.0, std::f64::consts::PI]);
        let cost = task.goal_cost(&goal);
        let problem = SamplerProblem {
            model: &task.model,
            dynamics: &task.dynamics,
            x: &x,
            goal: &cost,
            settings: &settings,
            trajopt: &task.trajopt,
        };
        let run = sampler::run(&problem, 1, true, None).unwrap();
        // Any five, in a given order (the run's own ranking reversed): the figure keeps them.
        let best: Vec<usize> = run.best(5).iter().rev().copied().collect();
        let fig = figure(&task, &x, &goal, &settings, &run, &best);
        assert_eq!(fig.best, best);
        assert_eq!(fig.best_labels().len(), 5);
        assert_eq!(fig.trajectories.len(), 12);
        assert!(fig.title.contains("object (0.3, 0, 0) → goal (2, 0, 3.142)"), "{}", fig.title);
        assert!(fig.title.contains("analytic sampler"), "{}", fig.title);
        assert!(fig.title.contains("the 5 best by the n-best metric's cost"), "{}", fig.title);
        for bad in ["[", "Some(", "Analytic", "0.30000000000000004"] {
            assert!(!fig.title.contains(bad), "`{bad}` in {}", fig.title);
        }
    }
}
