//! The picture (`--plot`) and the MCAP log (`--log`) of a sampler run.

use anyhow::{Result, anyhow};
use contactplan::geometry::role_outlines;
use contactplan::model::{JointKind, Role};
use contactplan::plot::{Outline, SamplerFigure, render_sampler_figure};
use contactplan::sampler::{SamplerRun, SamplerSettings};
use contactplan::task::Task;
use contactplan::viz::RunInfo;
use contactplan::viz::sampler_log::write_sampler_log;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn full(x: &[f64], qa: &[f64]) -> Vec<f64> {
    x.iter().chain(qa).copied().collect()
}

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
    let planar = m.plane.axes().is_some_and(|(e1, e2)| {
        m.n_a == 2
            && matches!((m.joints[m.n_u_obj].kind, m.joints[m.n_u_obj + 1].kind),
                (JointKind::Prismatic { axis: a }, JointKind::Prismatic { axis: b }) if a == e1 && b == e2)
    });
    let ws = settings.bounds(m, x);
    let trajectories: Vec<Vec<[f64; 2]>> =
        run.samples.iter().map(|s| s.trajectory.iter().map(|q| [q[0], q[1]]).collect()).collect();
    let mut outlines = Vec::new();
    if planar {
        for o in role_outlines(m, &full(x, &run.samples[0].initial), Role::Object, 64) {
            outlines.push(Outline {
                points: o,
                closed: true,
                color: [0, 0, 0],
                dashed: false,
                label: Some("object".into()),
            });
        }
        for o in role_outlines(m, &full(goal, &run.samples[0].initial), Role::Object, 64) {
            outlines.push(Outline {
                points: o,
                closed: true,
                color: [0, 150, 0],
                dashed: true,
                label: Some("goal".into()),
            });
        }
    }
    let unit = |k: usize| {
        if matches!(m.joints[m.n_u_obj + k].kind, JointKind::Prismatic { .. }) { "m" } else { "rad" }
    };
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

/// Writes the descent to an MCAP log for Foxglove (see `contactplan::viz::sampler_log`).
pub fn log(
    path: &Path,
    task: &Task,
    x: &[f64],
    goal: &[f64],
    settings: &SamplerSettings,
    seed: u64,
    run: &SamplerRun,
) -> Result<PathBuf> {
    let mut parameters = BTreeMap::new();
    parameters.insert("sampler".to_string(), serde_json::to_string(settings)?);
    parameters.insert("x".to_string(), format!("{x:?}"));
    parameters.insert("goal".to_string(), format!("{goal:?}"));
    parameters.insert("seed".to_string(), seed.to_string());
    let info = RunInfo { origin: task.origin.clone(), source: task.source.clone(), parameters };
    Ok(write_sampler_log(path, &task.model, x, goal, run, &info)?)
}
