//! The picture (`--plot`) and the MCAP log (`--log`) of a sampler run.

use anyhow::{Result, anyhow};
use contactplan::geometry::role_outlines;
use contactplan::log::{
    Color, FoxgloveMessage, LineType, LinePrimitive, Log, LogLevel, McapLog, SceneEntity, SceneUpdate,
};
use contactplan::model::{JointKind, Role};
use contactplan::plot::{Outline, SamplerFigure, render_sampler_figure};
use contactplan::sampler::{SamplerRun, SamplerSettings};
use contactplan::task::Task;
use contactplan::viz::{Palette, add_shapes, point, tip_points};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Red (initial) to green (final) at fraction `f` of the descent.
fn progress_color(f: f64, alpha: f64) -> Color {
    Color::rgba(0.9 * (1.0 - f), 0.75 * f, 0.1, alpha)
}

fn full(x: &[f64], qa: &[f64]) -> Vec<f64> {
    x.iter().chain(qa).copied().collect()
}

/// Draws the run like the report's Fig. 6. The left panel shows the robot tips (the pusher
/// centre) in the plane with the object outline, or the first two robot coordinates when the tips
/// are not a pair of plane translations.
pub fn plot(path: &Path, task: &Task, x: &[f64], goal: &[f64], settings: &SamplerSettings, run: &SamplerRun) -> Result<()> {
    let m = &task.model;
    let names = m.coordinate_names();
    let planar = m.plane.axes().is_some_and(|(e1, e2)| {
        m.n_a == 2
            && matches!((m.joints[m.n_u_obj].kind, m.joints[m.n_u_obj + 1].kind),
                (JointKind::Prismatic { axis: a }, JointKind::Prismatic { axis: b }) if a == e1 && b == e2)
    });
    let ws = settings.bounds(m, x);
    let trajectories: Vec<Vec<[f64; 2]>> = run.samples.iter().map(|s| s.trajectory.iter().map(|q| [q[0], q[1]]).collect()).collect();
    let mut outlines = Vec::new();
    if planar {
        for o in role_outlines(m, &full(x, &run.samples[0].initial), Role::Object, 64) {
            outlines.push(Outline { points: o, closed: true, color: [0, 0, 0], dashed: false, label: Some("object".into()) });
        }
        for o in role_outlines(m, &full(goal, &run.samples[0].initial), Role::Object, 64) {
            outlines.push(Outline { points: o, closed: true, color: [0, 150, 0], dashed: true, label: Some("goal".into()) });
        }
    }
    let unit = |k: usize| if matches!(m.joints[m.n_u_obj + k].kind, JointKind::Prismatic { .. }) { "m" } else { "rad" };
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

/// Writes the descent to an MCAP log for Foxglove: the object and the goal, every sample's robot
/// per tick (red to green), the tip paths so far, per-tick cost statistics, and events.
pub fn log(path: &Path, task: &Task, x: &[f64], goal: &[f64], settings: &SamplerSettings, seed: u64, run: &SamplerRun) -> Result<PathBuf> {
    let m = &task.model;
    let mut log = McapLog::create(path)?;
    let mut meta = BTreeMap::new();
    meta.insert("origin".to_string(), task.origin.clone());
    meta.insert("task_toml".to_string(), task.source.clone());
    log.metadata("task", &meta)?;
    let mut params = BTreeMap::new();
    params.insert("sampler".to_string(), serde_json::to_string(settings)?);
    params.insert("x".to_string(), format!("{x:?}"));
    params.insert("goal".to_string(), format!("{goal:?}"));
    params.insert("seed".to_string(), seed.to_string());
    log.metadata("parameters", &params)?;
    let scene = log.foxglove_channel("/sampler/scene", SceneUpdate::SCHEMA_NAME)?;
    let robots = log.foxglove_channel("/sampler/robots", SceneUpdate::SCHEMA_NAME)?;
    let paths = log.foxglove_channel("/sampler/paths", SceneUpdate::SCHEMA_NAME)?;
    let events = log.foxglove_channel("/log", Log::SCHEMA_NAME)?;
    let stats_schema = json!({
        "title": "contactplan.SamplerStats", "type": "object",
        "properties": {
            "iteration": {"type": "integer", "minimum": 0},
            "best_cost": {"type": "number"}, "mean_cost": {"type": "number"}, "worst_cost": {"type": "number"}
        },
        "required": ["iteration", "best_cost", "mean_cost", "worst_cost"]
    });
    let stats = log.custom_channel("/sampler/stats", "contactplan.SamplerStats", &stats_schema)?;
    let n = settings.iterations;
    let tick_ns = 100_000_000u64;
    let qa0 = &run.samples[0].initial;
    let object = add_shapes(m, &full(x, qa0), Some(Role::Object), &Palette::default(), SceneEntity::new("object", "world", 0));
    let ghost = Palette { object: Color::rgba(0.2, 0.7, 0.2, 0.35), ..Palette::default() };
    let goal_e = add_shapes(m, &full(goal, qa0), Some(Role::Object), &ghost, SceneEntity::new("goal", "world", 0));
    log.write(scene, 0, &SceneUpdate::new(vec![object, goal_e]))?;
    log.write(events, 0, &Log::new(LogLevel::Info, "sampler", format!("{:?} sampler: {} samples, {} iterations, seed {seed}", settings.method, settings.samples, n), 0))?;
    let stride = n.div_ceil(200).max(1);
    let mut ticks: Vec<usize> = (0..=n).step_by(stride).collect();
    if ticks.last() != Some(&n) {
        ticks.push(n);
    }
    for (k, &it) in ticks.iter().enumerate() {
        let t = k as u64 * tick_ns;
        let f = if n == 0 { 1.0 } else { it as f64 / n as f64 };
        let mut ents = Vec::new();
        let mut lines = Vec::new();
        for (i, s) in run.samples.iter().enumerate() {
            let Some(q) = s.trajectory.get(it) else { continue };
            let pal = Palette { robot: progress_color(f, 0.8), ..Palette::default() };
            ents.push(add_shapes(m, &full(x, q), Some(Role::Robot), &pal, SceneEntity::new(format!("sample/{i}"), "world", t)));
            // Tip paths up to this iteration.
            let pts: Vec<Vec<[f64; 3]>> = s.trajectory[..=it].iter().step_by(stride).chain(std::iter::once(q)).map(|q| tip_points(m, &full(x, q))).collect();
            let mut e = SceneEntity::new(format!("path/{i}"), "world", t);
            for tip in 0..pts.first().map_or(0, |p| p.len()) {
                let line: Vec<_> = pts.iter().map(|p| point(p[tip])).collect();
                e = e.line(LinePrimitive::new(LineType::LineStrip, line, 0.01, progress_color(f, 0.9)));
            }
            lines.push(e);
        }
        log.write(robots, t, &SceneUpdate::new(ents))?;
        log.write(paths, t, &SceneUpdate::new(lines))?;
        let costs: Vec<f64> = run.samples.iter().filter_map(|s| s.costs.get(it).copied()).filter(|c| c.is_finite()).collect();
        if !costs.is_empty() {
            let best = costs.iter().copied().fold(f64::INFINITY, f64::min);
            let worst = costs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mean = costs.iter().sum::<f64>() / costs.len() as f64;
            log.write(stats, t, &json!({"iteration": it, "best_cost": best, "mean_cost": mean, "worst_cost": worst}))?;
        }
    }
    let end = (ticks.len() as u64).saturating_sub(1) * tick_ns;
    let best = run.best(1).first().map(|&i| run.samples[i].cost).unwrap_or(f64::NAN);
    log.write(events, end, &Log::new(LogLevel::Info, "sampler", format!("finished in {:.3} s, best cost {best:.6}, {} failed dynamics evaluations", run.time_s, run.failures()), end))?;
    Ok(log.finish()?)
}
