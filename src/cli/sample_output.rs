//! The picture (`--plot`) and the MCAP log (`--log`) of a sampler run.

use super::common::{object_and_goal_outlines, plane_translation_axes, robot_unit};
use anyhow::{Result, anyhow};
use contactplan::log::Recorder;
use contactplan::plot::{SamplerFigure, render_sampler_figure};
use contactplan::sampler::{SamplerRun, SamplerSettings};
use contactplan::task::Task;
use contactplan::viz::RunInfo;
use std::collections::BTreeMap;
use std::path::Path;

/// Draws the run like the report's Fig. 6. The left panel shows the robot tips (the pusher
/// centre) in the plane with the object outline, or the first two robot coordinates when the tips
/// are not a pair of plane translations.
pub fn plot(
    path: &Path,
    task: &Task,
    x: &[f64],
    goal: &[f64],
    settings: &SamplerSettings,
    run: &SamplerRun,
) -> Result<()> {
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
    let fig = SamplerFigure {
        title: format!(
            "{} {:?} sampler, goal {goal:?}: {} samples x {} iterations",
            m.name, settings.method, settings.samples, settings.iterations
        ),
        x_label: format!("{} ({})", names[m.n_u_obj], unit(0)),
        y_label: format!("{} ({})", names[m.n_u_obj + 1], unit(1)),
        x_range: ws[0],
        y_range: ws[1],
        trajectories,
        costs: run.samples.iter().map(|s| s.costs.clone()).collect(),
        best: run.best(3).to_vec(),
        outlines,
    };
    render_sampler_figure(path, &fig, (1500, 520)).map_err(|e| anyhow!("{e}"))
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
