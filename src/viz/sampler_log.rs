//! The log of a contact-sampler run, written to the sinks of a [`Recorder`] after the run: the
//! object, the goal and the world-fixed geometry (`/sampler/scene`; in 3D the object with its
//! orientation triad), every sample's robot per tick (`/sampler/robots`, red
//! at the first iteration to green at the last), the paths of the robot tips so far
//! (`/sampler/paths`), per-tick cost statistics a Plot panel can graph (`/sampler/stats`,
//! [`SamplerStats`] with its schema in the file), and events (`/log`).

use super::{Palette, add_shapes, entity, line, point, rgba, tip_points, world_entity};
use crate::log::{Recorder, SceneChannel, timestamp};
use crate::model::{Model, Role};
use crate::sampler::SamplerRun;
use foxglove::messages::{Color, Log, SceneEntity, SceneUpdate, line_primitive, log::Level};

/// Nanoseconds per tick of the synthetic timeline.
pub const TICK_NS: u64 = 100_000_000;

/// At most this many ticks are logged (iterations are subsampled evenly beyond it).
pub const MAX_TICKS: usize = 200;

/// Red (initial) to green (final) at fraction `f` of the descent.
pub fn progress_color(f: f64, alpha: f64) -> Color {
    rgba(0.9 * (1.0 - f), 0.75 * f, 0.1, alpha)
}

/// One `/sampler/stats` message: the costs of the samples at one logged iteration.
#[derive(Clone, Copy, Debug, PartialEq, foxglove::Encode)]
pub struct SamplerStats {
    /// Descent iteration.
    pub iteration: u64,
    /// Lowest finite cost.
    pub best_cost: f64,
    /// Mean of the finite costs.
    pub mean_cost: f64,
    /// Highest finite cost.
    pub worst_cost: f64,
}

fn log_event(ch: &foxglove::Channel<Log>, t: u64, message: String) {
    let msg = Log {
        timestamp: Some(timestamp(t)),
        level: Level::Info as i32,
        message,
        name: "sampler".into(),
        file: String::new(),
        line: 0,
    };
    ch.log_with_time(&msg, t);
}

fn update(entities: Vec<SceneEntity>) -> SceneUpdate {
    SceneUpdate { deletions: Vec::new(), entities }
}

fn full(x: &[f64], qa: &[f64]) -> Vec<f64> {
    x.iter().chain(qa).copied().collect()
}

/// The channels of a sampler log, made before the run (so that a live client can subscribe
/// while the sampler runs).
pub struct SamplerLog {
    scene: SceneChannel,
    robots: SceneChannel,
    paths: SceneChannel,
    events: foxglove::Channel<Log>,
    stats: foxglove::Channel<SamplerStats>,
}

impl SamplerLog {
    /// The channels on `rec`.
    pub fn new(rec: &Recorder) -> SamplerLog {
        SamplerLog {
            scene: rec.scene_channel("/sampler/scene"),
            robots: rec.scene_channel("/sampler/robots"),
            paths: rec.scene_channel("/sampler/paths"),
            events: rec.channel("/log"),
            stats: rec.channel("/sampler/stats"),
        }
    }

    /// Logs `run` (recorded with trajectories) for the object at `x` and `goal`.
    pub fn log(&self, model: &Model, x: &[f64], goal: &[f64], run: &SamplerRun) {
        log_sampler_run(self, model, x, goal, run)
    }
}

fn log_sampler_run(ch: &SamplerLog, model: &Model, x: &[f64], goal: &[f64], run: &SamplerRun) {
    let SamplerLog { scene, robots, paths, events, stats } = ch;
    let n = run.samples.iter().map(|s| s.trajectory.len()).max().unwrap_or(1).saturating_sub(1);
    let qa0 = run.samples.first().map(|s| s.initial.clone()).unwrap_or_else(|| vec![0.0; model.n_a]);
    let mut object = entity("object", 0);
    add_shapes(model, &full(x, &qa0), Some(Role::Object), &Palette::default(), &mut object);
    let ghost = Palette { object: rgba(0.2, 0.7, 0.2, 0.35), ..Palette::default() };
    let mut goal_e = entity("goal", 0);
    add_shapes(model, &full(goal, &qa0), Some(Role::Object), &ghost, &mut goal_e);
    let mut ents = vec![object, goal_e];
    ents.extend(world_entity(model, &Palette::default(), 0));
    scene.log(0, &update(ents));
    log_event(events, 0, format!("{} samples, {n} iterations", run.samples.len()));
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
            let mut e = entity(format!("sample/{i}"), t);
            add_shapes(model, &full(x, q), Some(Role::Robot), &pal, &mut e);
            ents.push(e);
            let pts: Vec<Vec<[f64; 3]>> = s.trajectory[..=it]
                .iter()
                .step_by(stride)
                .chain(std::iter::once(q))
                .map(|q| tip_points(model, &full(x, q)))
                .collect();
            let mut e = entity(format!("path/{i}"), t);
            for tip in 0..pts.first().map_or(0, |p| p.len()) {
                let pl: Vec<_> = pts.iter().map(|p| point(p[tip])).collect();
                e.lines.push(line(line_primitive::Type::LineStrip, pl, 0.01, progress_color(f, 0.9)));
            }
            lines.push(e);
        }
        robots.log(t, &update(ents));
        paths.log(t, &update(lines));
        let costs: Vec<f64> =
            run.samples.iter().filter_map(|s| s.costs.get(it).copied()).filter(|c| c.is_finite()).collect();
        if !costs.is_empty() {
            let best_cost = costs.iter().copied().fold(f64::INFINITY, f64::min);
            let worst_cost = costs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mean_cost = costs.iter().sum::<f64>() / costs.len() as f64;
            stats.log_with_time(&SamplerStats { iteration: it as u64, best_cost, mean_cost, worst_cost }, t);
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
    log_event(events, end, msg);
}
