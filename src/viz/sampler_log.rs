//! The MCAP log of a contact-sampler run: the object and the goal, every sample's robot per tick
//! (red at the first iteration to green at the last), the paths of the robot tips so far, per-tick
//! cost statistics a Plot panel can graph, and events.

use super::{Palette, RunInfo, add_shapes, point, tip_points};
use crate::log::{
    Color, FoxgloveMessage, LinePrimitive, LineType, Log, LogError, LogLevel, McapLog, SceneEntity,
    SceneUpdate,
};
use crate::model::{Model, Role};
use crate::sampler::SamplerRun;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Nanoseconds per tick of the synthetic timeline.
pub const TICK_NS: u64 = 100_000_000;

/// At most this many ticks are logged (iterations are subsampled evenly beyond it).
pub const MAX_TICKS: usize = 200;

/// Red (initial) to green (final) at fraction `f` of the descent.
pub fn progress_color(f: f64, alpha: f64) -> Color {
    Color::rgba(0.9 * (1.0 - f), 0.75 * f, 0.1, alpha)
}

fn full(x: &[f64], qa: &[f64]) -> Vec<f64> {
    x.iter().chain(qa).copied().collect()
}

/// Writes the log of `run` (recorded with trajectories) for the object at `x` and `goal`.
pub fn write_sampler_log(
    path: &Path,
    model: &Model,
    x: &[f64],
    goal: &[f64],
    run: &SamplerRun,
    info: &RunInfo,
) -> Result<PathBuf, LogError> {
    let mut log = McapLog::create(path)?;
    info.write(&mut log)?;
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
    let n = run.samples.iter().map(|s| s.trajectory.len()).max().unwrap_or(1).saturating_sub(1);
    let qa0 = run.samples.first().map(|s| s.initial.clone()).unwrap_or_else(|| vec![0.0; model.n_a]);
    let object = add_shapes(
        model,
        &full(x, &qa0),
        Some(Role::Object),
        &Palette::default(),
        SceneEntity::new("object", "world", 0),
    );
    let ghost = Palette { object: Color::rgba(0.2, 0.7, 0.2, 0.35), ..Palette::default() };
    let goal_e = add_shapes(
        model,
        &full(goal, &qa0),
        Some(Role::Object),
        &ghost,
        SceneEntity::new("goal", "world", 0),
    );
    log.write(scene, 0, &SceneUpdate::new(vec![object, goal_e]))?;
    log.write(
        events,
        0,
        &Log::new(LogLevel::Info, "sampler", format!("{} samples, {n} iterations", run.samples.len()), 0),
    )?;
    let stride = n.div_ceil(MAX_TICKS).max(1);
    let mut ticks: Vec<usize> = (0..=n).step_by(stride).collect();
    if ticks.last() != Some(&n) {
        ticks.push(n);
    }
    for (k, &it) in ticks.iter().enumerate() {
        let t = k as u64 * TICK_NS;
        let f = if n == 0 { 1.0 } else { it as f64 / n as f64 };
        let mut ents = Vec::new();
        let mut lines = Vec::new();
        for (i, s) in run.samples.iter().enumerate() {
            let Some(q) = s.trajectory.get(it) else { continue };
            let pal = Palette { robot: progress_color(f, 0.8), ..Palette::default() };
            ents.push(add_shapes(
                model,
                &full(x, q),
                Some(Role::Robot),
                &pal,
                SceneEntity::new(format!("sample/{i}"), "world", t),
            ));
            let pts: Vec<Vec<[f64; 3]>> = s.trajectory[..=it]
                .iter()
                .step_by(stride)
                .chain(std::iter::once(q))
                .map(|q| tip_points(model, &full(x, q)))
                .collect();
            let mut e = SceneEntity::new(format!("path/{i}"), "world", t);
            for tip in 0..pts.first().map_or(0, |p| p.len()) {
                let line: Vec<_> = pts.iter().map(|p| point(p[tip])).collect();
                e = e.line(LinePrimitive::new(LineType::LineStrip, line, 0.01, progress_color(f, 0.9)));
            }
            lines.push(e);
        }
        log.write(robots, t, &SceneUpdate::new(ents))?;
        log.write(paths, t, &SceneUpdate::new(lines))?;
        let costs: Vec<f64> =
            run.samples.iter().filter_map(|s| s.costs.get(it).copied()).filter(|c| c.is_finite()).collect();
        if !costs.is_empty() {
            let best = costs.iter().copied().fold(f64::INFINITY, f64::min);
            let worst = costs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mean = costs.iter().sum::<f64>() / costs.len() as f64;
            log.write(
                stats,
                t,
                &json!({"iteration": it, "best_cost": best, "mean_cost": mean, "worst_cost": worst}),
            )?;
        }
    }
    let end = (ticks.len() as u64).saturating_sub(1) * TICK_NS;
    let best = run.best(1).first().map(|&i| run.samples[i].cost).filter(|c| c.is_finite());
    let msg = match best {
        Some(b) => format!(
            "finished in {:.3} s, best cost {b:.6}, {} failed dynamics evaluations",
            run.time_s,
            run.failures()
        ),
        None => format!(
            "finished in {:.3} s, no finite cost, {} failed dynamics evaluations",
            run.time_s,
            run.failures()
        ),
    };
    log.write(events, end, &Log::new(LogLevel::Info, "sampler", msg, end))?;
    log.finish()
}
