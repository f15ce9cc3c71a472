//! Logging for Foxglove through the official `foxglove` SDK: the [`Recorder`] that the contact
//! sampler's and the planner's drawings feed (an MCAP file, a live WebSocket server, or both, on
//! one explicit context per run), and the checker behind `contactplan inspect`.
//!
//! Conventions (DESIGN.md section 6): every Foxglove channel uses the SDK's generated message
//! types (`foxglove::messages`, protobuf, the official schema names such as
//! `foxglove.SceneUpdate`); statistics use `#[derive(foxglove::Encode)]` structs, whose protobuf
//! schema the SDK stores in the file; a message's `timestamp` equals its MCAP log time on a
//! synthetic timeline (e.g. one tick per iteration) so the 3D panel can scrub through tree
//! growth. Nothing is validated on the write path: the types make wrong field types
//! impossible, and [`inspect`] (used by the tests) decodes every message with the schema stored
//! in the file and checks that every number is finite.
//!
//! ```no_run
//! use contactplan::log::{Recorder, timestamp};
//! use foxglove::messages::{Log, SceneEntity, SceneUpdate};
//! # fn main() -> Result<(), contactplan::log::LogError> {
//! let mut rec = Recorder::new().write_to(std::path::Path::new("logs/run.mcap"))?;
//! let tree = rec.scene_channel("/tree");
//! let node = SceneEntity { id: "node/0".into(), frame_id: "world".into(), timestamp: Some(timestamp(0)), ..Default::default() };
//! tree.log(0, &SceneUpdate { deletions: vec![], entities: vec![node] });
//! rec.channel::<Log>("/log").log_with_time(&Log { message: "hello".into(), timestamp: Some(timestamp(0)), ..Default::default() }, 0u64);
//! rec.finish_file()?;
//! # Ok(()) }
//! ```
//!
//! The layer is a sink: it depends on the SDK, mcap, prost-reflect, serde and thiserror, never on
//! the dynamics, the model or the task.

mod error;
mod inspect;
mod live;
mod recorder;

pub use error::LogError;
pub use inspect::{ChannelReport, DecodedMessage, InspectReport, SchemaCheck, inspect, read_messages};
pub use live::Wakeup;
pub use recorder::{CHUNK_SIZE, Recorder, SceneChannel, ZSTD_LEVEL, timestamp};
