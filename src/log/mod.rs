//! MCAP logging for Foxglove: the sink that the contact sampler and the RRT planner feed, and the
//! checker behind `contactplan inspect`.
//!
//! Conventions (DESIGN.md section 6): messages are JSON (`message_encoding = "json"`) with schema
//! encoding `jsonschema`; Foxglove channels use the official schema names and JSON Schemas
//! (embedded from `schemas/`), enums are integers, every number is finite; a message's
//! `timestamp` equals its MCAP log time on a synthetic timeline (e.g. one tick per iteration) so
//! the 3D panel can scrub through tree growth.
//!
//! ```no_run
//! use contactplan::log::{FoxgloveMessage, McapLog, SceneEntity, SceneUpdate, SpherePrimitive, Point3, Color};
//! # fn main() -> Result<(), contactplan::log::LogError> {
//! let mut log = McapLog::create(std::path::Path::new("logs/run.mcap"))?;
//! let tree = log.foxglove_channel("/tree", SceneUpdate::SCHEMA_NAME)?;
//! let node = SceneEntity::new("node/0", "world", 0)
//!     .sphere(SpherePrimitive::ball(Point3::new(0.0, 0.0, 0.0), 0.05, Color::rgb(0.2, 0.4, 1.0)));
//! log.write(tree, 0, &SceneUpdate::new(vec![node]))?;
//! log.finish()?;
//! # Ok(()) }
//! ```
//!
//! The layer is a sink: it depends on std, serde, serde_json, mcap and thiserror only, never on the
//! dynamics, the model or the task.

mod error;
pub mod foxglove;
mod inspect;
mod schemas;
mod sink;
pub mod validate;

pub use error::LogError;
pub use foxglove::*;
pub use inspect::{ChannelReport, InspectReport, SchemaCheck, inspect};
pub use schemas::{foxglove_schema, foxglove_schema_names, foxglove_schema_value};
pub use sink::{CHUNK_SIZE, ChannelId, McapLog};
pub use validate::validate;
