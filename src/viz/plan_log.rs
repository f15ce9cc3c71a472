//! The MCAP log of a planning run, written as the planner runs (it is a [`PlanObserver`]):
//!
//! - `/tree` (`foxglove.SceneUpdate`): the tree growing in object space, one tick per iteration:
//!   edges as lines (commands blue, regrasps orange), the subgoal and the newest node marked;
//! - `/rollouts` (`foxglove.SceneUpdate`): the object and the robot at the newest node;
//! - `/scene` (`foxglove.SceneUpdate`): the start and the goal, then, after the tree growth, the
//!   final path replayed step by step;
//! - `/stats` (`contactplan.PlannerStats`): iteration, nodes, regrasps and best distance to the goal,
//!   for a Plot panel;
//! - `/log` (`foxglove.Log`): events (start, regrasps, the first failure of each kind, the goal
//!   reached, the end);
//! - metadata `task` (the task file) and `parameters`.
//!
//! Each message's timestamp equals its log time on a synthetic timeline: iteration `k` at
//! `k * TICK_NS`, so the 3D panel scrubs through the tree growth.

use super::{Palette, RunInfo, add_shapes, object_space_point};
use crate::log::{
    ChannelId, Color, FoxgloveMessage, LinePrimitive, LineType, Log, LogError, LogLevel, McapLog, Point3,
    SceneEntity, SceneUpdate, SpherePrimitive,
};
use crate::model::{Model, Role};
use crate::planner::{Edge, Iteration, Node, PlanObserver, PlanResult};
use serde_json::json;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Nanoseconds per planner iteration on the log's timeline.
pub const TICK_NS: u64 = 10_000_000;
/// Nanoseconds per step of the path replay.
pub const REPLAY_TICK_NS: u64 = 200_000_000;

/// Topics of a planner log (for the Foxglove layout and the tests).
pub const TOPICS: [&str; 5] = ["/tree", "/rollouts", "/scene", "/stats", "/log"];

const COMMAND: Color = Color::rgba(0.2, 0.45, 0.95, 0.9);
const REGRASP: Color = Color::rgba(1.0, 0.55, 0.0, 0.95);
const PATH: Color = Color::rgba(0.1, 0.75, 0.2, 1.0);

/// A planner log being written.
pub struct PlanLog<'m> {
    log: McapLog,
    model: &'m Model,
    goal: Vec<f64>,
    tree: ChannelId,
    rollouts: ChannelId,
    scene: ChannelId,
    stats: ChannelId,
    events: ChannelId,
    failures_seen: BTreeSet<crate::planner::PlanFailure>,
    last_time: u64,
    error: Option<LogError>,
}

impl<'m> PlanLog<'m> {
    /// Creates the log at `path` for planning `model` towards the object pose `goal`.
    pub fn create(
        path: &Path,
        model: &'m Model,
        goal: &[f64],
        info: &RunInfo,
    ) -> Result<PlanLog<'m>, LogError> {
        let mut log = McapLog::create(path)?;
        info.write(&mut log)?;
        let tree = log.foxglove_channel("/tree", SceneUpdate::SCHEMA_NAME)?;
        let rollouts = log.foxglove_channel("/rollouts", SceneUpdate::SCHEMA_NAME)?;
        let scene = log.foxglove_channel("/scene", SceneUpdate::SCHEMA_NAME)?;
        let events = log.foxglove_channel("/log", Log::SCHEMA_NAME)?;
        let schema = json!({
            "title": "contactplan.PlannerStats", "type": "object",
            "properties": {
                "iteration": {"type": "integer", "minimum": 0},
                "nodes": {"type": "integer", "minimum": 0},
                "regrasps": {"type": "integer", "minimum": 0},
                "best_distance": {"type": "number"}
            },
            "required": ["iteration", "nodes", "regrasps", "best_distance"]
        });
        let stats = log.custom_channel("/stats", "contactplan.PlannerStats", &schema)?;
        Ok(PlanLog {
            log,
            model,
            goal: goal.to_vec(),
            tree,
            rollouts,
            scene,
            stats,
            events,
            failures_seen: BTreeSet::new(),
            last_time: 0,
            error: None,
        })
    }

    fn put<T: serde::Serialize>(&mut self, ch: ChannelId, t: u64, msg: &T) {
        if self.error.is_none()
            && let Err(e) = self.log.write(ch, t, msg)
        {
            self.error = Some(e);
        }
        self.last_time = self.last_time.max(t);
    }

    fn event(&mut self, t: u64, level: LogLevel, msg: String) {
        let ch = self.events;
        self.put(ch, t, &Log::new(level, "planner", msg, t));
    }

    fn node_entity(&self, tree: &[Node], j: usize, t: u64) -> SceneEntity {
        let n = &tree[j];
        let child = object_space_point(self.model, &n.q[..self.model.n_u_obj]);
        let color = if matches!(n.edge, Edge::Regrasp) { REGRASP } else { COMMAND };
        let mut e = SceneEntity::new(format!("node/{j}"), "world", t)
            .meta("kind", if matches!(n.edge, Edge::Regrasp) { "regrasp" } else { "command" })
            .sphere(SpherePrimitive::ball(child, 0.008, color));
        if let Some(p) = n.parent {
            let parent = object_space_point(self.model, &tree[p].q[..self.model.n_u_obj]);
            e = e.line(LinePrimitive::new(LineType::LineStrip, vec![parent, child], 0.004, color));
        }
        e
    }

    fn state_entities(&self, q: &[f64], t: u64, prefix: &str) -> Vec<SceneEntity> {
        vec![
            add_shapes(
                self.model,
                q,
                Some(Role::Object),
                &Palette::default(),
                SceneEntity::new(format!("{prefix}object"), "world", t),
            ),
            add_shapes(
                self.model,
                q,
                Some(Role::Robot),
                &Palette::default(),
                SceneEntity::new(format!("{prefix}robot"), "world", t),
            ),
        ]
    }

    /// Finishes the file (also after an interrupted run); returns its path, or the first error
    /// met while writing.
    pub fn finish(self) -> Result<PathBuf, LogError> {
        if let Some(e) = self.error {
            let _ = self.log.finish();
            return Err(e);
        }
        self.log.finish()
    }

    /// The first write error, if any (writing stops at it; [`PlanLog::finish`] reports it).
    pub fn error(&self) -> Option<&LogError> {
        self.error.as_ref()
    }
}

impl PlanObserver for PlanLog<'_> {
    fn started(&mut self, tree: &[Node]) {
        let root = &tree[0];
        let mut ents = self.state_entities(&root.q, 0, "");
        let ghost = Palette { object: Color::rgba(0.2, 0.7, 0.2, 0.35), ..Palette::default() };
        let mut g = self.goal.clone();
        g.extend_from_slice(&root.q[self.model.n_u_obj..]);
        ents.push(add_shapes(
            self.model,
            &g,
            Some(Role::Object),
            &ghost,
            SceneEntity::new("goal", "world", 0),
        ));
        let scene = self.scene;
        self.put(scene, 0, &SceneUpdate::new(ents));
        let goal_marker = SceneEntity::new("goal", "world", 0).sphere(SpherePrimitive::ball(
            object_space_point(self.model, &self.goal),
            0.05,
            PATH,
        ));
        let tree_ch = self.tree;
        self.put(tree_ch, 0, &SceneUpdate::new(vec![self.node_entity(tree, 0, 0), goal_marker]));
        self.event(
            0,
            LogLevel::Info,
            format!("planning from {:?} to the object pose {:?}", root.q, self.goal),
        );
    }

    fn iteration(&mut self, it: &Iteration, tree: &[Node]) {
        let t = (it.iteration as u64 + 1) * TICK_NS;
        let mut ents: Vec<SceneEntity> = it.added.iter().map(|&j| self.node_entity(tree, j, t)).collect();
        let sub = object_space_point(self.model, &it.subgoal);
        let sub_color = if it.towards_goal { PATH } else { Color::rgba(0.6, 0.6, 0.6, 0.8) };
        ents.push(
            SceneEntity::new("subgoal", "world", t).sphere(SpherePrimitive::ball(sub, 0.03, sub_color)),
        );
        if let Some(&last) = it.added.last() {
            let p = object_space_point(self.model, &tree[last].q[..self.model.n_u_obj]);
            ents.push(SceneEntity::new("newest", "world", t).sphere(SpherePrimitive::ball(
                p,
                0.02,
                Color::rgba(1.0, 0.1, 0.1, 1.0),
            )));
            let r = self.rollouts;
            let states = self.state_entities(&tree[last].q, t, "");
            self.put(r, t, &SceneUpdate::new(states));
        }
        let tree_ch = self.tree;
        self.put(tree_ch, t, &SceneUpdate::new(ents));
        let stats = self.stats;
        let best = if it.best_distance.is_finite() { it.best_distance } else { -1.0 };
        let regrasps = tree.iter().filter(|n| matches!(n.edge, Edge::Regrasp)).count();
        self.put(stats, t, &json!({"iteration": it.iteration, "nodes": it.nodes, "regrasps": regrasps, "best_distance": best}));
        for &j in &it.added {
            if matches!(tree[j].edge, Edge::Regrasp) {
                self.event(
                    t,
                    LogLevel::Debug,
                    format!("iteration {}: regrasp at node {} -> node {j}", it.iteration, it.nearest),
                );
            }
        }
        if let Some(f) = it.failure
            && self.failures_seen.insert(f)
        {
            self.event(
                t,
                LogLevel::Warning,
                format!(
                    "iteration {}: first `{f}` failure (node {}); the summary counts them all",
                    it.iteration, it.nearest
                ),
            );
        }
    }

    fn finished(&mut self, r: &PlanResult) {
        let mut t = self.last_time + TICK_NS;
        let level =
            if r.status == crate::planner::PlanStatus::Reached { LogLevel::Info } else { LogLevel::Warning };
        self.event(
            t,
            level,
            format!(
                "{}: {} nodes, {} iterations, {} regrasps, {:.3} s, final distance {:.4}; failures {:?}",
                r.status,
                r.nodes.len(),
                r.iterations,
                r.regrasps,
                r.time_s,
                r.final_distance,
                r.failures
            ),
        );
        if r.nodes.is_empty() {
            return;
        }
        let pts: Vec<Point3> = r
            .path
            .iter()
            .map(|&i| object_space_point(self.model, &r.nodes[i].q[..self.model.n_u_obj]))
            .collect();
        let tree_ch = self.tree;
        let path = SceneEntity::new("path", "world", t).line(LinePrimitive::new(
            LineType::LineStrip,
            pts,
            0.012,
            PATH,
        ));
        self.put(tree_ch, t, &SceneUpdate::new(vec![path]));
        // Replay the path on /scene.
        for &i in &r.path {
            t += REPLAY_TICK_NS;
            let ents = self.state_entities(&r.nodes[i].q, t, "");
            let scene = self.scene;
            self.put(scene, t, &SceneUpdate::new(ents));
        }
    }
}
