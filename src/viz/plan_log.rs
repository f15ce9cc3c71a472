//! The log of a planning run, written as the planner runs (it is a [`PlanObserver`]), to the
//! sinks of a [`Recorder`] (an MCAP file, the live view, or both):
//!
//! - `/tree` (`foxglove.SceneUpdate`): the tree growing in object space ([`ObjectSpace`]: a
//!   planar task's first three object coordinates, x, y in the plane and theta along the normal
//!   (an articulated object's root link: a rope's first link); for an object with a ball joint
//!   the rotation vector of its quaternion in rad, so a yaw of pi is the point (0, 0, pi), with
//!   the labelled axes and the `|r| = pi` circles in `tree/axes`), one tick per iteration.
//!   Edges are grouped into line-list entities by blocks of [`BLOCK`] nodes (`tree/block/<k>`:
//!   one line list of command edges, blue, and one of regrasp marks, orange: a regrasp keeps the
//!   object pose, so its edge has no length and is drawn as a small cross). The newest nodes of a
//!   block wait in `tree/open` until [`SUB_BLOCK`] of them are complete, then the block entity
//!   is re-sent with them. A 10,000-node tree is thus about 45 entities (not 10,000 draw calls),
//!   and the log grows linearly in the node count: each node is re-sent about
//!   `SUB_BLOCK / 2 + BLOCK / (2 SUB_BLOCK)` = 16 times, in messages zstd compresses well because
//!   they repeat within a chunk. The subgoal and the newest node are marked; the final path is
//!   drawn green at the end.
//! - `/rollouts` (`foxglove.SceneUpdate`): the object and the robot at the newest node;
//! - `/scene` (`foxglove.SceneUpdate`): the start (`object`, `robot`), the goal (`goal`, the
//!   object as a green ghost; with goal points a pose that meets them, and `goal_points`: a red
//!   ball at each target and a line from where each point is to it, redrawn with every state)
//!   and the world-fixed geometry (`world`, when there is any), then,
//!   after the tree growth, the final path replayed step by step with its regrasps' transition
//!   motions (and, with `plan --refine`, the
//!   refined trajectory after it: [`PlanLog::trajectory_replay`]). Every geometry is drawn at its
//!   3D world pose (spheres, boxes as cubes, capsules as a cylinder and two spheres; a planar
//!   task's prisms [`super::PRISM_THICKNESS`] thick); an object with a ball joint carries its
//!   orientation triad (arrows along its x, y, z axes in red, green, blue; [`super::add_triad`]);
//! - `/stats` ([`PlannerStats`], schema stored in the file): iteration, nodes, regrasps and best
//!   distance to the goal, for a Plot panel;
//! - `/log` (`foxglove.Log`): events (start, regrasps, the first failure of each kind, the goal
//!   reached, the end);
//! - metadata `task` (the task file) and `parameters` (written by the caller, [`super::RunInfo`]).
//!
//! Each message's timestamp equals its log time on a synthetic timeline: iteration `k` at
//! `(k + 1) * TICK_NS`, so the 3D panel scrubs through the tree growth.

use super::{ObjectSpace, Palette, add_shapes, add_shapes_at, ball, entity, label, line, rgba, world_entity};
use crate::log::{Recorder, SceneChannel, timestamp};
use crate::model::{Frames, Model, Role};
use crate::planner::{Edge, Iteration, Node, PlanObserver, PlanResult, PlanStatus, collapse_regrasps};
use crate::text::vector;
use foxglove::Channel;
use foxglove::messages::{Color, Log, Point3, SceneEntity, SceneUpdate, line_primitive, log::Level};
use std::collections::BTreeSet;

/// Nanoseconds per planner iteration on the log's timeline.
pub const TICK_NS: u64 = 10_000_000;
/// Nanoseconds per step of the path replay.
pub const REPLAY_TICK_NS: u64 = 200_000_000;
/// Nodes per tree entity: 64 keeps the re-sent block small (1000 pushing iterations: logging
/// 1.14-1.21x the planning time without it, 1.25x with 256 nodes), and 10,000 nodes are still
/// only about 160 entities.
pub const BLOCK: usize = 64;
/// Nodes gathered in `tree/open` before they join their block's entity (divides [`BLOCK`]).
pub const SUB_BLOCK: usize = 16;

/// Topics of a planner log (for the Foxglove layout and the tests).
pub const TOPICS: [&str; 5] = ["/tree", "/rollouts", "/scene", "/stats", "/log"];

const COMMAND: Color = rgba(0.2, 0.45, 0.95, 0.9);
const REGRASP: Color = rgba(1.0, 0.55, 0.0, 0.95);
const PATH: Color = rgba(0.1, 0.75, 0.2, 1.0);
/// Half size (in object space) of the cross marking a regrasp or the root.
const MARK: f64 = 0.02;
const EDGE_THICKNESS: f64 = 0.004;

/// One `/stats` message: the planner's progress after an iteration.
#[derive(Clone, Copy, Debug, PartialEq, foxglove::Encode)]
pub struct PlannerStats {
    /// Iteration number (from 0).
    pub iteration: u64,
    /// Nodes in the tree.
    pub nodes: u64,
    /// Regrasp nodes in the tree.
    pub regrasps: u64,
    /// Smallest weighted distance of any node to the goal (-1 before any is finite).
    pub best_distance: f64,
}

/// Line-list points of some nodes: command edges and regrasp crosses.
#[derive(Default)]
struct Segments {
    command: Vec<Point3>,
    regrasp: Vec<Point3>,
    nodes: usize,
}

impl Segments {
    fn entity(&self, id: &str, t: u64) -> SceneEntity {
        let mut e = entity(id, t);
        for (pts, color) in [(&self.command, COMMAND), (&self.regrasp, REGRASP)] {
            if !pts.is_empty() {
                e.lines.push(line(line_primitive::Type::LineList, pts.clone(), EDGE_THICKNESS, color));
            }
        }
        e
    }

    fn append(&mut self, other: &mut Segments) {
        self.command.append(&mut other.command);
        self.regrasp.append(&mut other.regrasp);
        self.nodes += std::mem::take(&mut other.nodes);
    }
}

fn cross(p: Point3, out: &mut Vec<Point3>) {
    for (dx, dy, dz) in [(MARK, 0.0, 0.0), (0.0, MARK, 0.0), (0.0, 0.0, MARK)] {
        out.push(Point3 { x: p.x - dx, y: p.y - dy, z: p.z - dz });
        out.push(Point3 { x: p.x + dx, y: p.y + dy, z: p.z + dz });
    }
}

/// The scene channels of a planner log.
#[derive(Clone, Copy)]
enum Topic {
    Tree,
    Rollouts,
    Scene,
}

/// A planner log being written.
pub struct PlanLog<'m> {
    model: &'m Model,
    space: ObjectSpace,
    goal: Vec<f64>,
    /// Goal points (empty for a pose goal), drawn with every state.
    goal_points: Vec<crate::goal::GoalPoint>,
    tree: SceneChannel,
    rollouts: SceneChannel,
    scene: SceneChannel,
    stats: Channel<PlannerStats>,
    events: Channel<Log>,
    /// Index of the block being filled.
    block: usize,
    /// Nodes of the block in completed sub-blocks.
    closed: Segments,
    /// Nodes of the current sub-block.
    open: Segments,
    regrasps: u64,
    failures_seen: BTreeSet<String>,
    last_time: u64,
}

impl<'m> PlanLog<'m> {
    /// The log of planning `model` towards the object pose `goal`, on the channels of `rec`.
    pub fn new(rec: &Recorder, model: &'m Model, goal: &[f64]) -> PlanLog<'m> {
        PlanLog {
            model,
            space: ObjectSpace::of(model),
            goal: goal.to_vec(),
            goal_points: Vec::new(),
            tree: rec.scene_channel("/tree"),
            rollouts: rec.scene_channel("/rollouts"),
            scene: rec.scene_channel("/scene"),
            stats: rec.channel("/stats"),
            events: rec.channel("/log"),
            block: 0,
            closed: Segments::default(),
            open: Segments::default(),
            regrasps: 0,
            failures_seen: BTreeSet::new(),
            last_time: 0,
        }
    }

    /// Draws goal points with every state (entity `goal_points`): a ball at each target and a
    /// line from the point where it is to its target.
    pub fn with_goal_points(mut self, points: &[crate::goal::GoalPoint]) -> Self {
        self.goal_points = points.to_vec();
        self
    }

    /// The entity `goal_points` at `frames`, `None` for a pose goal.
    fn goal_points_entity(&self, frames: &Frames<f64>, t: u64) -> Option<SceneEntity> {
        if self.goal_points.is_empty() {
            return None;
        }
        let color = rgba(0.85, 0.15, 0.15, 0.9);
        let r = 0.01_f64.max(0.02 * super::body_size(self.model, self.goal_points[0].body));
        let mut e = entity("goal_points", t);
        let mut segments = Vec::new();
        for p in &self.goal_points {
            let at = p.position(frames).re();
            e.spheres.push(ball(super::point(p.target), r, color));
            segments.extend([super::point(at), super::point(p.target)]);
        }
        e.lines.push(line(line_primitive::Type::LineList, segments, 0.3 * r, color));
        Some(e)
    }

    fn put(&mut self, topic: Topic, t: u64, entities: Vec<SceneEntity>) {
        let ch = match topic {
            Topic::Tree => &self.tree,
            Topic::Rollouts => &self.rollouts,
            Topic::Scene => &self.scene,
        };
        ch.log(t, &SceneUpdate { deletions: Vec::new(), entities });
        self.last_time = self.last_time.max(t);
    }

    fn event(&mut self, t: u64, level: Level, message: String) {
        let msg = Log {
            timestamp: Some(timestamp(t)),
            level: level as i32,
            message,
            name: "planner".into(),
            file: String::new(),
            line: 0,
        };
        self.events.log_with_time(&msg, t);
        self.last_time = self.last_time.max(t);
    }

    fn position(&self, n: &Node) -> Point3 {
        self.space.point(self.model, &n.q[..self.model.n_u_obj])
    }

    /// Adds node `j` to the open sub-block; returns the tree entities that changed.
    fn add_node(&mut self, tree: &[Node], j: usize, t: u64, changed: &mut Vec<SceneEntity>) {
        let n = &tree[j];
        let p = self.position(n);
        match (&n.edge, n.parent) {
            (Edge::Command(_), Some(parent)) => {
                let from = self.position(&tree[parent]);
                self.open.command.extend([from, p]);
            }
            (Edge::Regrasp, _) => {
                self.regrasps += 1;
                cross(p, &mut self.open.regrasp);
            }
            _ => cross(p, &mut self.open.command),
        }
        self.open.nodes += 1;
        if self.open.nodes == SUB_BLOCK {
            self.closed.append(&mut self.open);
            changed.push(self.closed.entity(&format!("tree/block/{}", self.block), t));
            if self.closed.nodes == BLOCK {
                self.closed = Segments::default();
                self.block += 1;
            }
        }
    }

    fn state_entities(&self, q: &[f64], t: u64) -> Vec<SceneEntity> {
        self.state_entities_as(q, t, "", &Palette::default())
    }

    /// [`Self::state_entities`] with entity ids `<prefix>object`, `<prefix>robot` and colours.
    fn state_entities_as(&self, q: &[f64], t: u64, prefix: &str, palette: &Palette) -> Vec<SceneEntity> {
        let mut frames = Frames::default();
        self.model.frames_into(q, &mut frames);
        let mut ents: Vec<SceneEntity> = [("object", Role::Object), ("robot", Role::Robot)]
            .into_iter()
            .map(|(id, role)| {
                let mut e = entity(format!("{prefix}{id}"), t);
                add_shapes_at(self.model, &frames, Some(role), palette, &mut e);
                e
            })
            .collect();
        if prefix.is_empty() {
            ents.extend(self.goal_points_entity(&frames, t));
        }
        ents
    }
}

impl PlanObserver for PlanLog<'_> {
    fn started(&mut self, tree: &[Node]) {
        let root = &tree[0];
        let mut ents = self.state_entities(&root.q, 0);
        let ghost = Palette { object: rgba(0.2, 0.7, 0.2, 0.35), ..Palette::default() };
        let mut g = self.goal.clone();
        g.extend_from_slice(&root.q[self.model.n_u_obj..]);
        let mut goal = entity("goal", 0);
        add_shapes(self.model, &g, Some(Role::Object), &ghost, &mut goal);
        ents.push(goal);
        ents.extend(world_entity(self.model, &Palette::default(), 0));
        self.put(Topic::Scene, 0, ents);
        let mut marker = entity("goal", 0);
        let at = self.space.point(self.model, &self.goal);
        marker.spheres.push(ball(at, 0.05, PATH));
        let mut changed = vec![marker];
        if let Some(axes) = self.space.axes_entity(0) {
            changed[0].texts.push(label(at, "goal", 14.0, PATH));
            changed.push(axes);
        }
        self.add_node(tree, 0, 0, &mut changed);
        changed.push(self.open.entity("tree/open", 0));
        self.put(Topic::Tree, 0, changed);
        self.event(
            0,
            Level::Info,
            format!("planning from {} to the object pose {}", vector(&root.q), vector(&self.goal)),
        );
    }

    fn iteration(&mut self, it: &Iteration, tree: &[Node]) {
        let t = (it.iteration as u64 + 1) * TICK_NS;
        let mut ents = Vec::new();
        for &j in &it.added {
            self.add_node(tree, j, t, &mut ents);
        }
        if !it.added.is_empty() {
            ents.push(self.open.entity("tree/open", t));
        }
        let sub_color = if it.towards_goal { PATH } else { rgba(0.6, 0.6, 0.6, 0.8) };
        let mut sub = entity("subgoal", t);
        sub.spheres.push(ball(self.space.point(self.model, &it.subgoal), 0.03, sub_color));
        ents.push(sub);
        if let Some(&last) = it.added.last() {
            let mut newest = entity("newest", t);
            newest.spheres.push(ball(self.position(&tree[last]), 0.02, rgba(1.0, 0.1, 0.1, 1.0)));
            ents.push(newest);
            let states = self.state_entities(&tree[last].q, t);
            self.put(Topic::Rollouts, t, states);
        }
        self.put(Topic::Tree, t, ents);
        let best_distance = if it.best_distance.is_finite() { it.best_distance } else { -1.0 };
        let stats = PlannerStats {
            iteration: it.iteration as u64,
            nodes: it.nodes as u64,
            regrasps: self.regrasps,
            best_distance,
        };
        self.stats.log_with_time(&stats, t);
        for &j in &it.added {
            if matches!(tree[j].edge, Edge::Regrasp) {
                self.event(
                    t,
                    Level::Debug,
                    format!("iteration {}: regrasp at node {} -> node {j}", it.iteration, it.nearest),
                );
            }
        }
        if let Some(f) = it.failure
            && self.failures_seen.insert(f.to_string())
        {
            self.event(
                t,
                Level::Warning,
                format!(
                    "iteration {}: first `{f}` failure (node {}); the summary counts them all",
                    it.iteration, it.nearest
                ),
            );
        }
    }

    fn finished(&mut self, r: &PlanResult) {
        let mut t = self.last_time + TICK_NS;
        let level = if r.status == PlanStatus::Reached { Level::Info } else { Level::Warning };
        self.event(
            t,
            level,
            format!(
                "{}: {} nodes, {} iterations, {} regrasps, {:.3} s, final distance {:.4}; failures {}",
                r.status,
                r.nodes.len(),
                r.iterations,
                r.regrasps,
                r.time_s,
                r.final_distance,
                serde_json::to_string(&r.failures).unwrap_or_default()
            ),
        );
        if r.nodes.is_empty() {
            return;
        }
        let pts: Vec<Point3> = r.path.iter().map(|&i| self.position(&r.nodes[i])).collect();
        let mut path = entity("path", t);
        path.lines.push(line(line_primitive::Type::LineStrip, pts, 0.012, PATH));
        self.put(Topic::Tree, t, vec![path]);
        // Replay the reported path (a run of regrasps collapsed into its last) on /scene, every
        // regrasp's transition motion step by step (the last state of a motion is its node's).
        for i in collapse_regrasps(&r.nodes, &r.path, self.model.n_u_obj) {
            let n = &r.nodes[i];
            let motion = n.motion.iter().map(|(q, _)| q).take(n.motion.len().saturating_sub(1));
            for q in motion.chain(std::iter::once(&n.q)) {
                t += REPLAY_TICK_NS;
                let ents = self.state_entities(q, t);
                self.put(Topic::Scene, t, ents);
            }
        }
        self.last_time = t;
    }
}

impl PlanLog<'_> {
    /// Replays a trajectory of states (a refined path, say) after everything logged so far: its
    /// object-space line on `/tree` (entity `<name>_path`, orange), an event on `/log`, then the
    /// states step by step on `/scene`, as the path replay.
    pub fn trajectory_replay(&mut self, name: &str, states: &[Vec<f64>]) {
        let mut t = self.last_time + REPLAY_TICK_NS;
        let pts: Vec<Point3> =
            states.iter().map(|q| self.space.point(self.model, &q[..self.model.n_u_obj])).collect();
        let mut path = entity(format!("{name}_path"), t);
        path.lines.push(line(line_primitive::Type::LineStrip, pts, 0.012, REGRASP));
        self.put(Topic::Tree, t, vec![path]);
        self.event(
            t,
            Level::Info,
            format!("{name} trajectory: {} states, replayed on /scene from here", states.len()),
        );
        for q in states {
            t += REPLAY_TICK_NS;
            let ents = self.state_entities(q, t);
            self.put(Topic::Scene, t, ents);
        }
        self.last_time = t;
    }

    /// Replays two trajectories of the same steps at once (a plan and its execution): the
    /// executed states as `object`/`robot` in their colours and the planned ones as translucent
    /// `planned/object`/`planned/robot` ghosts, one tick per step, and both object-space lines on
    /// `/tree`. The shorter one holds its last state.
    pub fn side_by_side_replay(&mut self, planned: &[Vec<f64>], executed: &[Vec<f64>]) {
        let mut t = self.last_time + REPLAY_TICK_NS;
        let no = self.model.n_u_obj;
        for (name, states, colour) in [("planned", planned, PATH), ("executed", executed, REGRASP)] {
            let pts: Vec<Point3> = states.iter().map(|q| self.space.point(self.model, &q[..no])).collect();
            let mut path = entity(format!("{name}_path"), t);
            path.lines.push(line(line_primitive::Type::LineStrip, pts, 0.012, colour));
            self.put(Topic::Tree, t, vec![path]);
        }
        self.event(
            t,
            Level::Info,
            format!(
                "plan ({} states, translucent) and execution ({} states) replayed together on /scene from here",
                planned.len(),
                executed.len()
            ),
        );
        let ghost = Palette {
            object: rgba(0.85, 0.6, 0.2, 0.3),
            robot: rgba(0.25, 0.45, 0.9, 0.3),
            ..Palette::default()
        };
        for k in 0..planned.len().max(executed.len()) {
            t += REPLAY_TICK_NS;
            let mut ents = Vec::new();
            if let Some(q) = executed.get(k).or(executed.last()) {
                ents.extend(self.state_entities(q, t));
            }
            if let Some(q) = planned.get(k).or(planned.last()) {
                ents.extend(self.state_entities_as(q, t, "planned/", &ghost));
            }
            self.put(Topic::Scene, t, ents);
        }
        self.last_time = t;
    }
}
